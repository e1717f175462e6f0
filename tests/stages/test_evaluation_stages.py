"""init-features, baselines, evaluate and report as commands: from demonstrations to Table 1
and metrics.json on a small GridRobot run (two seeds, one ALGAE iteration)."""

import json
import re

from algae.artifacts import EVALUATION, FEATURES, METHOD_REWARDS, read_artifact, read_metadata
from tests.stages.conftest import ROOT, run, validate
from tests.stages.test_lm_stages import iteration, lm_params, refit


def ok(*args):
    result = run(*args)
    assert result.exit_code == 0, (args[0], result.output)
    return result


def test_a_small_run_reaches_table1_and_the_metrics_shape_tools_read(tmp_path, collected):
    params, demos, hidden = collected
    params = lm_params(tmp_path, params)
    features0 = tmp_path / "f0.parquet"
    ok("init-features", "--demos", demos, "--out", features0, "--params", params)
    assert {r["feature"] for r in read_artifact(features0, FEATURES).to_pylist()} == {
        "distance(goal)"
    }
    paths = iteration(tmp_path, params, demos, tmp_path / "it0")
    weights1 = refit(tmp_path, params, demos, paths["features"])
    rewards, records = tmp_path / "b" / "rewards.parquet", tmp_path / "b" / "records.parquet"
    ok(
        "baselines",
        "--demos",
        demos,
        "--out",
        rewards,
        "--records",
        records,
        "--prompts",
        ROOT / "prompts",
        "--params",
        params,
    )
    methods = {r["method"] for r in read_artifact(rewards, METHOD_REWARDS).to_pylist()}
    assert {"Full-State", "LM-Feature"} <= methods
    checks = []
    for k, (w, plan) in enumerate(
        [(paths["weights"], paths["optimized"]), (weights1, tmp_path / "o1.parquet")]
    ):
        if k:
            ok("optimize", "--demos", demos, "--weights", w, "--out", plan, "--params", params)
        checks.append(tmp_path / f"v{k}.parquet")
        assert validate(params, demos, plan, hidden, checks[-1]).exit_code == 0
    evaluation = tmp_path / "evaluation.parquet"
    test_scenes = hidden.with_name(f"test_scenes_{hidden.stem}.parquet")
    ok(
        "evaluate",
        "--demos",
        demos,
        "--hidden",
        hidden,
        "--test-scenes",
        test_scenes,
        "--weights",
        paths["weights"],
        "--weights",
        weights1,
        "--validation",
        checks[0],
        "--validation",
        checks[1],
        "--baselines",
        rewards,
        "--out",
        evaluation,
        "--params",
        params,
    )
    rows = read_artifact(evaluation, EVALUATION).to_pylist()
    assert not any(r["iterative"] for r in rows)
    # each run hands over one of ALGAE's iterations, each baseline its one reward
    handed: dict = {}
    for r in rows:
        if r["final"] and r["method"] == "ALGAE":
            handed.setdefault(r["seed"], set()).add(r["iteration"])
    assert sorted(handed) == [0, 1] and all(len(k) == 1 for k in handed.values())
    assert all(r["final"] for r in rows if r["method"] != "ALGAE")
    # every artifact names the language-model backends behind it, through its inputs too
    assert read_metadata(features0)["lm_backends"] == []
    assert read_metadata(paths["optimized"])["lm_backends"] == []  # iteration 0: no model yet
    for path in (
        paths["proposals"],
        paths["features"],
        weights1,
        rewards,
        evaluation,
    ):
        (backend,) = read_metadata(path)["lm_backends"]
        assert backend["backend"] == "offline", path
    assert all(0.0 <= r["normalized_reward"] <= 1.0 for r in rows)
    assert {(r["method"], r["iteration"]) for r in rows} >= {("ALGAE", 0), ("ALGAE", 1)}
    out = tmp_path / "reports"
    ok(
        "report",
        "--evaluation",
        evaluation,
        "--lm-records",
        paths["proposals"],
        "--lm-records",
        paths["synthesis"],
        "--lm-records",
        records,
        "--demos",
        demos,
        "--optimized",
        paths["optimized"],
        "--out",
        out,
        "--params",
        params,
    )
    metrics = json.loads((out / "metrics.json").read_text())
    cell = metrics["table1"]["ALGAE"]["GridRobot/Stove"]
    assert set(cell) == {"goal", "object"} and set(cell["goal"]) == {"mean", "se"}
    assert set(metrics["table1"]) == {"ALGAE", "Full-State", "LM-Feature", "LM-Reward", "Random"}
    assert metrics["run"]["lm_backend"] == "offline" and metrics["run"]["seeds"] == 2
    assert metrics["run"]["lm_calls"] > 0
    assert "| **Goal** | ALGAE |" in (out / "table1.md").read_text()
    assert list((out / "figures").glob("train_GridRobot_Stove_seed*.png"))
    page = (out / "index.html").read_text()
    assert re.search(r"<td>GridRobot/Stove</td><td>\d</td><td class=name>1: \w+\(", page)
    linked = re.findall(r'<img src="([^"]+)"', (out / "index.html").read_text())
    assert linked and all((out / path).is_file() for path in linked)
    # a bad input found late (the plans, read for the figures) replaces none of the reports
    before = {path: path.read_bytes() for path in out.rglob("*") if path.is_file()}
    broken = tmp_path / "not-parquet.parquet"
    broken.write_text("plans")
    failed = run(
        "report", "--evaluation", evaluation, "--lm-records", records, "--demos", demos,
        "--optimized", broken, "--out", out, "--params", params,
    )  # fmt: skip
    assert failed.exit_code == 1 and f"{broken}: not a readable Parquet file" in failed.output
    assert {path: path.read_bytes() for path in out.rglob("*") if path.is_file()} == before


def test_a_baseline_of_the_hidden_rewards_own_kind_is_refused(tmp_path):
    """A baseline's reward is a learner's: a term of kind authored there would be the hidden
    preference handed over (or code run outside the sandbox), so evaluate refuses it."""
    import pytest

    from algae.errors import AlgaeError
    from algae.features.spec import AUTHORED, FeatureSpec
    from stages.evaluate import _spec

    term = FeatureSpec(AUTHORED, label="near it", description="near it", code="def f(): pass")
    where = tmp_path / "rewards.parquet"
    with pytest.raises(AlgaeError, match=r"rewards.parquet: column 'spec' of near it: .* authored"):
        _spec({"spec": term.to_json(), "feature": "near it"}, where)
    plain = FeatureSpec("distance", "goal")
    assert _spec({"spec": plain.to_json(), "feature": plain.name}, where) == plain
