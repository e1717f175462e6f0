"""propose -> synthesize -> fit-irl with the offline backend, the cache and replay."""

import json

import pyarrow.parquet as pq
import pytest
import yaml

from algae.artifacts import FEATURES, LM_RECORDS, WEIGHTS, read_artifact
from tests.stages.conftest import ROOT, run

GOOD = """import numpy as np

def feature(states, scene):
    t = np.array([o["position"] for o in scene["objects"] if o["type"] == "stove"], dtype=float)
    return np.linalg.norm(states[:, None, :] - t[None], axis=-1).min(axis=1)
"""


def lm_params(tmp_path, params, **lm):
    data = yaml.safe_load(params.read_text())
    data["lm"] = {**data["lm"], "cache": str(tmp_path / "cache"), **lm}
    path = tmp_path / f"params-{len(list(tmp_path.glob('params-*')))}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def iteration(tmp_path, params, demos, out):
    """fit-irl, optimize, propose and synthesize once; returns the written paths."""
    out.mkdir(parents=True, exist_ok=True)
    paths = {
        n: out / f"{n}.parquet"
        for n in ("weights", "optimized", "proposals", "synthesis", "features")
    }
    steps = [
        ("fit-irl", "--demos", demos, "--out", paths["weights"]),
        ("optimize", "--demos", demos, "--weights", paths["weights"], "--out", paths["optimized"]),
        (
            "propose",
            "--demos",
            demos,
            "--weights",
            paths["weights"],
            "--optimized",
            paths["optimized"],
            "--out",
            paths["proposals"],
            "--prompts",
            ROOT / "prompts",
        ),
        (
            "synthesize",
            "--demos",
            demos,
            "--proposals",
            paths["proposals"],
            "--weights",
            paths["weights"],
            "--features-out",
            paths["features"],
            "--out",
            paths["synthesis"],
            "--prompts",
            ROOT / "prompts",
        ),
    ]
    for step in steps:
        result = run(*step, "--params", params)
        assert result.exit_code == 0, (step[0], result.output)
    return paths


def refit(tmp_path, params, demos, features):
    """fit-irl with the features an iteration added; returns the weights file."""
    weights = tmp_path / "w1.parquet"
    result = run(
        "fit-irl", "--demos", demos, "--features", features, "--out", weights, "--params", params
    )
    assert result.exit_code == 0, result.output
    return weights


def test_offline_iteration_adds_a_stove_feature(tmp_path, collected):
    params, demos, _ = collected
    params = lm_params(tmp_path, params)
    paths = iteration(tmp_path, params, demos, tmp_path / "it0")
    proposals = read_artifact(paths["proposals"], LM_RECORDS).to_pylist()
    assert {p["status"] for p in proposals} == {"accepted"}
    assert all("stove" in p["name"] and 0 < p["confidence"] <= 1 for p in proposals)
    exchanges = json.loads(proposals[0]["exchanges"])
    assert "The person's demonstration:" in exchanges[0]["messages"][0]["content"]
    assert json.loads(proposals[0]["backend"])["backend"] == "offline"
    synthesis = read_artifact(paths["synthesis"], LM_RECORDS).to_pylist()
    assert {s["status"] for s in synthesis} == {"accepted"}
    assert all("def feature(states, scene)" in s["code"] for s in synthesis)
    features = read_artifact(paths["features"], FEATURES).to_pylist()
    assert [f["added_in"] for f in features if f["seed"] == 0] == [-1, 0]
    weights = refit(tmp_path, params, demos, paths["features"])
    learned = [r for r in read_artifact(weights, WEIGHTS).to_pylist() if r["seed"] == 0]
    assert len(learned) == 2 and learned[1]["weight"] < 0  # closeness to the stove is penalized
    # --features-in must hold the features of --weights: these are the next iteration's
    mismatched = run(
        "synthesize", "--demos", demos, "--proposals", paths["proposals"],
        "--weights", paths["weights"], "--features-in", paths["features"],
        "--features-out", tmp_path / "f2.parquet", "--out", tmp_path / "s2.parquet",
        "--prompts", ROOT / "prompts", "--params", params,
    )  # fmt: skip
    assert mismatched.exit_code == 1 and "give both from the same iteration" in mismatched.output
    assert not (tmp_path / "f2.parquet").exists()
    # a feature the set already has (these weights hold the one just added) is rejected
    again = run(
        "synthesize", "--demos", demos, "--proposals", paths["proposals"], "--weights", weights,
        "--features-out", tmp_path / "f3.parquet", "--out", tmp_path / "s3.parquet",
        "--prompts", ROOT / "prompts", "--params", params,
    )  # fmt: skip
    assert again.exit_code == 0, again.output
    (record, *_) = read_artifact(tmp_path / "s3.parquet", LM_RECORDS).to_pylist()
    assert record["status"] == "rejected" and "already in the set" in record["reason"]
    kept = [
        r for r in read_artifact(tmp_path / "f3.parquet", FEATURES).to_pylist() if r["seed"] == 0
    ]
    assert len(kept) == 2


