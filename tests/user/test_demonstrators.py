"""The two simulated demonstrators: a Boltzmann draw from the learner's own set, and a user who
plans with their own optimizer (step by step on the grid; beyond the set on the arm and Spot)."""

from pathlib import Path

import numpy as np
import pytest

from algae.domains import domain_for
from algae.errors import AlgaeError
from algae.user.benchmark import load_benchmark
from algae.user.demonstrators import demonstrations, demonstrator_of
from algae.user.demos import sample_demonstrations
from algae.user.oracle import sample_scenes, true_reward_of_set, true_rewards_of

ROOT = Path(__file__).resolve().parents[2]


def training(name: str):
    benchmark = load_benchmark(ROOT / "scenes" / name)
    scene = sample_scenes(benchmark, 0, 1, 300)[0]
    trajectories = domain_for(scene.kind).trajectory_set(scene)
    return (
        benchmark,
        scene,
        trajectories,
        true_reward_of_set(scene, trajectories, benchmark.true_reward),
    )


def demonstrated(name: str, demonstrator: str, n: int = 3, rationality: float = 50.0, seed=0):
    benchmark, scene, trajectories, rewards = training(name)
    rng = np.random.default_rng(seed)
    made = demonstrations(
        demonstrator, scene, trajectories, rewards, benchmark.true_reward, n, rationality, rng
    )
    return made, benchmark, scene, trajectories, rewards


def test_the_set_demonstrator_is_the_boltzmann_draw_from_the_set():
    made, _, _, trajectories, rewards = demonstrated("gridrobot_stove.yaml", "set", n=5)
    picks = sample_demonstrations(rewards, 5, 50.0, np.random.default_rng(0))
    assert np.array_equal(made, trajectories.states[picks])


def test_the_grid_planner_walks_move_by_move_from_the_start_to_the_goal():
    made, _, scene, trajectories, rewards = demonstrated("gridrobot_stove.yaml", "planner", n=20)
    assert made.shape == (20, *trajectories.states.shape[1:])
    for walk in made:
        assert tuple(walk[0]) == scene.start and tuple(walk[-1]) == scene.goal
        assert np.all(np.abs(np.diff(walk, axis=0)).sum(axis=1) == 1)  # one cell a move
        assert trajectories.index_of(walk) >= 0  # every walk is in the grid's set
    best = true_rewards_of(
        scene, made, load_benchmark(ROOT / "scenes" / "gridrobot_stove.yaml").true_reward
    )
    assert best.max() == pytest.approx(rewards.max())  # careful (β = 50): some walks are best


def test_a_careless_grid_planner_wanders_and_a_careful_one_does_not():
    careless, benchmark, scene, _, rewards = demonstrated(
        "gridrobot_stove.yaml", "planner", n=30, rationality=0.0
    )
    careful, *_ = demonstrated("gridrobot_stove.yaml", "planner", n=30, rationality=500.0)
    assert len({w.tobytes() for w in careless}) > 10
    best = rewards.max()
    assert np.allclose(true_rewards_of(scene, careful, benchmark.true_reward), best)
    assert not np.allclose(true_rewards_of(scene, careless, benchmark.true_reward), best)


@pytest.mark.parametrize("name", ["jaco_laptop.yaml", "spot_sleeping_cat.yaml"])
def test_the_planner_on_the_arm_and_the_spot_demonstrates_beyond_the_set(name):
    made, benchmark, scene, trajectories, rewards = demonstrated(name, "planner")
    assert all(trajectories.index_of(d) < 0 for d in made)  # never a member of the set
    start, goal = trajectories.states[0, 0], trajectories.states[0, -1]
    assert np.allclose(made[:, 0], start) and np.allclose(made[:, -1], goal)
    values = true_rewards_of(scene, made, benchmark.true_reward)
    low, high = rewards.min(), rewards.max()
    assert np.all((values - low) / (high - low) > 0.9)  # near the set's best, or beyond it
    again, *_ = demonstrated(name, "planner")
    assert np.array_equal(made, again)  # the same stream, the same demonstrations


def test_an_unknown_demonstrator_names_the_field():
    with pytest.raises(AlgaeError, match=r"p.yaml: field 'demos.demonstrator' is 'me'"):
        demonstrator_of({"demos.demonstrator": "me"}, "p.yaml")
    assert demonstrator_of({"demos.demonstrator": "planner"}, "p.yaml") == "planner"
