"""The simulated Spot: scene sampling with its shifts, trajectory sets and features."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from algae.domains.mobile import HAND_Z, REACH, MobileDomain
from algae.errors import AlgaeError
from algae.features.spec import FeatureSpec
from algae.user.benchmark import benchmark_of, load_benchmark
from algae.user.oracle import sample_scenes, score_missing_some

ROOT = Path(__file__).resolve().parents[2]
SPECS = ("spot_get_watering_can", "spot_water_plant", "spot_throw_away_rag")
SIZE = 200


@pytest.fixture(scope="module", params=SPECS)
def sampled(request):
    scenario = load_benchmark(ROOT / "scenes" / f"{request.param}.yaml")
    return scenario, sample_scenes(scenario, 1, 3, set_size=SIZE)


def test_shifts_change_only_what_they_should(sampled):
    scenario, scenes = sampled
    train = scenes[0]
    positions = {s.scene_id: {o.type: o.position for o in s.objects} for s in scenes}
    for scene in scenes[1:]:
        assert scene.layout["start_pose"] == train.layout["start_pose"]
        moved = {t for t, p in positions[scene.scene_id].items() if p != positions["train"][t]}
        if scene.split == "goal":
            assert scene.goal != train.goal and not moved
        else:
            assert scene.layout["goal_pose"] == train.layout["goal_pose"]
            assert moved == set(scenario.world.shift_objects)
    (x0, x1), (y0, y1) = scenario.world.safe_zone
    for scene in scenes:
        x, y, _ = scene.goal
        assert x0 <= x <= x1 and y0 <= y <= y1


def test_sampling_is_deterministic_and_the_preference_matters(sampled):
    scenario, scenes = sampled
    again = sample_scenes(scenario, 1, 3, set_size=SIZE)
    assert [s.to_json() for s in again] == [s.to_json() for s in scenes]
    for scene in scenes:
        assert score_missing_some(scene, scenario.true_reward) < scenario.relevance


def test_sets_start_with_the_straight_path_and_stay_feasible(sampled):
    _, scenes = sampled
    scene = scenes[0]
    states = MobileDomain().trajectory_set(scene).states
    assert states.shape == (SIZE, 5, 10) and not states.flags.writeable
    # the layout rounds poses to 1e-6 and the set renormalizes the rounded quaternions
    start = np.broadcast_to(scene.layout["start_pose"], (SIZE, 10))
    np.testing.assert_allclose(states[:, 0], start, atol=1e-6)
    goal = np.array(scene.layout["goal_pose"])
    last = states[:, -1]
    sign = np.sign(last[:, 6:] @ goal[6:])[:, None]  # q and -q are the same rotation
    np.testing.assert_allclose(last[:, :6], np.broadcast_to(goal[:6], (SIZE, 6)), atol=1e-6)
    np.testing.assert_allclose(last[:, 6:] * sign, np.broadcast_to(goal[6:], (SIZE, 4)), atol=1e-6)
    np.testing.assert_allclose(states[0, 2, :3], (states[0, 0, :3] + states[0, -1, :3]) / 2)
    reach = np.linalg.norm(states[..., 3:5] - states[..., 0:2], axis=-1)
    assert reach.max() <= REACH + 1e-9
    assert HAND_Z[0] <= states[..., 5].min() and states[..., 5].max() <= HAND_Z[1]
    np.testing.assert_allclose(np.linalg.norm(states[..., 6:], axis=-1), 1.0)
    assert np.ptp(states[:, 2, 0]) > 0.5  # the deformations really move the body


def test_features_measure_what_they_say(sampled):
    _, scenes = sampled
    scene = scenes[0]
    (pot,) = scene.positions_of("plant_pot")
    upright = [0.0, 0.0, 0.0, 1.0]
    state = np.array([[0.0, 0.0, 0.5, *(pot[:2] + np.array([0.3, 0.4])), pot[2] + 0.5, *upright]])
    domain = MobileDomain()

    def value(kind, obj, radius=None):
        return domain.state_features(scene, state, FeatureSpec(kind, obj, radius=radius))[0]

    assert value("hand_xy_distance", "plant_pot") == pytest.approx(0.5)
    assert value("hand_z_distance", "plant_pot") == pytest.approx(0.5)
    assert value("hand_height_above", "plant_pot", 0.3) == pytest.approx(0.2)
    assert value("hand_xy_proximity", "plant_pot", 0.8) == pytest.approx(0.3)
    assert value("hand_tilt", "z") == pytest.approx(0.0)
    on_its_side = state.copy()
    on_its_side[0, 6:] = [np.sin(np.pi / 4), 0.0, 0.0, np.cos(np.pi / 4)]  # 90 degrees about x
    assert domain.state_features(scene, on_its_side, FeatureSpec("hand_tilt", "z"))[0] == (
        pytest.approx(1.0)
    )


def spec_data() -> dict:
    return yaml.safe_load((ROOT / "scenes" / "spot_water_plant.yaml").read_text())


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d["objects"]["plant_pot"].pop("heights"), "needs a 'region' or 'heights'"),
        (lambda d: d["objects"]["plant_pot"].update(heights=[0.7, 0.2]), "heights should be"),
        (lambda d: d.update(safe_zone=[[0, 1]]), "safe_zone should be"),
        (lambda d: d.update(shift_objects=["sofa"]), "unknown object 'sofa'"),
        (
            lambda d: d["preference"].append({"feature": "hover", "object": "apple", "weight": 1}),
            "unknown feature 'hover'",
        ),
        (lambda d: d["preference"][1].pop("radius"), "'radius' is required"),
        (lambda d: d["preference"][1].pop("weight"), r"preference\[1\] needs a numeric 'weight'"),
        (lambda d: d["objects"]["apple"].update(position=[0, 0]), "apple.position should be"),
    ],
)
def test_bad_specs_name_the_field(change, message):
    data = spec_data()
    change(data)
    with pytest.raises(AlgaeError, match=message):
        benchmark_of(data, "spot.yaml")  # the world's fields, then the preference's


def test_query_scenes_move_every_object_in_the_crossed_floor_and_heights_in_some_draws(sampled):
    """A query scene's objects either stay, or all move: within the box the training start
    and goal span, to heights between the lowest and the highest of the scene's objects."""
    _, scenes = sampled
    train = scenes[0]
    (x0, y0), (x1, y1) = np.sort([train.start[:2], train.goal[:2]], axis=0)
    tops = [o.position[2] for o in train.objects]
    rng = np.random.default_rng(0)
    kept = moved = 0
    for _ in range(12):
        scene = MobileDomain().query_scene(train, rng, "query-0")
        assert [(o.type, o.color) for o in scene.objects] == [
            (o.type, o.color) for o in train.objects
        ]
        if scene.objects == train.objects:
            kept += 1
            continue
        moved += 1
        for o in scene.objects:
            x, y, z = o.position
            assert x0 <= x <= x1 and y0 <= y <= y1 and min(tops) <= z <= max(tops)
    assert kept and moved
