"""Training sets kept on disk between stages: read back bit for bit, keyed by scene and code."""

from pathlib import Path

import numpy as np

from algae.domains import domain_for, load_scenario
from algae.domains.arm import _trajectory_set
from algae.domains.set_store import stored_states, use_set_store

ROOT = Path(__file__).resolve().parents[2]


def test_a_training_set_is_stored_once_and_read_back_as_computed(tmp_path):
    train, goal = load_scenario(ROOT / "scenes" / "jaco_vase.yaml").sample_scenes(0, 1, 60)[:2]
    assert train.split == "train" and goal.split != "train"
    domain = domain_for(train.kind)
    _trajectory_set.cache_clear()
    computed = domain.trajectory_set(train).states.copy()
    use_set_store(tmp_path / "store")
    _trajectory_set.cache_clear()
    first = domain.trajectory_set(train).states
    _trajectory_set.cache_clear()
    domain.trajectory_set(goal)  # a test scene's set is not stored
    (stored,) = (tmp_path / "store").glob("*.npy")
    again = domain.trajectory_set(train).states  # from the file, not the memo
    assert np.array_equal(first, computed) and np.array_equal(again, computed)
    assert not again.flags.writeable and again.dtype == computed.dtype
    assert np.array_equal(np.load(stored), computed)
    assert not list((tmp_path / "store").glob("*.tmp"))


def test_without_a_store_nothing_is_written_and_a_broken_file_is_recomputed(tmp_path):
    calls = []

    def compute() -> np.ndarray:
        calls.append(1)
        return np.arange(6.0).reshape(2, 3)

    use_set_store(None)
    assert stored_states("{}", compute).shape == (2, 3) and len(calls) == 1
    use_set_store(tmp_path)
    stored_states("{}", compute)
    (path,) = tmp_path.glob("*.npy")
    path.write_bytes(b"not an array")  # a torn or foreign file: computed again, rewritten
    assert np.array_equal(stored_states("{}", compute), np.arange(6.0).reshape(2, 3))
    assert len(calls) == 3 and np.array_equal(np.load(path), np.arange(6.0).reshape(2, 3))
