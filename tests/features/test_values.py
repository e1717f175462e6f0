"""Code-feature values: memoized per (code, input), batched into few sandbox processes."""

from pathlib import Path

import numpy as np
import pytest

from algae.domains.grid import GridDomain
from algae.features import values
from algae.features.candidates import candidate_code
from algae.features.spec import FeatureSpec
from algae.sandbox import CodeRejected, SandboxLimits
from algae.user.benchmark import load_benchmark
from algae.user.oracle import sample_scenes

ROOT = Path(__file__).resolve().parents[2]
STOVE = FeatureSpec("proximity", "stove", radius=1.5)
CRASH = "import numpy as np\n\ndef feature(states, scene):\n    return scene['nothing']\n"


@pytest.fixture(scope="module")
def inputs():
    scenario = load_benchmark(ROOT / "scenes" / "gridrobot_stove.yaml")
    scenes = sample_scenes(scenario, 0, 2)[:3]
    return [(scene, GridDomain().trajectory_set(scene).states) for scene in scenes]


def test_batches_give_the_same_values_as_one_process(inputs, monkeypatch, fresh_runner):
    code = candidate_code(inputs[0][0], STOVE, "closeness to the stove")
    direct = [GridDomain().state_features(s, x, STOVE) for s, x in inputs]
    calls = []
    real = values.run_feature_jobs
    monkeypatch.setattr(values, "run_feature_jobs", lambda j, lim: calls.append(j) or real(j, lim))
    monkeypatch.setattr(values, "BATCH_BYTES", min(x.nbytes for _, x in inputs))
    good, failed = values.code_values_many([(code, inputs), (CRASH, inputs[:2])])
    assert len(calls) == len(inputs)  # one input per process at this batch size
    for got, want in zip(good, direct, strict=True):
        np.testing.assert_allclose(got, want)
    assert isinstance(failed, CodeRejected) and "KeyError" in str(failed)
    # memoized: asking again starts no process
    again = values.code_values_many([(code, inputs[::-1])])
    assert len(calls) == len(inputs)
    np.testing.assert_allclose(again[0][0], direct[-1])


def test_each_runner_keeps_its_own_values_and_limits(inputs, monkeypatch):
    """Nothing is shared through the module: a runner in charge memoizes for itself, under its
    own limits, and outside every runner's charge nothing outlives the call."""
    code = candidate_code(inputs[0][0], STOVE, "closeness to the stove")
    seen = []
    real = values.run_feature_jobs
    monkeypatch.setattr(values, "run_feature_jobs", lambda j, lim: seen.append(lim) or real(j, lim))
    tight = values.CodeFeatureRunner(SandboxLimits(wall_seconds=29.0))
    with values.run_code_with(tight):
        values.code_values(code, inputs[:1])
        values.code_values(code, inputs[:1])
        with values.run_code_with(values.CodeFeatureRunner()) as other:
            values.code_values(code, inputs[:1])
            assert len(other.memo) == 1
        assert values.runner_in_charge() is tight
    assert [lim.wall_seconds for lim in seen] == [29.0, SandboxLimits().wall_seconds]
    assert len(tight.memo) == 1
