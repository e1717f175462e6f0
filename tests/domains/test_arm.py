"""The JACO arm domain: scene specs, sampled scenes and sets, and its feature vocabulary."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from algae.domains import domain_for
from algae.domains.arm import CLEARANCE, end_effector
from algae.domains.jaco_kinematics import forward_kinematics
from algae.errors import AlgaeError
from algae.features.spec import FeatureSpec
from algae.user.benchmark import benchmark_of, load_benchmark
from algae.user.oracle import (
    normalized_reward,
    sample_scenes,
    score_missing_some,
    true_reward_of_set,
)

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "scenes" / "jaco_laptop.yaml"
SIZE = 120  # a small set keeps the tests fast; the pipeline's size is in params.yaml


@pytest.fixture(scope="module")
def scenes():
    return sample_scenes(load_benchmark(SPEC), 0, 2, SIZE)


def spec_data() -> dict:
    return yaml.safe_load(SPEC.read_text())


def test_scenes_share_the_start_and_shift_only_what_they_should(scenes):
    train, goals, objects = scenes[0], scenes[1:3], scenes[3:5]
    assert [s.split for s in scenes] == ["train", "goal", "goal", "object", "object"]
    for scene in goals:
        assert scene.layout["start_joints"] == train.layout["start_joints"]
        assert scene.goal != train.goal and scene.objects == train.objects
        travel = np.linalg.norm(np.subtract(scene.goal, scene.start))
        assert travel >= load_benchmark(SPEC).world.min_travel
    for scene in objects:
        assert scene.goal == train.goal
        moved = {o.type for o, t in zip(scene.objects, train.objects, strict=True) if o != t}
        assert moved == {"laptop"}
        laptop = scene.positions_of("laptop")[0]
        assert -0.4 <= laptop[0] <= 0.25 and -0.4 <= laptop[1] <= 0.4
    np.testing.assert_allclose(
        train.goal, end_effector(tuple(train.layout["goal_joints"])), atol=1e-6
    )


def test_sampling_is_deterministic_per_seed(scenes):
    again = sample_scenes(load_benchmark(SPEC), 0, 2, SIZE)
    assert [s.to_json() for s in again] == [s.to_json() for s in scenes]
    other = sample_scenes(load_benchmark(SPEC), 1, 2, SIZE)
    assert other[0].to_json() != scenes[0].to_json()


def test_the_preference_matters_in_every_scene(scenes):
    scenario = load_benchmark(SPEC)
    domain = domain_for("arm")
    for scene in scenes:
        states = domain.trajectory_set(scene).states
        truth = true_reward_of_set(scene, domain.trajectory_set(scene), scenario.true_reward)
        goal_only = domain.state_features(scene, states, FeatureSpec("distance", "goal")).sum(1)
        assert normalized_reward(truth, int(np.argmin(goal_only))) < scenario.relevance


def test_with_two_preferences_each_one_matters_on_its_own():
    """The iterative experiment's scenes need both missing features: the set's best plan for
    the true reward without either one, or without both, scores below `relevance` (so neither
    is implied by the other, as an upright cup that happens to keep off the laptop would be)."""
    scenario = load_benchmark(ROOT / "scenes" / "jaco_laptop_orientation.yaml")
    domain = domain_for("arm")
    specs = [spec for spec, _ in scenario.true_reward]
    weights = np.array([w for _, w in scenario.true_reward])
    for scene in sample_scenes(scenario, 0, 1, SIZE):
        phi = domain_feature_sums(domain, scene, specs)
        truth = phi @ weights
        # 0 is the distance to the goal; drop the laptop, the tilt, or both (the task alone)
        for dropped in ([1], [2], [1, 2]):
            kept = np.isin(np.arange(len(specs)), dropped, invert=True)
            plan = int(np.argmax(phi[:, kept] @ weights[kept]))
            assert normalized_reward(truth, plan) < scenario.relevance, dropped
        assert score_missing_some(scene, scenario.true_reward) < scenario.relevance


def domain_feature_sums(domain, scene, specs) -> np.ndarray:
    states = domain.trajectory_set(scene).states
    return np.stack([domain.state_features(scene, states, s).sum(1) for s in specs], axis=1)


def test_trajectory_sets_start_with_the_straight_line_and_clear_the_table(scenes):
    import algae.domains.arm as arm

    scene = scenes[0]
    states = domain_for("arm").trajectory_set(scene).states
    assert states.shape == (SIZE, 21, 97) and not states.flags.writeable
    start, goal = (np.array(scene.layout[k]) for k in ("start_joints", "goal_joints"))
    np.testing.assert_allclose(states[0, :, :7], np.linspace(start, goal, 21), atol=1e-12)
    np.testing.assert_allclose(states[:, 0, :7], np.tile(start, (SIZE, 1)))
    np.testing.assert_allclose(states[:, -1, :7], np.tile(goal, (SIZE, 1)))
    positions, _ = forward_kinematics(states[..., :7])
    assert positions[..., 1:7, 2].min() >= scene.layout["table_top"] + CLEARANCE - 1e-12
    np.testing.assert_allclose(
        states[..., 91:94], np.broadcast_to(scene.positions_of("human")[0], (SIZE, 21, 3))
    )
    np.testing.assert_allclose(
        states[..., 94:97], np.broadcast_to(scene.positions_of("laptop")[0], (SIZE, 21, 3))
    )
    arm._trajectory_set.cache_clear()  # rebuilt from the scene alone: the same set
    np.testing.assert_array_equal(domain_for("arm").trajectory_set(scene).states, states)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d["objects"].pop("human"), "objects needs a 'human'"),
        (lambda d: d["objects"]["laptop"].pop("region"), "objects.laptop moves in a shift"),
        (lambda d: d.update(shift_objects=["sofa"]), "unknown object 'sofa'"),
        (
            lambda d: d["preference"].append({"feature": "hover", "object": "laptop", "weight": 1}),
            "unknown feature 'hover'",
        ),
        (
            lambda d: d["preference"].append({"feature": "tilt", "object": "w", "weight": 1}),
            "takes one of x, y, z",
        ),
        (lambda d: d["preference"][1].pop("radius"), "'radius' is required"),
        (
            lambda d: d["objects"]["laptop"].update(position=[0, 0]),
            "objects.laptop.position should be a list of 3",
        ),
        (lambda d: d.update(relevance=0), "'relevance' should be a positive number"),
        (
            lambda d: d["objects"]["laptop"].update(region=[[0.25, -0.4], [-0.4, 0.4]]),
            r"objects.laptop.region should be .* with min < max",
        ),
    ],
)
def test_bad_specs_name_the_field(change, message):
    data = spec_data()
    change(data)
    with pytest.raises(AlgaeError, match=message):
        benchmark_of(data, "jaco.yaml")  # the world's fields, then the preference's


def test_query_scenes_move_every_object_within_the_workspace_in_some_draws(scenes):
    """A query scene keeps the table top and the objects' heights; in some draws every object
    moves in the plane of the workspace the end effector is drawn in, in others none does."""
    from algae.domains.arm import EE_BOX

    train = scenes[0]
    rng = np.random.default_rng(0)
    kept = moved = 0
    for _ in range(12):
        scene = domain_for(train.kind).query_scene(train, rng, "query-0")
        assert scene.layout["table_top"] == train.layout["table_top"]
        assert [(o.type, o.color, o.position[2]) for o in scene.objects] == [
            (o.type, o.color, o.position[2]) for o in train.objects
        ]
        if scene.objects == train.objects:
            kept += 1
            continue
        moved += 1
        for before, after in zip(train.objects, scene.objects, strict=True):
            assert after.position[:2] != before.position[:2]
            assert all(
                lo <= v <= hi for v, (lo, hi) in zip(after.position[:2], EE_BOX[:2], strict=True)
            )
    assert kept and moved


def test_the_table_check_on_link_frames_is_the_one_on_forward_kinematics(scenes):
    import algae.domains.arm as arm
    from algae.domains.jaco_kinematics import link_frames

    scene = scenes[0]
    q = domain_for("arm").trajectory_set(scene).states[:40, :, :7]
    q = q + np.random.default_rng(0).normal(0.0, 0.6, size=q.shape)  # some hit the table
    top = float(scene.layout["table_top"])
    expected = arm.clear_of_table(forward_kinematics(q)[0], top)
    assert 0 < expected.sum() < len(q)
    np.testing.assert_array_equal(
        arm.frames_clear_of_table(link_frames(q)[0], len(q), top), expected
    )
