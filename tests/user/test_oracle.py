"""The oracle's validation modes: the paper's (against a sampled demonstration) and the user's
own judgement (against the best trajectory under the hidden reward)."""

from pathlib import Path

import numpy as np
import pytest

from algae.domains import domain_for
from algae.errors import AlgaeError
from algae.features.values import feature_matrix
from algae.planning import best_index
from algae.protocol import planner_barred
from algae.user.benchmark import load_benchmark
from algae.user.oracle import (
    Judge,
    collect,
    validate_demo_compare,
    validate_oracle,
    validate_oracle_optimum,
)

ROOT = Path(__file__).resolve().parents[2]


def _stove(rationality: float, seed: int = 0):
    scenario = load_benchmark(ROOT / "scenes" / "gridrobot_stove.yaml")
    got = collect(scenario, seed, 3, rationality, 0)
    scene = got.scenes[0]
    domain = domain_for(scene.kind)
    trajectories = domain.trajectory_set(scene)
    reward = list(scenario.true_reward)
    phi = feature_matrix(domain, scene, trajectories.states, [s for s, _ in reward])
    return scene, got.demos, trajectories, phi, np.array([w for _, w in reward]), reward


def test_the_users_own_best_passes_where_noisy_demonstrations_fail_the_papers_oracle():
    scene, demos, trajectories, phi, weights, reward = _stove(rationality=2.0)
    best = trajectories.states[best_index(phi, weights)]
    check = validate_oracle_optimum(scene, demos, best, reward, 0.1)
    assert check.passed and check.distance == 0.0 and check.demo_id == -1
    # demonstrations this noisy are far from the best: the paper's test fails the true reward
    specs = [s for s, _ in reward]
    papers = [validate_oracle(scene, demos, best, specs, 0.1, 0, k) for k in range(4)]
    assert not all(p.passed for p in papers)


def test_a_plan_that_ignores_the_stove_fails():
    scene, demos, trajectories, phi, weights, reward = _stove(rationality=50.0)
    goal_only = best_index(phi[:, :1], weights[:1])
    assert goal_only != best_index(phi, weights)  # the shortest walk passes the stove
    check = validate_oracle_optimum(scene, demos, trajectories.states[goal_only], reward, 0.1)
    assert not check.passed and check.distance > 0.1


def test_in_a_sampled_set_the_users_best_is_one_the_planner_could_choose():
    """Where the set is a sample, the planner may not return a demonstration; nor is the
    user's best one, else a plan could fail for not being what the user already showed."""
    scenario = load_benchmark(ROOT / "scenes" / "jaco_human.yaml")
    got = collect(scenario, 0, 3, 50.0, 0, 300)
    scene = got.scenes[0]
    domain = domain_for(scene.kind)
    trajectories = domain.trajectory_set(scene)
    reward = list(scenario.true_reward)
    phi = feature_matrix(domain, scene, trajectories.states, [s for s, _ in reward])
    weights = np.array([w for _, w in reward])
    best = best_index(phi, weights)
    shown = trajectories.states[best][None]  # the user demonstrated the set's very best
    allowed = best_index(phi, weights, planner_barred(trajectories, shown))
    assert allowed != best
    plan = trajectories.states[allowed]
    check = validate_oracle_optimum(scene, shown, plan, reward, 0.1)
    assert check.passed and check.distance == 0.0


def test_the_person_like_judge_compares_the_plan_with_the_demonstrations_only():
    """demo-compare: the plan passes when its hidden reward is within tolerance of the median
    demonstration's; it fails the goal-only walk over the stove, passes the demonstration
    itself at tolerance 0, and its bar moves with the demonstrations, not with the set's best."""
    scene, demos, trajectories, phi, weights, reward = _stove(rationality=50.0)
    goal_only = trajectories.states[best_index(phi[:, :1], weights[:1])]
    assert not validate_demo_compare(scene, demos, goal_only, reward, 0.02).passed
    values = phi[[trajectories.index_of(d) for d in demos]] @ weights
    median = demos[int(np.argsort(values)[1])]
    same = validate_demo_compare(scene, demos, median, reward, 0.0)
    assert same.passed and abs(same.distance) < 1e-12 and same.demo_id == -1
    best = trajectories.states[best_index(phi, weights)]
    assert validate_demo_compare(scene, demos, best, reward, 0.0).distance <= 0.0
    # a careless user's demonstrations set a lower bar: a plan they would accept that a
    # careful user's demonstrations reject
    noisy = collect(load_benchmark(ROOT / "scenes" / "gridrobot_stove.yaml"), 0, 3, 0.5, 0).demos
    careful = validate_demo_compare(scene, demos, goal_only, reward, 0.02)
    careless = validate_demo_compare(scene, noisy, goal_only, reward, 0.02)
    assert careless.distance < careful.distance


def test_the_judge_dispatches_every_oracle_mode():
    scene, demos, trajectories, phi, weights, reward = _stove(rationality=50.0)
    best = trajectories.states[best_index(phi, weights)]
    assert Judge("demo-compare", 0.02)(scene, demos, best, reward, 0, 1).passed
    assert Judge("oracle-optimum", 0.1)(scene, demos, best, reward, 0, 1).distance == 0.0
    paper = Judge("oracle", 0.1)(scene, demos, best, reward, 0, 1)
    assert paper.demo_id in range(len(demos))
    with pytest.raises(AlgaeError, match="demo-rank"):
        Judge("demo-rank", 0.02)(scene, demos, best, reward, 0, 1)
