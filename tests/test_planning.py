"""Planning: the argmax over the set, and no demonstration handed back in a sampled set."""

from pathlib import Path

import numpy as np
import pytest

from algae import algorithm
from algae.algorithm import optimize
from algae.domains import domain_for
from algae.features.spec import FeatureSpec
from algae.planning import best_index
from algae.user.benchmark import load_benchmark
from algae.user.oracle import collect

ROOT = Path(__file__).resolve().parents[1]
GOAL = (FeatureSpec("distance", "goal"),)


def test_best_index_skips_barred_trajectories_and_refuses_to_bar_them_all():
    phi = np.array([[3.0], [2.0], [1.0]])
    assert best_index(phi, np.ones(1)) == 0
    assert best_index(phi, np.ones(1), np.array([0])) == 1
    with pytest.raises(ValueError, match="every trajectory"):
        best_index(phi, np.ones(1), np.arange(3))


@pytest.mark.parametrize("spec_file", ["spot_water_plant.yaml", "gridrobot_stove.yaml"])
def test_a_sampled_set_never_plans_a_demonstration_and_the_grid_may(spec_file, monkeypatch):
    got = collect(load_benchmark(ROOT / "scenes" / spec_file), 0, 3, 50.0, 0, 300)
    scene = got.scenes[0]
    trajectories = domain_for(scene.kind).trajectory_set(scene)
    demo = trajectories.index_of(got.demos[0])
    assert demo >= 0  # the simulated user demonstrates from the set
    # a reward of "be this demonstration": minus the distance to its states at every step
    phi = -np.linalg.norm(trajectories.states - got.demos[0], axis=-1).sum(axis=-1)
    monkeypatch.setattr(algorithm, "feature_matrix", lambda *_: phi[:, None])
    plan = optimize(scene, GOAL, np.ones(1), demos=got.demos).index
    assert (plan == demo) is trajectories.exact
    assert optimize(scene, GOAL, np.ones(1)).index == demo  # without demos nothing is barred