def rerun_output(tmp_path, params, demos, paths):
    """The propose stage once more on the warm cache; its stderr summary."""
    result = run(
        "propose",
        "--demos",
        demos,
        "--weights",
        paths["weights"],
        "--optimized",
        paths["optimized"],
        "--out",
        tmp_path / "again.parquet",
        "--params",
        params,
        "--prompts",
        ROOT / "prompts",
    )
    assert result.exit_code == 0, result.output
    return result.output


def test_warm_cache_rerun_calls_nothing_and_writes_the_same_bytes(tmp_path, collected):
    params, demos, _ = collected
    params = lm_params(tmp_path, params)
    first = iteration(tmp_path, params, demos, tmp_path / "a")
    second = iteration(tmp_path, params, demos, tmp_path / "b")
    for name in ("proposals", "synthesis", "features"):
        assert first[name].read_bytes() == second[name].read_bytes()
    assert "0 reached the backend" in rerun_output(tmp_path, params, demos, second)
    # replay serves the same answers from the cache alone
    replay = lm_params(tmp_path, params, backend="replay", replay_of="offline")
    third = iteration(tmp_path, replay, demos, tmp_path / "c")
    a = pq.read_table(first["proposals"]).column("name").to_pylist()
    assert pq.read_table(third["proposals"]).column("name").to_pylist() == a


def test_replay_with_an_empty_cache_names_the_stage_and_leaves_nothing(tmp_path, collected):
    params, demos, _ = collected
    replay = lm_params(tmp_path, params, backend="replay", replay_of="offline")
    out = tmp_path / "it"
    out.mkdir()
    assert (
        run("fit-irl", "--demos", demos, "--out", out / "w.parquet", "--params", replay).exit_code
        == 0
    )
    assert (
        run(
            "optimize",
            "--demos",
            demos,
            "--weights",
            out / "w.parquet",
            "--out",
            out / "o.parquet",
            "--params",
            replay,
        ).exit_code
        == 0
    )
    result = run(
        "propose",
        "--demos",
        demos,
        "--weights",
        out / "w.parquet",
        "--optimized",
        out / "o.parquet",
        "--out",
        out / "p.parquet",
        "--params",
        replay,
        "--prompts",
        ROOT / "prompts",
    )
    assert result.exit_code == 1
    assert "stage 'propose'" in result.output and "prompt hash" in result.output
    assert not (out / "p.parquet").exists()


def test_check_feature_command(tmp_path, collected):
    params, _, _ = collected
    good, constant, bad = tmp_path / "good.py", tmp_path / "constant.py", tmp_path / "bad.py"
    good.write_text(GOOD)
    constant.write_text(
        "import numpy as np\n\ndef feature(states, scene):\n    return np.ones(len(states))\n"
    )
    bad.write_text("import os\n\ndef feature(states, scene):\n    return os.listdir('.')\n")
    ok = run("check-feature", good, "--domain", "GridRobot", "--params", params)
    assert ok.exit_code == 0 and ok.output.startswith("accepted")
    flat = run("check-feature", constant, "--domain", "GridRobot", "--params", params)
    assert flat.exit_code == 1 and "constant over the trajectory set" in flat.output
    refused = run("check-feature", bad, "--domain", "GridRobot", "--params", params)
    assert refused.exit_code == 1 and "import of 'os'" in refused.output


