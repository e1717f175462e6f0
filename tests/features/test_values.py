"""Code-feature values: memoized per (code, input), batched into few sandbox processes."""

from pathlib import Path

import numpy as np
import pytest

from algae.domains.grid import GridDomain
from algae.features import values
from algae.features.candidates import candidate_code
from algae.features.spec import FeatureSpec
from algae.sandbox import CodeRejected, SandboxLimits
from algae.store import ArrayStore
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


def _refusing_sandbox(*_):
    raise AssertionError("the sandbox was started")


def test_the_next_stage_reads_the_counts_from_the_store(inputs, tmp_path, monkeypatch):
    """A runner with a store keeps each code feature's counts on disk: a runner of a later
    stage (a new process, an empty memo) gets the same Φ without starting the sandbox, and a
    vocabulary feature beside the code one is computed as ever."""
    scene, states = inputs[0]
    code = candidate_code(scene, STOVE, "closeness to the stove")
    specs = [FeatureSpec("distance", "goal"), FeatureSpec("code", label="stove", code=code)]
    domain = GridDomain()
    with values.run_code_with(values.CodeFeatureRunner(store=ArrayStore(tmp_path))):
        first = values.feature_matrix(domain, scene, states, specs)
    assert len(list(tmp_path.rglob("*.npy"))) == 1
    monkeypatch.setattr(values, "run_feature_jobs", _refusing_sandbox)
    with values.run_code_with(values.CodeFeatureRunner(store=ArrayStore(tmp_path))):
        again = values.feature_matrix(domain, scene, states, specs)
        values.run_code_features([(scene, states, specs)])  # a prefetch finds nothing to run
    np.testing.assert_array_equal(again, first)
    np.testing.assert_array_equal(
        first[:, 1], domain.state_features(scene, states, STOVE).sum(axis=-1)
    )


def test_stored_counts_are_keyed_by_everything_they_depend_on(inputs, tmp_path, monkeypatch):
    """Other states, another scene, other limits or another implementation: no stored value."""
    (scene, states), (other_scene, other_states) = inputs[0], inputs[1]
    code = candidate_code(scene, STOVE, "closeness to the stove")
    store = ArrayStore(tmp_path)
    runner = values.CodeFeatureRunner(store=store)
    with values.run_code_with(runner):
        values.remember_columns(scene, states, {code: np.arange(states.shape[0], dtype=float)})
        assert set(values.stored_columns(scene, states, [code, CRASH])) == {code}
        assert values.stored_columns(other_scene, other_states, [code]) == {}
        assert values.stored_columns(scene, states[:-1], [code]) == {}
    with values.run_code_with(values.CodeFeatureRunner(SandboxLimits(cpu_seconds=3), store)):
        assert values.stored_columns(scene, states, [code]) == {}
    values.implementation_digest.cache_clear()
    try:
        with values.run_code_with(values.CodeFeatureRunner(store=store)):
            monkeypatch.setattr(values.np, "__version__", "0.0.0")  # another numpy
            assert values.stored_columns(scene, states, [code]) == {}
    finally:
        monkeypatch.undo()
        values.implementation_digest.cache_clear()


def test_a_refused_code_is_not_stored(inputs, tmp_path):
    scene, states = inputs[0]
    spec = FeatureSpec("code", label="crash", code=CRASH)
    runner = values.CodeFeatureRunner(store=ArrayStore(tmp_path))
    with values.run_code_with(runner), pytest.raises(CodeRejected, match="KeyError"):
        values.feature_matrix(GridDomain(), scene, states, [spec])
    assert not list(tmp_path.rglob("*.npy"))


def test_a_set_s_counts_are_computed_once_per_feature(inputs, monkeypatch):
    """Over a trajectory set (read-only, owning its states) a runner keeps each feature's
    counts: the next reward that asks for the same feature there (evaluate: every method in
    every test scene) gets them without computing them again, and the same numbers. Other
    states (a writable batch of plans) are computed every time."""
    scene, states = inputs[0]
    assert not states.flags.writeable and states.base is None
    domain = GridDomain()
    calls = []
    real = domain.state_features
    monkeypatch.setattr(domain, "state_features", lambda *a: calls.append(a[2]) or real(*a))
    specs = [FeatureSpec("distance", "goal"), STOVE]
    with values.run_code_with(values.CodeFeatureRunner()):
        first = values.feature_matrix(domain, scene, states, specs)
        again = values.feature_matrix(domain, scene, states, specs[::-1])
        assert calls == specs
        np.testing.assert_array_equal(again, first[:, ::-1])
        plans = states[:5].copy()
        values.feature_matrix(domain, scene, plans, specs)
        values.feature_matrix(domain, scene, plans, specs)
        assert calls == specs * 3
    np.testing.assert_array_equal(first[:, 1], real(scene, states, STOVE).sum(axis=-1))
