"""Candidates: every kind over every object type, parameters fitted, held-out evidence."""

from pathlib import Path

import numpy as np
import pytest

from algae.domains import domain_for
from algae.features.candidates import (
    Baseline,
    Training,
    candidate_code,
    evaluate_family,
    families,
    fit_parameter,
    held_out_folds,
    known_matrices,
    known_rejected,
    rank_by_evidence,
    scene_only_candidates,
)
from algae.features.spec import FeatureSpec
from algae.features.values import code_values
from algae.user.benchmark import benchmark_of, load_benchmark
from algae.user.oracle import collect, sample_scenes

ROOT = Path(__file__).resolve().parents[2]
GOAL = (FeatureSpec("distance", "goal"),)


@pytest.mark.parametrize(
    "spec_file", ["gridrobot_stove.yaml", "jaco_laptop.yaml", "spot_water_plant.yaml"]
)
def test_every_kind_over_every_object_and_axis_and_its_code_gives_its_values(spec_file):
    scene = sample_scenes(load_benchmark(ROOT / "scenes" / spec_file), 0, 0, 60)[0]
    domain = domain_for(scene.kind)
    found = {(f.kind.name, f.object) for f in families(scene)}
    for kind in domain.kinds.values():
        targets = ("x", "y", "z") if kind.takes == "axis" else scene.object_types()
        assert {(kind.name, t) for t in targets} <= found  # the table like any other object
    states = domain.trajectory_set(scene).states[:10]
    for spec in [*scene_only_candidates(scene), *GOAL]:
        code = candidate_code(scene, spec, domain.describe(spec))
        (values,) = code_values(code, [(scene, states)])
        np.testing.assert_allclose(values, domain.state_features(scene, states, spec), atol=1e-12)
    assert candidate_code(scene, FeatureSpec("distance", "unicorn"), "x") is None


def _ranked(scenario, n_demos: int, set_size: int = 1000):
    got = collect(scenario, 0, n_demos, 50.0, 0, set_size)
    training = Training.of([(got.scenes[0], got.demos)])
    return rank_by_evidence(training, Baseline.of(known_matrices(training, GOAL), 0.1))


def hazard_scenario(radius: float):
    """A 5 x 5 grid with one hazard on the straight way, avoided within `radius` cells."""
    return benchmark_of(
        {
            "domain": "Test",
            "scenario": "Hazard",
            "task": "A robot walks to the goal.",
            "map": ". . . . .\n. . . . .\nS . X . G\n. . . . .\n. . . . .\n",
            "legend": {"S": "start", "G": "goal", "X": "hazard"},
            "objects": {"hazard": {"color": "red"}},
            "shift_object": "hazard",
            "preference": [
                {"feature": "distance", "object": "goal", "weight": -1.0},
                {"feature": "proximity", "object": "hazard", "radius": radius, "weight": -4.0},
            ],
        },
        "hazard.yaml",
    )


def test_a_grid_radius_off_any_list_is_fitted():
    scenario = hazard_scenario(2.0)
    best = _ranked(scenario, 30)[0]
    assert (best.spec.kind, best.spec.object) == ("proximity", "hazard")
    assert abs(best.spec.radius - 2.0) <= 0.25  # 1.5 and 2.5 (the old list) are not close enough


def test_an_arm_radius_round_a_new_object_type_is_fitted():
    scenario = benchmark_of(
        {
            "kind": "arm",
            "domain": "Test",
            "scenario": "Vase",
            "task": "A robot arm carries a cup from its start pose to its goal pose.",
            "objects": {
                "table": {"color": "brown", "position": [0.0, 0.0, 0.625]},
                "laptop": {"color": "gray", "position": [0.3, -0.5, 0.635]},
                "human": {"color": "tan", "position": [-0.4, 0.9, 0.9]},
                "vase": {
                    "color": "blue",
                    "position": [-0.15, 0.05, 0.8],
                    "region": [[-0.3, 0.1], [-0.2, 0.3]],
                },
            },
            "shift_objects": ["vase"],
            "preference": [
                {"feature": "distance", "object": "goal", "weight": -1.0},
                {"feature": "xy_proximity", "object": "vase", "radius": 0.15, "weight": -40.0},
            ],
        },
        "vase.yaml",
    )
    best = _ranked(scenario, 30, 400)[0]
    assert (best.spec.kind, best.spec.object) == ("xy_proximity", "vase")
    assert abs(best.spec.radius - 0.15) <= 0.05  # 0.1 and 0.2 (the old list) are not


def test_held_out_evidence_does_not_reward_a_copy_of_a_known_feature():
    scenario = load_benchmark(ROOT / "scenes" / "gridrobot_stove.yaml")
    names = [e.spec.name for e in _ranked(scenario, 3)]
    assert "distance(goal)" not in names  # the known feature itself is no candidate
    assert names[0].startswith("proximity(stove")