def test_a_committed_cache_replays_a_model_run_on_a_fresh_checkout(tmp_path, collected):
    """A user with a key runs the loop and commits data/lm-cache/<backend>; another, with no
    key and no server, replays it: the same artifacts byte for byte and no model call."""
    import shutil

    from tests.lm.fake_messages_api import FakeMessagesAPI, chat_completion

    def answer(body):
        asked = body["messages"][-1]["content"]
        if "JSON object" in asked:
            return chat_completion(
                '{"name": "stove_distance", "description": "distance from the robot to the '
                'stove", "confidence": 0.7}'
            )
        return chat_completion(f"```python\n{GOOD}```")

    params, demos, _ = collected
    with FakeMessagesAPI(responder=answer, models={"gpt-test": "gpt-test-2026-01-01"}) as api:
        settings = {"model": "gpt-test", "base_url": f"{api.url}/v1", "max_tokens": 400}
        live = lm_params(tmp_path, params, backend="openai", openai=settings)
        first = iteration(tmp_path, live, demos, tmp_path / "live")
        assert api.requests
    assert sorted(p.name for p in (tmp_path / "cache").iterdir()) == ["openai"]
    fresh = tmp_path / "fresh" / "lm-cache"  # all that a clone gets: the committed folder
    shutil.copytree(tmp_path / "cache" / "openai", fresh / "openai")
    replay = lm_params(
        tmp_path, params, backend="replay", replay_of="openai", openai=settings, cache=str(fresh)
    )
    second = iteration(tmp_path, replay, demos, tmp_path / "replayed")
    for name in ("proposals", "synthesis", "features"):
        assert first[name].read_bytes() == second[name].read_bytes(), name
    assert "0 reached the backend" in rerun_output(tmp_path, replay, demos, second)
    assert sorted(p.name for p in fresh.iterdir()) == ["openai"]
    # the replay keyed its lookups by the snapshot the live run resolved
    record = json.loads(read_artifact(second["proposals"], LM_RECORDS).to_pylist()[0]["backend"])
    assert record["snapshot"] == "gpt-test-2026-01-01"


def test_concurrent_questions_give_the_artifacts_of_a_serial_run(tmp_path, collected):
    """lm.concurrency: several runs' questions in flight at once, the same bytes as one at a
    time (the collected fixture has several seeds, so several runs per stage)."""
    import threading
    import time

    from tests.lm.fake_messages_api import FakeMessagesAPI, chat_completion

    in_flight, most = [0], [0]
    lock = threading.Lock()

    def answer(body):
        with lock:
            in_flight[0] += 1
            most[0] = max(most[0], in_flight[0])
        time.sleep(0.05)
        with lock:
            in_flight[0] -= 1
        if "JSON object" in body["messages"][-1]["content"]:
            return chat_completion(
                '{"name": "stove_distance", "description": "distance to the stove", '
                '"confidence": 0.7}'
            )
        return chat_completion(f"```python\n{GOOD}```")

    params, demos, _ = collected
    outputs = {}
    with FakeMessagesAPI(responder=answer) as api:
        settings = {"model": "gpt-test", "base_url": f"{api.url}/v1", "max_tokens": 400}
        for workers in (1, 4):
            most[0] = 0
            run_params = lm_params(
                tmp_path,
                params,
                backend="openai",
                openai=settings,
                concurrency=workers,
                cache=str(tmp_path / f"cache-{workers}"),
            )
            outputs[workers] = iteration(tmp_path, run_params, demos, tmp_path / f"w{workers}")
            assert (most[0] > 1) == (workers > 1)
    for name in ("proposals", "synthesis", "features"):
        assert outputs[1][name].read_bytes() == outputs[4][name].read_bytes(), name


@pytest.mark.parametrize("workers", [2, "ray"])
def test_an_iteration_on_workers_writes_the_bytes_of_a_serial_run(tmp_path, collected, workers):
    """fit-irl, optimize, propose and synthesize with their runs on 2 forked processes, or as
    tasks of a local Ray instance (skipped where the `ray` extra is not installed), against
    one process: the offline backend's answers and every artifact are the same."""
    if workers == "ray":
        ray = pytest.importorskip(
            "ray", reason="Ray is an opt-in extra: pip install -e '.[ray]' to run this test"
        )
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    params, demos, _ = collected
    outputs = {}
    try:
        for each in (1, workers):
            data = yaml.safe_load(params.read_text())
            data["workers"] = each
            spread = tmp_path / f"params-workers-{each}.yaml"
            spread.write_text(yaml.safe_dump(data))
            run_params = lm_params(tmp_path, spread, cache=str(tmp_path / f"cache-{each}"))
            outputs[each] = iteration(tmp_path, run_params, demos, tmp_path / f"w{each}")
    finally:
        if workers == "ray":
            ray.shutdown()
    for name in ("weights", "optimized", "proposals", "synthesis", "features"):
        assert outputs[1][name].read_bytes() == outputs[workers][name].read_bytes(), name
