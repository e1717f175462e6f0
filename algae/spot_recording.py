"""Demonstrations a real Spot recorded, and the scene a perception pipeline described, turned
into the learner-visible scene and demonstrations the ALGAE loop reads.

A recording has no hidden reward, so only the loop's reward-free validation (demo-rank) applies
to it. Both files are untrusted input (algae/recordings.py reads what every robot's recording
shares).

Trajectory file (CSV or Parquet), one row per state:
    demo_id, timestep (or time), robot_x, robot_y, robot_z, hand_x, hand_y, hand_z,
    hand_qx, hand_qy, hand_qz, hand_qw
in metres and a unit quaternion (x, y, z, w) for the hand's rotation. A demonstration may have
any number of states (at least 2), ordered by `time` (seconds) where the file has it, else by
`timestep`; each is resampled to the Spot's 5 states, at equal steps of time or, without a
clock, of the path length the body and the hand travel together (quaternions interpolated in
one hemisphere and made unit again). Other columns are ignored.

Scene file (YAML or JSON): `task` (one sentence), `objects` (a list of `{name, xyz}`, where xyz
is the object's top centre, as a segmentation and captioning pipeline would report it, and
optionally `color`; any name, which the features then use as the object's type), and
optionally `scenario` (a label for the artifacts; default the file's name).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from algae.domains.base import Scene, recording_scene
from algae.domains.mobile import QUATERNION, STATES, mobile_scene
from algae.errors import AlgaeError
from algae.recordings import (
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

DOMAIN = "Spot"
STATE_COLUMNS = (
    *(f"robot_{a}" for a in "xyz"),
    *(f"hand_{a}" for a in "xyz"),
    *(f"hand_q{a}" for a in "xyzw"),
)
TRAJECTORY_COLUMNS = ("demo_id", "timestep", *STATE_COLUMNS)
#: How far a quaternion's length may be from 1 before it is an error rather than rounding.
QUATERNION_TOLERANCE = 0.01
#: How far (m) one demonstration's first or last body position may be from the mean of all:
#: the demonstrations of one scene share a start and a goal, which the trajectory set joins.
POSE_TOLERANCE = 0.5
_SCENE_FIELDS = ("task", "objects", "scenario")


@dataclass(frozen=True)
class Recording:
    """The demonstrations of a trajectory file and the demo_id each had there."""

    demos: np.ndarray  # (n_demos, 5, 10), in the order of their demo_id
    ids: tuple[int, ...]


@dataclass(frozen=True)
class RecordedScene:
    """What the perception pipeline saw: the task and the objects (type, colour, top centre)."""

    scenario: str
    task: str
    objects: tuple[tuple[str, str, tuple[float, float, float]], ...]


def read_trajectories(path: Path) -> Recording:
    """The demonstrations of a trajectory file, in the order of their demo_id (an integer;
    the artifacts number them 0..n-1 in that order), each resampled to the Spot's states and
    each hand quaternion scaled to unit length."""
    table = read_table(path)
    require_columns(
        table,
        ("demo_id", *STATE_COLUMNS),
        path,
        " (and 'timestep' or 'time'); for a JACO recording, give --robot jaco",
    )
    found = demonstrations(table, path, STATE_COLUMNS, "time", "timestep", at_least=2)
    ids = tuple(d.demo_id for d in found)
    demos = np.stack(
        [
            _resampled(
                _unit_quaternions(d.states, d.demo_id, path, d.rows),
                d.order if d.clocked else path_length(d.states[:, 0:6]),  # body and hand
            )
            for d in found
        ]
    )
    demos[..., QUATERNION] /= np.linalg.norm(demos[..., QUATERNION], axis=-1, keepdims=True)
    return Recording(demos, ids)


def _resampled(states: np.ndarray, along: np.ndarray) -> np.ndarray:
    """The Spot's STATES states of a demonstration (one of exactly STATES is kept as it is);
    quaternions are turned to the first one's hemisphere before they are interpolated (q and
    -q are one rotation)."""
    if len(states) == STATES:
        return states
    states = states.copy()
    q = states[:, QUATERNION]  # a view: the flip below turns the states' own quaternions
    q[q @ q[0] < 0] *= -1
    return resample(states, along, STATES)


def read_scene_file(path: Path) -> RecordedScene:
    """The scene file's task and objects (any names, with their top centres)."""
    data = scene_mapping(path, _SCENE_FIELDS, ("objects",))
    return RecordedScene(
        scenario=scenario_label(data, path),
        task=data["task"].strip(),
        objects=scene_objects(data["objects"], path),
    )


def recorded_scene(
    recorded: RecordedScene, recording: Recording, set_size: int, where: str
) -> Scene:
    """The training scene of a recording: its objects, and the mean first and last poses of
    the demonstrations as the start and goal that the trajectory set joins."""
    demos = recording.demos
    start, goal = _mean_pose(demos[:, 0]), _mean_pose(demos[:, -1])
    for label, pose, ends in (("starts", start, demos[:, 0]), ("ends", goal, demos[:, -1])):
        for part, columns in (("body", slice(0, 3)), ("hand", slice(3, 6))):
            off = np.linalg.norm(ends[:, columns] - pose[columns], axis=1)
            if off.max() > POSE_TOLERANCE:
                raise AlgaeError(
                    f"{where}: demo_id {recording.ids[int(np.argmax(off))]} {label} with its "
                    f"{part} {off.max():.2f} m from the demonstrations' mean; the "
                    f"demonstrations of one scene share a start and a goal (body and hand "
                    f"within {POSE_TOLERANCE} m)"
                )
    return recording_scene(
        mobile_scene(
            DOMAIN,
            recorded.scenario,
            recorded.task,
            "train",
            "train",
            start,
            goal,
            list(recorded.objects),
            set_size,
        ),
        demos,
    )


def _unit_quaternions(states: np.ndarray, demo_id: int, path: Path, rows: np.ndarray) -> np.ndarray:
    """One demonstration's states with each hand quaternion made unit; one far from unit
    length is refused, named by its row of the table (`rows`: the demonstration's rows)."""
    length = np.linalg.norm(states[:, QUATERNION], axis=-1)
    off = np.abs(length - 1.0)
    if off.max() > QUATERNION_TOLERANCE:
        t = int(np.argmax(off))
        raise AlgaeError(
            f"{path}: demo_id {demo_id} at {row_label(path, int(rows[t]))}: the hand quaternion "
            f"(hand_qx..hand_qw) has length {length[t]:.3f}; expected a unit quaternion "
            "(x, y, z, w)"
        )
    out = states.copy()
    out[:, QUATERNION] /= length[:, None]
    return out


def _mean_pose(poses: np.ndarray) -> np.ndarray:
    """Mean of poses; quaternions turned to one hemisphere first (q and -q are one rotation)."""
    q = (
        poses[:, QUATERNION]
        * np.where(poses[:, QUATERNION] @ poses[0, QUATERNION] < 0, -1, 1)[:, None]
    )
    mean = poses.mean(axis=0)
    mean[QUATERNION] = q.mean(axis=0) / np.linalg.norm(q.mean(axis=0))
    return mean
