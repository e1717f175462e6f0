"""A JACO recording on its way in (algae/arm_recording.py): resampled, unwound, checked."""

import numpy as np
import pandas as pd
import pytest
import yaml

from algae.arm_recording import (
    JOINT_COLUMNS,
    read_arm_scene_file,
    read_arm_trajectories,
    recorded_arm_scene,
)
from algae.domains.jaco_kinematics import BASE_POSITION, load_chain
from algae.domains.jaco_states import WAYPOINTS
from algae.errors import AlgaeError
from tests.stages.conftest import ROOT

EXAMPLE = ROOT / "examples" / "jaco_candle"
FREE = ~np.isfinite(load_chain().lower)


@pytest.fixture
def example(tmp_path):
    """The shipped recording's table and a path to write a changed copy to."""
    return pd.read_csv(EXAMPLE / "demos.csv"), tmp_path / "demos.csv"


def imported(table: pd.DataFrame, path):
    table.to_csv(path, index=False)
    return read_arm_trajectories(path)


def test_the_shipped_recording_imports_resampled_by_its_clock(example):
    table, path = example
    got = imported(table, path)
    assert got.q.shape == (12, WAYPOINTS, 7) and got.resampled_by == "time"
    assert got.ids == tuple(sorted(table.demo_id.unique()))
    first = table[table.demo_id == got.ids[0]][list(JOINT_COLUMNS)].to_numpy()
    np.testing.assert_allclose(got.q[0, [0, -1]], first[[0, -1]], atol=1e-9)
    # every demonstration in one winding: the odd ones were recorded a turn further round
    assert np.abs(got.q[:, 0] - got.q[0, 0]).max() < 0.1
    scene = recorded_arm_scene(read_arm_scene_file(EXAMPLE / "scene.yaml"), got, 50, str(path))
    assert {o.type for o in scene.objects} == {"table", "candle", "fruit_bowl", "notebook"}
    # the start is a recorded first pose (the one nearest the others' end effectors)
    start = np.array(scene.layout["start_joints"])
    assert np.abs(got.q[:, 0] - start).max(axis=1).min() < 1e-6


def test_any_winding_and_wraps_at_pi_give_the_same_demonstrations(example):
    table, path = example
    want = imported(table, path).q
    wound = table.copy()
    continuous = [c for c, free in zip(JOINT_COLUMNS, FREE, strict=True) if free]
    wound[continuous] += 2 * 2 * np.pi
    np.testing.assert_allclose(imported(wound, path).q, want, atol=1e-9)
    wrapped = table.copy()
    wrapped[continuous] = (wrapped[continuous] + np.pi) % (2 * np.pi) - np.pi
    np.testing.assert_allclose(imported(wrapped, path).q, want, atol=1e-9)


def test_without_a_clock_the_waypoints_are_spaced_by_path_length(example):
    table, path = example
    table = table.drop(columns=["time"]).assign(waypoint=table.groupby("demo_id").cumcount())
    got = imported(table, path)
    assert got.resampled_by == "path length" and got.q.shape == (12, WAYPOINTS, 7)


def _nan_at(t, column, row):
    return t.astype({column: object}).assign(**{column: t[column].where(t.index != row, "nan")})


def _jump(t, column, row, size):
    return t.assign(**{column: t[column].where(t.index != row, t[column] + size)})


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda t: t.drop(columns=["joint_7"]), r"missing column 'joint_7'"),
        (lambda t: t.assign(joint_8=0.0), r"'joint_8': the JACO has 7 joints"),
        (lambda t: t.assign(**{c: np.degrees(t[c]) for c in JOINT_COLUMNS}), r"like degrees"),
        (lambda t: _nan_at(t, "joint_3", 4), r"column 'joint_3' at line 6 is 'nan'"),
        (lambda t: t.assign(time=t.time.where(t.index != 5, 0.0)), r"'time' is 0 at line 7"),
        (lambda t: _jump(t, "joint_2", 7, 2.0), r"joint_2 turns 2.0\d between line 9 .* closely"),
        (lambda t: t.assign(joint_2=t.joint_2 + 4.2), r"joint_2 spans .* beyond the joint's"),
    ],
)  # fmt: skip
def test_what_real_recordings_get_wrong_is_named(example, change, message):
    table, path = example
    with pytest.raises(AlgaeError, match=message):
        imported(change(table), path)


