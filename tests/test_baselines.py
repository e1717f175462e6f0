import numpy as np
import pytest

from algae.baselines import (
    full_state,
    lm_feature,
    lm_reward,
    names_vocabulary_families,
    random_index,
)
from algae.domains import domain_for
from algae.features.candidates import scene_only_candidates
from algae.features.ranking import UniformPrior
from algae.features.spec import CODE, FeatureSpec, parse_name
from algae.lm.backends import ReplayBackend
from algae.lm.cache import ResponseCache
from algae.lm.offline import OfflineBackend
from algae.lm.session import Session
from algae.user.benchmark import load_benchmark
from algae.user.evaluation import Reward, evaluate_scene
from algae.user.oracle import collect, sample_scenes
from tests.features.test_candidates import hazard_scenario
from tests.stages.conftest import ROOT

GOAL = (FeatureSpec("distance", "goal"),)
PROMPTS = ROOT / "prompts"


def training():
    scenario = load_benchmark(ROOT / "scenes" / "gridrobot_stove.yaml")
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


def _offline(tmp_path) -> Session:
    return Session(OfflineBackend(UniformPrior()), ResponseCache(tmp_path))


def test_lm_feature_fits_the_radius_to_the_demonstrations(tmp_path):
    """The model names "how close to the hazard"; how close, the demonstrations say: drawn
    keeping 3 cells away, the fitted radius lies near 3, far from the scene's typical 1.41."""
    got = collect(hazard_scenario(3.0), 0, 3, 50.0, 0)
    train = got.scenes[0]
    (typical,) = [c.radius for c in scene_only_candidates(train) if c.kind == "proximity"]
    reward = lm_feature(_offline(tmp_path), PROMPTS, train, got.demos, GOAL, ["to goal"], 0.1)
    (fitted,) = [
        parse_name(s.name, "test").radius for s in reward.features if s.name.startswith("prox")
    ]
    assert abs(typical - 3.0) > 1.0
    assert abs(fitted - 3.0) < 0.5
    (feature,) = [s for s in reward.features if s.name.startswith("prox")]
    assert feature.kind == CODE and f"r = {fitted!r}" in (feature.code or "")  # checked code
    assert len(reward.weights) == len(reward.features)


def test_lm_reward_offline_weights_no_avoidance_term_positively(tmp_path):
    """Through the session, the checks and the sandbox: distance to the goal and closeness to
    every object, each kept low (negative weights), none sought."""
    scene = sample_scenes(load_benchmark(ROOT / "scenes" / "gridrobot_spill.yaml"), 5, 0)[0]
    reward = lm_reward(_offline(tmp_path), PROMPTS, scene)
    specs = [parse_name(s.name, "test") for s in reward.features]
    assert specs[0] == GOAL[0] and reward.weights[0] < 0
    kinds = domain_for(scene.kind).kinds
    assert {s.object for s in specs[1:]} == set(scene.object_types())
    assert all(kinds[s.kind].parameter == "radius" for s in specs[1:])
    assert (reward.weights < 0).all()


@pytest.mark.parametrize(
    ("identity", "ours"),
    [
        ({"backend": "offline", "prior": "none"}, True),
        ({"backend": "anthropic", "model": "claude"}, False),
        ({"backend": "openai", "model": "gpt-4o"}, False),
    ],
)
def test_only_the_offline_vocabulary_has_its_parameters_refitted(tmp_path, identity, ours):
    """A replay keys as the backend it replays: the offline one's answers are refitted, a
    model's (its own code, its own constants) stay as it wrote them."""
    replay = Session(ReplayBackend(identity), ResponseCache(tmp_path))
    assert names_vocabulary_families(replay) == ours
    assert names_vocabulary_families(_offline(tmp_path))


def test_the_baselines_fit_the_asked_demonstrations_too():
    """Like for like: a demonstration given in another scene (where ALGAE asked) enters the
    baselines' fits as it enters ALGAE's."""
    _, got = training()
    scene, other = got.scenes[0], got.scenes[1]
    domain = domain_for(other.kind)
    walks = domain.trajectory_set(other).states
    asked = [(other, walks[:1])]
    alone = full_state(scene, got.demos, 0.1)
    with_asked = full_state(scene, got.demos, 0.1, asked)
    assert not np.allclose(alone.weights, with_asked.weights)
