"""Asking for one more demonstration where the evidence cannot decide (algae/asking.py)."""

from pathlib import Path

import numpy as np

from algae.algorithm import fit
from algae.asking import choose_query_scene, find_tie, lead_standard_error
from algae.domains import domain_for
from algae.features.candidates import Evidence, Training
from algae.features.spec import FeatureSpec
from algae.irl import fit_maxent, fit_maxent_scenes
from algae.user.benchmark import load_benchmark
from algae.user.oracle import answer_query, collect

ROOT = Path(__file__).resolve().parents[1]
GOAL = [FeatureSpec("distance", "goal")]


def _stove(seed: int = 0):
    scenario = load_benchmark(ROOT / "scenes" / "gridrobot_stove.yaml")
    got = collect(scenario, seed, 3, 50.0, 0)
    return scenario, Training.of([(got.scenes[0], got.demos)])


def test_a_tie_is_raised_below_the_margin_against_another_family():
    _, training = _stove()
    tie = find_tie(training, GOAL, 0.1, margin=1e9)
    assert tie is not None and tie.best.spec.kind == "proximity"
    assert (tie.rival.spec.kind, tie.rival.spec.object) != (tie.best.spec.kind, "stove")
    assert tie.margin == tie.best.held_out - tie.rival.held_out
    assert tie.contenders[:2] == (tie.best, tie.rival)
    families = [(c.spec.kind, c.spec.object) for c in tie.contenders]
    assert len(families) == len(set(families))  # one per family
    assert find_tie(training, GOAL, 0.1, margin=-1.0) is None


def test_the_evidence_is_the_sum_of_one_gain_per_held_out_demonstration():
    _, training = _stove(2)
    tie = find_tie(training, GOAL, 0.1, margin=1e9)
    for candidate in tie.contenders:
        assert len(candidate.fold_gains) == 3
        assert np.isclose(sum(candidate.fold_gains), candidate.held_out)


def test_a_lead_that_one_demonstration_makes_has_a_standard_error():
    spec = FeatureSpec("distance", "goal")

    def made(*gains: float) -> Evidence:
        return Evidence(spec, sum(gains), 0.0, gains)

    nothing = made(0.0, 0.0, 0.0)
    assert lead_standard_error(made(1.0, 1.0, 1.0), nothing) == 0.0  # every demonstration
    alone = lead_standard_error(made(2.34, -0.28, 0.31), nothing)
    assert np.isclose(alone, np.sqrt(3) * np.std([2.34, -0.28, 0.31], ddof=1))
    assert lead_standard_error(made(2.0), made(1.0)) == 0.0  # nothing held out


def test_a_lead_above_the_margin_is_a_tie_within_its_standard_errors():
    _, training = _stove(2)  # demonstrations that differ: the lead has a standard error
    tie = find_tie(training, GOAL, 0.1, margin=1e9)
    lead, error = tie.margin, tie.standard_error
    assert error > 0 and error == lead_standard_error(tie.best, tie.rival)
    assert find_tie(training, GOAL, 0.1, margin=0.0) is None
    assert find_tie(training, GOAL, 0.1, 0.0, standard_errors=0.5 * lead / error) is None
    tied = find_tie(training, GOAL, 0.1, 0.0, standard_errors=2.0 * lead / error)
    assert tied is not None and tied.margin == lead
    assert tied.rival in tied.contenders  # a contender by its standard errors alone (margin 0)
    _, same = _stove(0)  # three equal demonstrations: a lead no error can undo
    assert find_tie(same, GOAL, 0.1, 0.0, standard_errors=1e9) is None


def test_the_query_scene_has_the_training_objects_and_is_where_the_rewards_disagree():
    _, training = _stove()
    tie = find_tie(training, GOAL, 0.1, margin=1e9)

    def chosen(seed: int):
        return choose_query_scene(training, GOAL, tie, 0.1, np.random.default_rng(seed), 6)

    first = chosen(0)
    train = training.primary
    assert first.scene.split == "query"
    kinds = sorted((o.type, o.color) for o in train.objects)
    assert sorted((o.type, o.color) for o in first.scene.objects) == kinds
    assert (first.scene.start, first.scene.goal) != (train.start, train.goal)
    assert 0 < first.information <= np.log(len(tie.contenders))
    assert chosen(0) == first  # the learner's own stream: the same scene every run


def test_a_query_scene_that_tells_too_little_is_not_asked_in():
    _, training = _stove()
    tie = find_tie(training, GOAL, 0.1, margin=1e9)

    def chosen(least: float):
        rng = np.random.default_rng(0)
        return choose_query_scene(training, GOAL, tie, 0.1, rng, 6, min_information=least)

    best = chosen(0.0)
    assert chosen(0.999 * best.information) == best
    assert chosen(best.information) is None  # no draw tells more than the best one


def test_the_answer_is_one_demonstration_from_the_query_scenes_set():
    scenario, training = _stove()
    tie = find_tie(training, GOAL, 0.1, margin=1e9)
    query = choose_query_scene(training, GOAL, tie, 0.1, np.random.default_rng(0), 6).scene
    states = answer_query(query, scenario.true_reward, 50.0, np.random.default_rng(1))
    trajectories = domain_for(query.kind).trajectory_set(query)
    assert states.shape == (1, *trajectories.states.shape[1:])
    assert trajectories.index_of(states[0]) >= 0


def test_irl_over_two_scenes_sums_their_likelihoods():
    rng = np.random.default_rng(0)
    phi = rng.normal(size=(50, 3))
    first, second = phi[[1, 2]], phi[[7]]
    both = fit_maxent_scenes([(phi, first), (phi, second)], 0.1)
    pooled = fit_maxent(phi, np.vstack([first, second]), 0.1)  # one set: the same likelihood
    np.testing.assert_allclose(both.weights, pooled.weights, atol=1e-8)
    other = rng.normal(size=(40, 3))
    apart = fit_maxent_scenes([(phi, first), (other, other[[3]])], 0.1)
    assert not np.allclose(apart.weights, pooled.weights)


def test_a_demonstration_in_an_asked_scene_moves_the_fit():
    scenario, training = _stove()
    tie = find_tie(training, GOAL, 0.1, margin=1e9)
    query = choose_query_scene(training, GOAL, tie, 0.1, np.random.default_rng(0), 6).scene
    answer = answer_query(query, scenario.true_reward, 50.0, np.random.default_rng(1))
    specs = [*GOAL, tie.best.spec]
    alone = fit(training.primary, training.demos[0], specs, 0.1)
    asked = fit(training.primary, training.demos[0], specs, 0.1, [(query, answer)])
    assert not np.allclose(alone.weights, asked.weights)