def test_demonstrations_that_do_not_share_a_start_are_refused(example):
    table, path = example
    moved = table.assign(joint_1=table.joint_1.where(table.demo_id != 105, table.joint_1 + 0.6))
    recorded = read_arm_scene_file(EXAMPLE / "scene.yaml")
    with pytest.raises(AlgaeError, match=r"demo_id 105 starts with its end effector .* from"):
        recorded_arm_scene(recorded, imported(moved, path), 50, str(path))


def test_an_end_effector_below_the_table_top_is_refused(example, tmp_path):
    table, path = example
    scene = yaml.safe_load((EXAMPLE / "scene.yaml").read_text())
    scene["table_top"] = 0.4
    (tmp_path / "scene.yaml").write_text(yaml.safe_dump(scene))
    recorded = read_arm_scene_file(tmp_path / "scene.yaml")
    below = r"demo_id \d+ at line \d+: the end effector .* below the table top"
    with pytest.raises(AlgaeError, match=below):
        recorded_arm_scene(recorded, imported(table, path), 50, str(path))


def test_objects_given_beside_a_base_pose_land_where_the_base_frame_puts_them(tmp_path):
    in_base = read_arm_scene_file(EXAMPLE / "scene.yaml")
    scene = yaml.safe_load((EXAMPLE / "scene.yaml").read_text())
    base, yaw = np.array([2.0, 1.0, 0.7]), np.pi / 2
    turn = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    for o in scene["objects"]:
        o["xyz"] = [float(v) for v in base + turn @ np.array(o["xyz"])]
    scene["table_top"] += float(base[2])
    scene["base"] = {"xyz": base.tolist(), "yaw": yaw}
    (tmp_path / "scene.yaml").write_text(yaml.safe_dump(scene))
    world = read_arm_scene_file(tmp_path / "scene.yaml")
    assert world.table_top == pytest.approx(in_base.table_top)
    for a, b in zip(world.objects, in_base.objects, strict=True):
        assert a[:2] == b[:2]
        np.testing.assert_allclose(a[2], b[2], atol=1e-6)
    table = next(o for o in in_base.objects if o[0] == "table")
    assert table[2] == pytest.approx((BASE_POSITION[0], BASE_POSITION[1], in_base.table_top))


def test_a_pickle_is_never_loaded(tmp_path):
    path = tmp_path / "demos.pkl"
    path.write_bytes(b"not read")
    with pytest.raises(AlgaeError, match=r"pickles are not read"):
        read_arm_trajectories(path)


def test_a_wrist_turn_before_the_hand_moves_is_kept_by_path_length(example):
    """Without a clock the spacing is by path length in joint space: a demonstration that
    first only turns joint_7 keeps that turn, and its first and last recorded states."""
    table, path = example
    first = table[table.demo_id == table.demo_id.min()].drop(columns=["time"])
    turn = pd.concat([first.iloc[[0]]] * 5, ignore_index=True)
    turn["joint_7"] = first.joint_7.iloc[0] + np.linspace(0.0, 0.9, 5)
    rest = first.assign(joint_7=first.joint_7 + 0.9)
    demo = pd.concat([turn, rest.iloc[1:]], ignore_index=True)
    demo = demo.assign(waypoint=np.arange(len(demo)))
    got = imported(demo, path)
    np.testing.assert_allclose(got.q[0, 0], demo[list(JOINT_COLUMNS)].to_numpy()[0], atol=1e-9)
    np.testing.assert_allclose(got.q[0, -1], demo[list(JOINT_COLUMNS)].to_numpy()[-1], atol=1e-9)
    assert 0.0 < got.q[0, 1, 6] - got.q[0, 0, 6] < 0.9  # the turn is spread over waypoints


def test_a_clock_that_runs_back_is_refused_where_it_does(example):
    table, path = example
    table.loc[[3, 4], "time"] = table.loc[[4, 3], "time"].to_numpy()
    with pytest.raises(AlgaeError, match=r"column 'time' is [\d.]+ at line 6, not later"):
        imported(table, path)


@pytest.mark.parametrize("name", ["goal", "Start"])
def test_an_object_named_like_the_scenes_own_start_or_goal_is_refused(tmp_path, name):
    scene = yaml.safe_load((EXAMPLE / "scene.yaml").read_text())
    scene["objects"][0]["name"] = name
    (tmp_path / "scene.yaml").write_text(yaml.safe_dump(scene))
    with pytest.raises(AlgaeError, match=rf"'{name.lower()}' names the scene's own"):
        read_arm_scene_file(tmp_path / "scene.yaml")


