"""What every domain shares: here, how sampled trajectory sets are kept, in memory and between
stages, and how a trajectory is found in its set."""

import json

import numpy as np
import pytest

from algae.domains import base
from algae.domains.base import TrajectorySet
from algae.features.vocabulary import lasting
from algae.store import ArrayStore, array_name


def test_sets_are_kept_by_their_bytes_and_the_least_recently_used_go_first(monkeypatch):
    one_set = np.zeros((10, 4, 3))  # 960 bytes
    monkeypatch.setattr(base, "SET_CACHE_BYTES", 3 * one_set.nbytes)
    built: list[str] = []

    @base.kept_sets
    def sample(scene_json: str) -> TrajectorySet:
        built.append(scene_json)
        return TrajectorySet(states=one_set.copy(), exact=False)

    first = sample("a")
    assert sample("a") is first and built == ["a"]
    sample("b"), sample("c"), sample("a")  # a used last: b is the oldest
    sample("d")  # over three sets' bytes: b goes
    sample("a"), sample("c"), sample("d")
    assert built == ["a", "b", "c", "d"]
    sample("b")
    assert built == ["a", "b", "c", "d", "b"]


def test_a_set_larger_than_the_budget_is_built_each_time_and_never_kept(monkeypatch):
    monkeypatch.setattr(base, "SET_CACHE_BYTES", 100)
    built: list[str] = []

    @base.kept_sets
    def sample(scene_json: str) -> TrajectorySet:
        built.append(scene_json)
        return TrajectorySet(states=np.zeros((10, 4, 3)), exact=False)

    sample("a"), sample("a")
    assert built == ["a", "a"]


def _scene_json(name: str, split: str) -> str:
    return json.dumps({"name": name, "split": split})


def _sampler(built: list[str], exact: bool = False):
    """A fresh kept_sets(stored=True) of one build function, as a new stage's process has."""

    def sample(scene_json: str) -> TrajectorySet:
        built.append(json.loads(scene_json)["name"])
        rng = np.random.default_rng(len(scene_json))
        return TrajectorySet(states=rng.normal(size=(10, 4, 3)), exact=exact)

    return base.kept_sets(sample, stored=True)


@pytest.fixture
def store(tmp_path):
    kept = ArrayStore(tmp_path)
    base.keep_sets_in(kept)
    yield kept
    base.keep_sets_in(None)


def test_a_learner_scene_s_set_is_read_by_the_next_stage_instead_of_sampled(store, tmp_path):
    """The first stage samples the training scene's set and stores it; a later stage (a new
    process: nothing kept in memory) reads the same numbers, as a lasting array, without
    sampling."""
    built: list[str] = []
    first = _sampler(built)(_scene_json("a", "train"))
    assert built == ["a"] and len(list(tmp_path.rglob("*.npy"))) == 1
    again = _sampler(built)(_scene_json("a", "train"))
    assert built == ["a"] and not again.exact
    np.testing.assert_array_equal(again.states, first.states)
    assert lasting(again.states)
    _sampler(built)(_scene_json("q", "query"))
    _sampler(built)(_scene_json("q", "query"))
    assert built == ["a", "q"]


def test_test_scenes_exact_sets_and_unstored_domains_are_never_stored(store, tmp_path):
    built: list[str] = []
    _sampler(built)(_scene_json("g", "goal"))  # a test scene: evaluation reads it alone
    _sampler(built, exact=True)(_scene_json("e", "train"))  # enumerated, not sampled
    base.kept_sets(lambda j: TrajectorySet(np.zeros((2, 2, 2)), False))(_scene_json("u", "train"))
    assert not list(tmp_path.rglob("*.npy"))
    _sampler(built)(_scene_json("g", "goal"))
    assert built == ["g", "e", "g"]


def test_without_a_store_every_stage_samples_its_sets(tmp_path):
    built: list[str] = []
    _sampler(built)(_scene_json("a", "train"))
    _sampler(built)(_scene_json("a", "train"))
    assert built == ["a", "a"] and not list(tmp_path.rglob("*"))


def test_a_stored_set_is_keyed_by_the_scene_and_the_function_that_samples_it(store):
    built: list[str] = []
    _sampler(built)(_scene_json("a", "train"))
    _sampler(built)(_scene_json("b", "train"))

    def other(scene_json: str) -> TrajectorySet:
        built.append("other")
        return TrajectorySet(states=np.ones((10, 4, 3)), exact=False)

    assert base.kept_sets(other, stored=True)(_scene_json("a", "train")).states.sum() == 120
    assert built == ["a", "b", "other"]


def test_index_of_finds_a_member_and_nothing_that_differs_anywhere():
    rng = np.random.default_rng(0)
    states = rng.normal(size=(50, 7, 5))
    states[20] = states[3]
    states[20, 0, 0] += 1.0  # as the member at the middle waypoint, not at the first
    trajectories = TrajectorySet(states=states, exact=False)
    assert trajectories.index_of(states[3] + 1e-12) == 3
    assert trajectories.index_of(states[20]) == 20
    assert trajectories.index_of(states[3][:-1]) == -1
    assert trajectories.index_of(states[3] + 0.5) == -1


def test_a_set_is_named_by_its_key_whether_sampled_or_read_from_the_store(store):
    """What keys values by a set's numbers (features/values.py) goes by the set's name instead
    of hashing it: the same name for the same scene's set in every stage, sampled or read."""

    def sample(scene_json: str) -> TrajectorySet:
        states = np.random.default_rng(len(scene_json)).normal(size=(10, 4, 3))
        states.setflags(write=False)
        return TrajectorySet(states=states, exact=False)

    sampled = base.kept_sets(sample, stored=True)(_scene_json("a", "train")).states
    read = base.kept_sets(sample, stored=True)(_scene_json("a", "train")).states
    other = base.kept_sets(sample, stored=True)(_scene_json("b", "train")).states
    assert read is not sampled and array_name(read) == array_name(sampled) is not None
    assert array_name(other) not in (None, array_name(sampled))
