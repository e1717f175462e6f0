"""Demonstrations recorded on a JACO arm (joint angles), and the scene they were given in,
turned into the learner-visible scene and demonstrations the ALGAE loop reads.

A recording has no hidden reward, so only demo-rank validation applies to it. Both files are
untrusted input (algae/recordings.py reads what every robot's recording shares).

Trajectory file (CSV or Parquet), one row per waypoint:
    demo_id, time (seconds) or waypoint (0, 1, 2, ...), joint_1, ..., joint_7
in radians. A demonstration may have any number of waypoints (at least 2); each is resampled
to the domain's 21, at equal steps of time where the file has a `time` column, else of the
path length in joint space. Angles of any winding up to four turns are accepted: a
continuous joint may be wound past 2π or wrap at ±π between rows; each demonstration is
unwound to a continuous path, its continuous joints start within [-π, π) as the domain's own
poses do (the first demonstration's turn, to which the others are brought), and its limited
joints are brought within their limits by whole turns. Start and goal are checked in task
space: every demonstration's first (last) end-effector position lies within POSE_TOLERANCE of
the start (goal), so demonstrations may hold the arm in different configurations (an elbow
or a wrist flipped); the start and the goal are the recorded first and last poses whose end
effectors lie nearest the demonstrations' median ones (a pose a person held, where a mean of
joint angles across configurations would be none). Every number in an error is in the
scene file's frame and units.

Scene file (YAML or JSON): `task` (one sentence), `table_top` (the table top's height, m),
`objects` (a list of `{name, xyz}`, optional `color`; any names, which the features use as
object types), optionally `base` (`{xyz, yaw}`: where the arm's base stands, in the frame the
objects and the table top are given in; without it they are in the base's own frame, x ahead
of the arm, z up) and `scenario` (a label; default the file's name). The table is an object
too (at the table top, below the base, unless the file places it).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from algae.domains.arm import arm_scene
from algae.domains.base import Scene, recording_scene
from algae.domains.jaco_kinematics import BASE_POSITION, forward_kinematics, load_chain
from algae.domains.jaco_states import WAYPOINTS
from algae.errors import AlgaeError
from algae.recordings import (
    KNOWN_COLORS,
    demonstrations,
    path_length,
    read_table,
    require_columns,
    resample,
    row_label,
    scenario_label,
    scene_mapping,
    scene_objects,
)

DOMAIN = "JACO"
JOINTS = 7
JOINT_COLUMNS = tuple(f"joint_{i}" for i in range(1, JOINTS + 1))
#: The largest turn (rad) of a joint between two recorded waypoints, once wraps at ±π are
#: undone: more is a gap in the recording, or angles in degrees.
LARGEST_STEP = np.pi / 2
#: Angles beyond this many turns are not a winding but another unit.
LARGEST_TURNS = 4
#: How far (m) one demonstration's first or last end-effector position may be from that of
#: the start or goal pose: the demonstrations of one scene share a start and a goal.
POSE_TOLERANCE = 0.1
#: How far (rad) past a joint's limit a recorded angle may lie (encoder noise at a limit): it
#: is taken as the limit.
LIMIT_TOLERANCE = 0.05
_SCENE_FIELDS = ("task", "table_top", "objects", "base", "scenario")


@dataclass(frozen=True)
class ArmRecording:
    """The demonstrations of a trajectory file, in the order of their demo_id."""

    q: np.ndarray  # (n_demos, WAYPOINTS, 7), radians, one winding
    ids: tuple[int, ...]
    #: each demonstration's recorded waypoints, unwound (n_i, 7), and their table rows
    recorded: tuple[tuple[np.ndarray, np.ndarray], ...]
    resampled_by: str  # "time" or "path length"


@dataclass(frozen=True)
class ArmRecordedScene:
    """The scene in the domain's frame: the task, the table top's height and the objects."""

    scenario: str
    task: str
    table_top: float
    objects: tuple[tuple[str, str, tuple[float, float, float]], ...]
    #: what to add to a height in the domain's frame to give it in the scene file's
    height_offset: float = 0.0


def read_arm_trajectories(path: Path) -> ArmRecording:
    """Every demonstration unwound, brought to one winding and resampled to WAYPOINTS."""
    table = read_table(path)
    extra = sorted(
        c
        for c in map(str, table.columns)
        if re.fullmatch(r"joint_\d+", c) and c not in JOINT_COLUMNS
    )
    if extra:
        raise AlgaeError(
            f"{path}: column '{extra[0]}': the JACO has {JOINTS} joints, joint_1 to joint_{JOINTS}"
        )
    require_columns(
        table,
        ("demo_id", *JOINT_COLUMNS),
        path,
        " (and 'time' or 'waypoint'); for a Spot recording, give --robot spot",
    )
    found = demonstrations(table, path, JOINT_COLUMNS, "time", "waypoint", at_least=2)
    chain = load_chain()
    free = ~np.isfinite(chain.lower)  # the continuous joints
    recorded: list[tuple[np.ndarray, np.ndarray]] = []
    resampled: list[np.ndarray] = []
    for d in found:
        q = _unwound(d.states, d.demo_id, d.rows, path)
        q = _within_limits(q, chain.lower, chain.upper, d.demo_id, path)
        if resampled:  # the first demonstration's turn of every continuous joint
            turns = np.round((resampled[0][0, free] - q[0, free]) / (2 * np.pi))
            q[:, free] += 2 * np.pi * turns
        along = d.order if d.clocked else path_length(q)  # in joint space: a wrist turn counts
        recorded.append((q, d.rows))
        resampled.append(resample(q, along, WAYPOINTS))
    return ArmRecording(
        np.stack(resampled),
        tuple(d.demo_id for d in found),
        tuple(recorded),
        "time" if found[0].clocked else "path length",
    )


def _unwound(q: np.ndarray, demo_id: int, rows: np.ndarray, path: Path) -> np.ndarray:
    """The recorded angles as one continuous path: steps of whole turns (a wrap at ±π, or an
    encoder's count of turns) taken out; a larger turn between two rows refused, with a word
    on degrees where the numbers read as degrees."""
    if np.abs(q).max() > LARGEST_TURNS * 2 * np.pi:
        raise AlgaeError(
            f"{path}: demo_id {demo_id}: joint angles up to {np.abs(q).max():.0f} look like "
            "degrees; give radians (numpy.radians converts them)"
        )
    steps = np.diff(q, axis=0)
    turned = (steps + np.pi) % (2 * np.pi) - np.pi
    if turned.size and np.abs(turned).max() > LARGEST_STEP:
        at, joint = np.unravel_index(int(np.argmax(np.abs(turned))), turned.shape)
        size = float(np.abs(turned[at, joint]))
        large = np.abs(turned[:, joint]) > LARGEST_STEP
        unit = (  # degrees move a joint far between most rows, a gap in the recording once
            "; the angles look like degrees: give radians (numpy.radians converts them)"
            if large.sum() >= 3
            and large.mean() >= 0.25
            and np.radians(np.abs(steps).max()) <= LARGEST_STEP
            else "; a demonstration's waypoints must follow each other closely"
        )
        raise AlgaeError(
            f"{path}: demo_id {demo_id}: {JOINT_COLUMNS[joint]} turns {size:.2f} between "
            f"{row_label(path, int(rows[at]))} and {row_label(path, int(rows[at + 1]))}, more "
            f"than {LARGEST_STEP:.2f} rad{unit}"
        )
    return np.concatenate([q[:1], q[:1] + np.cumsum(turned, axis=0)])


def _within_limits(
    q: np.ndarray, lower: np.ndarray, upper: np.ndarray, demo_id: int, path: Path
) -> np.ndarray:
    """The path turned by whole turns per joint: continuous joints to start in [-π, π),
    limited ones to lie within their limits, up to LIMIT_TOLERANCE past them (taken as the
    limit), or an error saying which does not."""
    out = q.copy()
    for j in range(JOINTS):
        if not np.isfinite(lower[j]):
            out[:, j] -= 2 * np.pi * np.floor((q[0, j] + np.pi) / (2 * np.pi))
            continue
        middle = (lower[j] + upper[j]) / 2
        out[:, j] -= 2 * np.pi * np.round((q[:, j].mean() - middle) / (2 * np.pi))
        low, high = out[:, j].min(), out[:, j].max()
        if low < lower[j] - LIMIT_TOLERANCE or high > upper[j] + LIMIT_TOLERANCE:
            raise AlgaeError(
                f"{path}: demo_id {demo_id}: {JOINT_COLUMNS[j]} spans [{low:.2f}, {high:.2f}] "
                f"rad, beyond the joint's limits [{lower[j]:.2f}, {upper[j]:.2f}] however it is "
                "turned; is the recording of a JACO (j2s7s300) in radians?"
            )
        out[:, j] = np.clip(out[:, j], lower[j], upper[j])
    return out


def read_arm_scene_file(path: Path) -> ArmRecordedScene:
    """The scene file's task, table top and objects, moved into the domain's frame."""
    data = scene_mapping(path, _SCENE_FIELDS, ("table_top", "objects"))
    table_top = data["table_top"]
    if isinstance(table_top, bool) or not isinstance(table_top, int | float):
        raise AlgaeError(f"{path}: field 'table_top' should be the table top's height (m)")
    base_xyz, yaw = _base(data.get("base"), path)
    turn = np.array([[np.cos(-yaw), -np.sin(-yaw), 0], [np.sin(-yaw), np.cos(-yaw), 0], [0, 0, 1]])

    def placed(xyz) -> tuple[float, float, float]:
        x, y, z = np.asarray(BASE_POSITION) + turn @ (np.asarray(xyz, dtype=float) - base_xyz)
        return (round(float(x), 6), round(float(y), 6), round(float(z), 6))

    top = round(float(BASE_POSITION[2] + table_top - base_xyz[2]), 6)
    objects = [
        (name, color, placed(xyz)) for name, color, xyz in scene_objects(data["objects"], path)
    ]
    if "table" not in {name for name, _, _ in objects}:
        objects.insert(
            0, ("table", KNOWN_COLORS["table"], (BASE_POSITION[0], BASE_POSITION[1], top))
        )
    return ArmRecordedScene(
        scenario_label(data, path),
        data["task"].strip(),
        top,
        tuple(objects),
        round(float(base_xyz[2] - BASE_POSITION[2]), 6),
    )


def _base(raw, path: Path) -> tuple[np.ndarray, float]:
    if raw is None:
        return np.zeros(3), 0.0
    xyz, yaw = (raw.get("xyz"), raw.get("yaw", 0.0)) if isinstance(raw, dict) else (None, 0.0)
    good = (
        isinstance(raw, dict)
        and set(raw) <= {"xyz", "yaw"}
        and isinstance(xyz, list)
        and len(xyz) == 3
        and all(isinstance(v, int | float) and not isinstance(v, bool) for v in [*xyz, yaw])
    )
    if not good:
        raise AlgaeError(
            f"{path}: field 'base' should be {{xyz: [x, y, z], yaw: radians}}, where the arm's "
            "base stands in the frame of the objects"
        )
    return np.array(xyz, dtype=float), float(yaw)


def recorded_arm_scene(
    recorded: ArmRecordedScene, recording: ArmRecording, set_size: int, where: str
) -> Scene:
    """The training scene of a recording: its objects, a recorded first and last pose as the
    start and goal the trajectory set joins (held_pose); every recorded waypoint's end
    effector above the table top, and every demonstration starting and ending near the
    others in task space, whatever its arm configuration."""
    for demo_id, (q, rows) in zip(recording.ids, recording.recorded, strict=True):
        hand = forward_kinematics(q)[0][:, 6]
        low = int(np.argmin(hand[:, 2]))
        if hand[low, 2] < recorded.table_top:
            raise AlgaeError(
                f"{where}: demo_id {demo_id} at {row_label(Path(where), int(rows[low]))}: the end "
                f"effector is at z {hand[low, 2] + recorded.height_offset:.3f} m, below the table "
                f"top ({recorded.table_top + recorded.height_offset:.3f} m in the scene file's "
                "frame); check the scene file's table_top and base"
            )
    poses = []
    for label, ends in (("starts", recording.q[:, 0]), ("ends", recording.q[:, -1])):
        pose, off = held_pose(ends)
        chosen = int(np.argmin(off))  # the held pose's own demonstration, 0 m from itself
        if off.max() > POSE_TOLERANCE:
            raise AlgaeError(
                f"{where}: demo_id {recording.ids[int(np.argmax(off))]} {label} with its end "
                f"effector {off.max():.2f} m from that of demo_id {recording.ids[chosen]}, the "
                f"demonstration nearest the others there; the demonstrations of one scene share "
                f"a start and a goal (within {POSE_TOLERANCE} m)"
            )
        poses.append(pose)
    start, goal = poses
    return recording_scene(
        arm_scene(
            (DOMAIN, recorded.scenario, recorded.task, "train", "train"),
            start,
            goal,
            list(recorded.objects),
            set_size,
            recorded.table_top,
        ),
        recording.q,
    )


def held_pose(poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Of the demonstrations' first (or last) poses, (n, 7), the one whose end effector lies
    nearest the median of theirs, and each demonstration's end-effector distance from it (m).
    Task space, not joint space: two demonstrations may reach one point with the elbow up and
    down, and the mean of their joint angles reaches neither."""
    hands = forward_kinematics(poses)[0][:, 6]
    centre = np.median(hands, axis=0)
    chosen = int(np.argmin(np.linalg.norm(hands - centre, axis=1)))
    return poses[chosen], np.linalg.norm(hands - hands[chosen], axis=1)