def test_a_held_out_demonstration_is_scored_by_every_parameter_value_not_the_best_alone():
    # one scene, two demonstrations (rows 0 and 1 of the set), one known feature and a
    # candidate column per parameter value: under `sharp` the kept demonstration (row 1) is
    # the set's extreme, which the fit likes best, and the held-out one (row 0) looks poor;
    # under `soft` both look alike
    rng = np.random.default_rng(3)
    known = rng.normal(size=(40, 1))
    sharp, soft = rng.normal(size=40), rng.normal(size=40)
    sharp[1], sharp[0] = 4.0, -2.0
    soft[0] = soft[1] = 1.5

    def option(column: np.ndarray):
        set_phi = np.hstack([known, column[:, None]])
        return ((set_phi, set_phi[[0, 1]]),)

    only_sharp = held_out_folds([option(sharp)], 0.1)
    both = held_out_folds([option(sharp), option(soft)], 0.1)
    best_fit_first = held_out_folds([option(soft), option(sharp)], 0.1)
    assert both == best_fit_first  # the order of the values does not matter
    # the soft value fits the kept demonstration worse, and still lifts the held-out one's
    # score: the best-fitting value alone would have given only_sharp's
    assert both[0] > only_sharp[0]
    alone = held_out_folds([option(soft)], 0.1)
    assert min(only_sharp[0], alone[0]) < both[0] < max(only_sharp[0], alone[0])


def test_the_parameter_fitter_is_the_one_the_candidate_search_uses():
    """LM-Feature fits a named family's parameter with fit_parameter; ALGAE's search reports
    the same value for it, so the baseline's parameters are fitted neither better nor worse."""
    scenario = load_benchmark(ROOT / "scenes" / "gridrobot_spill.yaml")
    got = collect(scenario, 0, 3, 50.0, 0)
    training = Training.of([(got.scenes[0], got.demos)])
    base = Baseline.of(known_matrices(training, GOAL), 0.1)
    fitted = 0
    for family in families(training.primary):
        if not family.parametric:
            continue
        profile, evidence = (
            fit_parameter(training, family, base),
            evaluate_family(training, family, base),
        )
        assert (profile is None) == (evidence is None)
        if profile is not None and evidence is not None:
            assert evidence.spec == family.spec(profile.value)
            assert profile.value in profile.columns and profile.grid
            fitted += 1
    assert fitted == len(training.primary.object_types())


def test_a_rejected_plan_is_evidence_for_a_feature_that_tells_it_from_the_demonstrations():
    # one known feature, three demonstrations (rows 0-2) and a plan (row 3) that the user
    # rejected; `tells` is higher on the demonstrations than on the plan, `blind` is the same
    # on all four
    rng = np.random.default_rng(5)
    known = rng.normal(size=(60, 1))
    tells, blind = rng.normal(size=60), rng.normal(size=60)
    tells[[0, 1, 2]], tells[3] = 1.0, -1.0
    blind[[0, 1, 2, 3]] = 0.3

    def folds(column: np.ndarray) -> tuple[float, ...]:
        set_phi = np.hstack([known, column[:, None]])
        return held_out_folds([((set_phi, set_phi[[0, 1, 2]]),)], 0.1, [set_phi[[3]]])

    told, saw_nothing = folds(tells), folds(blind)
    assert len(told) == 4  # three demonstrations, then the one verdict
    assert 0 < np.exp(told[-1]) <= 1
    assert told[-1] > saw_nothing[-1]  # only a feature that tells the plan apart explains it
    # a feature equal on the plan and the demonstrations, and no known difference: the
    # verdict is a coin flip whatever the fit
    same = rng.normal(size=(60, 1))
    same[[0, 1, 2, 3]] = 0.0
    options = [((same, same[[0, 1, 2]]),)]
    assert held_out_folds(options, 0.1, [same[[3]]])[-1] == pytest.approx(np.log(0.5))
    # no rejected plan: the demonstrations' folds alone, as before
    assert held_out_folds(options, 0.1, [same[:0]]) == held_out_folds(options, 0.1)


def test_the_rejected_plan_counts_in_the_evidence_as_one_more_held_out_datum():
    scenario = load_benchmark(ROOT / "scenes" / "gridrobot_spill.yaml")
    got = collect(scenario, 0, 3, 50.0, 0)
    scene = got.scenes[0]
    states = domain_for(scene.kind).trajectory_set(scene).states
    without = Training.of([(scene, got.demos)])
    goal_only = Baseline.of(known_matrices(without, GOAL), 0.1)
    plan = states[int(np.argmax(goal_only.scenes[0][0] @ np.array([-1.0])))]
    with_plan = Training.of([(scene, got.demos)], rejected=plan[None])
    plain = rank_by_evidence(without, goal_only)
    known = known_matrices(with_plan, GOAL)
    base = Baseline.of(known, 0.1, known_rejected(with_plan, GOAL, known[0][0]))
    judged = rank_by_evidence(with_plan, base)
    assert len(base.folds) == len(got.demos) + 1
    assert all(len(e.fold_gains) == len(got.demos) + 1 for e in judged)
    by_name = {e.spec.name: e for e in plain}
    for evidence in judged:
        before = by_name[evidence.spec.name]
        # the demonstrations' folds are the same; the verdict's is added to the sum
        assert evidence.fold_gains[:-1] == pytest.approx(before.fold_gains)
        assert evidence.held_out == pytest.approx(sum(evidence.fold_gains))
