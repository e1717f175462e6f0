import numpy as np

from algae.baselines import full_state, random_index
from algae.domains import load_scenario
from algae.evaluation import Reward, evaluate_scene
from algae.oracle import collect
from tests.stages.conftest import ROOT


def training():
    scenario = load_scenario(ROOT / "scenes" / "gridrobot_stove.yaml")
    got = collect(scenario, 0, 3, 50.0, 2)
    return scenario, got


def test_full_state_fits_one_weight_per_state_number():
    _, got = training()
    reward = full_state(got.scenes[0], got.demos, 0.1)
    assert len(reward.features) == 9 * 2 == len(reward.weights)
    # start and goal are the same for every trajectory: their coordinates get no weight
    assert reward.weights[0] == reward.weights[1] == reward.weights[-1] == reward.weights[-2] == 0


def test_random_choice_is_seeded_per_scene():
    assert random_index(657, 0, "goal-1", "Stove") == random_index(657, 0, "goal-1", "Stove")
    picks = {random_index(657, s, "goal-1", "Stove") for s in range(20)}
    assert len(picks) > 10


def test_the_true_reward_scores_one_everywhere():
    scenario, got = training()
    true = list(scenario.true_reward)
    perfect = Reward("truth", -1, tuple(s for s, _ in true), np.array([w for _, w in true]))
    for scene in got.scenes:
        (score,) = evaluate_scene(scene, true, [perfect], 0)
        assert score.normalized_reward == 1.0 and score.split == scene.split
