"""Algorithm 1 in one function (algae/algorithm.py) gives what the staged pipeline gives."""

import numpy as np
import yaml

from algae.algorithm import run
from algae.artifacts import FEATURES, TRUE_REWARD, VERDICTS, WEIGHTS, read_artifact
from algae.lm.factory import make_session
from algae.user.oracle import Judge
from stages.shared.reading import read_demos, read_rewards
from stages.shared.settings import initial_features, load_params
from tests.stages.conftest import ROOT, collect_demos, small_params
from tests.stages.conftest import run as stage

ITERATIONS = 2


def staged(tmp_path, params, demos, hidden) -> dict:
    """fit-irl, optimize, validate, propose and synthesize per iteration, as dvc.yaml chains
    them, then the last fit, plan and verdict; returns the final artifacts' paths."""
    features = verdicts = None
    mode = yaml.safe_load(params.read_text())["protocols"][0]["validate"]
    for k in range(ITERATIONS + 1):
        it = tmp_path / f"iter-{k}"
        it.mkdir()
        weights, plan = it / "weights.parquet", it / "optimized.parquet"
        fit_with = ["--features", features] if features else []
        previous = ["--previous", verdicts] if verdicts else []
        steps = [
            ["fit-irl", "--demos", demos, "--out", weights, *fit_with],
            ["optimize", "--demos", demos, "--weights", weights, "--out", plan],
            ["validate", "--demos", demos, "--optimized", plan, "--hidden", hidden,
             "--out", it / "validation.parquet", "--verdicts", it / "verdicts.parquet",
             "--iteration", k, "--mode", mode, *previous],
        ]  # fmt: skip
        if k < ITERATIONS:
            known = ["--features-in", features] if features else []
            steps += [
                ["propose", "--demos", demos, "--weights", weights, "--optimized", plan,
                 "--verdicts", it / "verdicts.parquet", "--iteration", k,
                 "--out", it / "proposals.parquet", "--prompts", ROOT / "prompts"],
                ["synthesize", "--demos", demos, "--proposals", it / "proposals.parquet",
                 "--weights", weights, "--iteration", k, "--prompts", ROOT / "prompts",
                 "--features-out", it / "features.parquet", "--out", it / "synthesis.parquet",
                 *known],
            ]  # fmt: skip
        for step in steps:
            result = stage(*step, "--params", params)
            assert result.exit_code == 0, (step[0], k, result.output)
        features, verdicts = it / "features.parquet", it / "verdicts.parquet"
    return {"weights": weights, "verdicts": verdicts}


def test_run_gives_the_staged_pipelines_features_weights_and_verdicts(tmp_path):
    params = small_params(tmp_path)
    demos, hidden = tmp_path / "demos", tmp_path / "hidden" / "true_reward.parquet"
    assert collect_demos(params, demos, hidden).exit_code == 0
    data = yaml.safe_load(params.read_text())
    data["lm"]["cache"] = str(tmp_path / "cache")
    params.write_text(yaml.safe_dump(data))
    final = staged(tmp_path, params, demos, hidden)

    scenes, demonstrations = read_demos(demos)
    truth = read_rewards(hidden, TRUE_REWARD, scenes)
    learned = read_rewards(final["weights"], WEIGHTS, scenes)
    verdicts = {
        (r["domain"], r["scenario"], r["seed"]): r["passed"]
        for r in read_artifact(final["verdicts"], VERDICTS).to_pylist()
    }
    session = make_session(data["lm"], "algorithm")
    added = 0
    mode = data["protocols"][0]["validate"]
    judge = Judge(mode, data["validate"]["tolerance" if mode == "demo-compare" else "epsilon"])
    for key, by_id in scenes.items():
        seed, given = key[2], demonstrations[key]
        true_reward = truth[key].terms

        def oracle(scene, plan, k, given=given, seed=seed, truth=true_reward):
            return judge(scene, given, plan.states, truth, seed, k)

        history = run(
            by_id["train"],
            given,
            session,
            ITERATIONS,
            validate=oracle,
            prompts=ROOT / "prompts",
            initial=initial_features(load_params(params, "features.initial"), params),
            l2=data["irl"]["l2"],
            seed=seed,
        )
        last = history[-1]
        assert [f.name for f in last.features] == [f.name for f in learned[key].features]
        np.testing.assert_allclose(last.weights, learned[key].weights, rtol=1e-9, atol=1e-12)
        assert last.validation.passed == verdicts[key]
        assert [h.k for h in history] == list(range(len(history)))
        added += len(last.features) - 1
    assert added > 0  # the runs did add features: the comparison covers propose and synthesize
    features = read_artifact(tmp_path / f"iter-{ITERATIONS - 1}" / "features.parquet", FEATURES)
    assert features.num_rows > 0