def _same_hand_other_arm(q: np.ndarray, turn: float = 3.0) -> np.ndarray:
    """A pose whose end effector is where q's is, with the base joint turned by `turn` and
    the others moved to bring the end effector back over it (a numerical inverse
    kinematics): the arm reaching over its own base."""
    from scipy.optimize import least_squares

    from algae.domains.jaco_kinematics import forward_kinematics

    target = forward_kinematics(q[None])[0][0, 6]
    fixed = q[0] + turn
    others = [1, 2, 3, 4, 5, 6]

    def miss(free: np.ndarray) -> np.ndarray:
        pose = q.copy()
        pose[others], pose[0] = free, fixed
        return forward_kinematics(pose[None])[0][0, 6] - target

    found = least_squares(miss, q[others])
    pose = q.copy()
    pose[others], pose[0] = found.x, fixed
    return pose


def test_a_start_held_in_another_arm_configuration_is_judged_by_the_end_effector(example):
    from algae.arm_recording import POSE_TOLERANCE, held_pose
    from algae.domains.jaco_kinematics import forward_kinematics

    table, path = example
    recording = imported(table, path)
    starts = recording.q[:, 0].copy()
    flipped = _same_hand_other_arm(starts[0])
    hands = forward_kinematics(np.stack([starts[0], flipped]))[0][:, 6]
    assert np.linalg.norm(hands[0] - hands[1]) < 0.01  # the same hand position, another arm
    assert np.abs(flipped - starts[0]).max() > 2.0
    starts[0] = flipped
    pose, off = held_pose(starts)
    assert off.max() <= POSE_TOLERANCE  # accepted: the end effectors agree
    assert any(np.array_equal(pose, s) for s in starts)  # a pose a person held
    # the mean of the joint angles, as the importer took before, lands far from a start
    mean_hand = forward_kinematics(starts.mean(axis=0)[None])[0][0, 6]
    assert np.linalg.norm(forward_kinematics(starts)[0][:, 6] - mean_hand, axis=1).max() > 0.1


def test_a_height_in_an_error_is_in_the_scene_files_frame(example, tmp_path):
    table, path = example
    scene = yaml.safe_load((EXAMPLE / "scene.yaml").read_text())
    base_z = 0.8  # the base stands 0.8 m up in the frame of the file's objects and table top
    scene["base"] = {"xyz": [0.0, 0.0, base_z], "yaw": 0.0}
    scene["table_top"] = 0.4 + base_z
    for o in scene["objects"]:
        o["xyz"][2] += base_z
    (tmp_path / "scene.yaml").write_text(yaml.safe_dump(scene))
    recorded = read_arm_scene_file(tmp_path / "scene.yaml")
    with pytest.raises(AlgaeError, match=r"below the table top \(1\.200 m in the scene file") as e:
        recorded_arm_scene(recorded, imported(table, path), 50, str(path))
    z = float(str(e.value).split("at z ")[1].split(" m")[0])
    assert base_z < z < 0.4 + base_z  # the end effector's height in the file's frame


def test_the_recorded_demonstrations_are_members_of_the_set_they_are_scored_against(example):
    """Over a set that lacks them a feature telling recorded from sampled has no bound; as
    members they are scored as the benchmark's demonstrations are, and barred from plans."""
    from algae.domains import domain_for
    from algae.domains.arm import state_objects
    from algae.domains.jaco_states import state_vectors

    table, path = example
    recording = imported(table, path)
    scene = recorded_arm_scene(read_arm_scene_file(EXAMPLE / "scene.yaml"), recording, 40, "x")
    trajectories = domain_for(scene.kind).trajectory_set(scene)
    demos = state_vectors(recording.q, *state_objects(scene))
    last = len(trajectories) - len(demos)
    assert [trajectories.index_of(d) for d in demos] == [last + i for i in range(len(demos))]
    assert "recorded" not in scene.public_dict()["layout"]
    # beside the sampler's 40, paths bent around each demonstration: they start where it does
    # and lie nearer to it than the sampler's own draws do
    around = trajectories.states[40:last]
    assert 0 < len(around) <= -(-40 // len(demos)) * len(demos)
    joints = trajectories.states[..., :7]

    def gap(paths):  # each path's mean joint distance from the nearest demonstration
        apart = np.abs(paths[:, None] - demos[None, ..., :7]).max(axis=-1)
        return apart.mean(axis=-1).min(axis=1)

    assert np.median(gap(joints[40:last])) < np.median(gap(joints[:40]))
