"""Refinement of plans beyond the sampled set, and evaluation that normalizes over both."""

from pathlib import Path

import numpy as np
import pytest

from algae.algorithm import optimize
from algae.domains import domain_for
from algae.domains.arm import clear_of_table
from algae.domains.jaco_kinematics import forward_kinematics
from algae.errors import AlgaeError
from algae.features.spec import FeatureSpec
from algae.features.values import feature_matrix
from algae.refine import Refinement, refine
from algae.user.benchmark import load_benchmark
from algae.user.evaluation import Reward, evaluate_scene
from algae.user.oracle import sample_scenes

ROOT = Path(__file__).resolve().parents[1]
FEATURES = (FeatureSpec("distance", "goal"), FeatureSpec("tilt", "z"))
WEIGHTS = np.array([-1.0, -8.0])
QUICK = Refinement(generations=6, population=3)


@pytest.fixture(scope="module")
def arm_scenes():
    return sample_scenes(load_benchmark(ROOT / "scenes" / "jaco_orientation.yaml"), 0, 1, 60)


def learned_value(scene, states):
    return float(feature_matrix(domain_for(scene.kind), scene, states[None], FEATURES)[0] @ WEIGHTS)


def test_a_refined_arm_plan_scores_higher_keeps_its_ends_and_clears_the_table(arm_scenes):
    train = arm_scenes[0]
    plain = optimize(train, FEATURES, WEIGHTS)
    refined = optimize(train, FEATURES, WEIGHTS, QUICK)
    assert refined.index == -1  # a 60-trajectory set leaves room for a better plan
    assert refined.learned_reward > plain.learned_reward
    assert refined.learned_reward == pytest.approx(learned_value(train, refined.states))
    assert np.allclose(refined.states[[0, -1], :7], plain.states[[0, -1], :7])
    positions, _ = forward_kinematics(refined.states[None, :, :7])
    assert clear_of_table(positions, float(train.layout["table_top"]))[0]
    again = optimize(train, FEATURES, WEIGHTS, QUICK)
    assert np.array_equal(again.states, refined.states)


def test_refinement_never_returns_a_worse_plan(arm_scenes):
    train = arm_scenes[0]
    states = domain_for(train.kind).trajectory_set(train).states
    base = states[
        int(np.argmax(feature_matrix(domain_for(train.kind), train, states, FEATURES) @ WEIGHTS))
    ]
    tiny = Refinement(generations=1, population=1, amplitude=1e-6)
    out = refine(train, FEATURES, WEIGHTS, base, tiny)
    assert learned_value(train, out) >= learned_value(train, base)


def test_a_refined_spot_plan_scores_higher_and_keeps_its_ends_and_reach():
    scene = sample_scenes(load_benchmark(ROOT / "scenes" / "spot_get_watering_can.yaml"), 0, 0, 40)[
        0
    ]
    features = (FeatureSpec("distance", "goal"), FeatureSpec("robot_xy_distance", "watering_can"))
    weights = np.array([-1.0, -2.0])
    plain = optimize(scene, features, weights)
    refined = optimize(scene, features, weights, QUICK)
    assert refined.index == -1 and refined.learned_reward > plain.learned_reward
    assert np.allclose(refined.states[[0, -1]], plain.states[[0, -1]])
    reach = np.linalg.norm(refined.states[:, 3:5] - refined.states[:, 0:2], axis=-1)
    assert reach.max() <= 0.9 + 1e-9


def test_a_grid_plan_is_left_as_it_is():
    scene = sample_scenes(load_benchmark(ROOT / "scenes" / "gridrobot_stove.yaml"), 0, 0)[0]
    base = domain_for(scene.kind).trajectory_set(scene).states[3]
    assert refine(scene, (FeatureSpec("distance", "goal"),), np.array([-1.0]), base, QUICK) is base


def test_evaluation_with_refinement_normalizes_over_the_set_and_the_refined_plans(arm_scenes):
    test = arm_scenes[1]
    true = [(FeatureSpec("distance", "goal"), -1.0), (FeatureSpec("tilt", "z"), -8.0)]
    rewards = [Reward("ALGAE", 0, FEATURES, WEIGHTS), Reward("Random", -1, None, None)]
    plain = evaluate_scene(test, true, rewards, 0)
    refined = evaluate_scene(test, true, rewards, 0, QUICK)
    assert plain[0].traj_index >= 0 and refined[0].traj_index == -1
    # the learned reward is the true one, so its refined plan is the best of everything
    assert refined[0].normalized_reward == 1.0
    assert refined[1].traj_index == plain[1].traj_index  # Random is not refined
    assert 0.0 <= refined[1].normalized_reward <= plain[1].normalized_reward


@pytest.mark.parametrize(
    ("section", "message"),
    [
        ({"refine": "yes"}, "'refine' should be true or false"),
        ({"refine": True, "generations": 5}, "planning needs refine, generations"),
        (
            {"refine": True, "generations": 5, "population": 0, "amplitude": 0.3, "waves": 2},
            "should be positive",
        ),
    ],
)
def test_bad_planning_params_are_named(section, message):
    with pytest.raises(AlgaeError, match=message):
        Refinement.from_params(section, "params.yaml: planning")


def test_refinement_off_is_none():
    assert Refinement.from_params({"refine": False}, "params.yaml: planning") is None
