"""What every domain shares: here, how sampled trajectory sets are kept in memory."""

import numpy as np

from algae.domains import base
from algae.domains.base import TrajectorySet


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
