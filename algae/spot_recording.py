"""Demonstrations a real Spot recorded, and the scene a perception pipeline described, turned
into the learner-visible scene and demonstrations the ALGAE loop reads.

A recording has no hidden reward, so only the loop's reward-free validation (demo-rank) applies
to it. Both files are untrusted input: every check names the file, the column or field, the row
and what was expected, so that a recording can be fixed rather than guessed at.

Trajectory file (CSV or Parquet), one row per state:
    demo_id, timestep, robot_x, robot_y, robot_z, hand_x, hand_y, hand_z,
    hand_qx, hand_qy, hand_qz, hand_qw
in metres and a unit quaternion (x, y, z, w) for the hand's rotation. Every demonstration has
the Spot's 5 states, timesteps 0 to 4. Other columns (a clock, say) are ignored.

Scene file (YAML or JSON): `task` (one sentence), `objects` (a list of `{name, xyz}`, where xyz
is the object's top centre, as a segmentation and captioning pipeline would report it), and
optionally `scenario` (a label for the artifacts; default the file's name).
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from algae.domains import read_mapping
from algae.domains.base import Scene
from algae.domains.mobile import KNOWN_OBJECTS, QUATERNION, STATES, mobile_scene
from algae.errors import AlgaeError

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
_OBJECT_FIELDS = ("name", "xyz")
_LABEL = r"[A-Za-z0-9_+-]+"
#: Ids pass through float64 on the way in; beyond 2^53 two ids could become one.
_LARGEST_ID = 2.0**53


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
    the artifacts number them 0..n-1 in that order), each hand quaternion scaled to unit
    length."""
    table = _read_table(path)
    missing = [c for c in TRAJECTORY_COLUMNS if c not in table.columns]
    if missing:
        raise AlgaeError(
            f"{path}: missing column '{missing[0]}'; a trajectory file has the columns "
            f"{', '.join(TRAJECTORY_COLUMNS)}"
        )
    if table.empty:
        raise AlgaeError(f"{path}: no rows; expected one row per state of each demonstration")
    values = {c: _numeric_column(table, c, path) for c in TRAJECTORY_COLUMNS}
    for c in ("demo_id", "timestep"):
        bad = np.flatnonzero((values[c] != np.round(values[c])) | (np.abs(values[c]) > _LARGEST_ID))
        if bad.size:
            raise AlgaeError(
                f"{path}: column '{c}' at {_row(path, bad[0])} is {values[c][bad[0]]}; expected "
                f"a whole number below 2^53"
            )
    states = np.stack([values[c] for c in STATE_COLUMNS], axis=1)
    ids = tuple(int(i) for i in np.unique(values["demo_id"]))
    demos = []
    for demo_id in ids:
        rows = np.flatnonzero(values["demo_id"] == demo_id)
        steps = values["timestep"][rows].astype(int)
        if sorted(steps.tolist()) != list(range(STATES)):
            raise AlgaeError(
                f"{path}: demo_id {demo_id} has {len(rows)} rows with timesteps "
                f"{sorted(steps.tolist())}; a Spot demonstration has {STATES} states, "
                f"timesteps 0 to {STATES - 1}, each once"
            )
        demos.append(states[rows[np.argsort(steps)]])
    return Recording(_unit_quaternions(np.stack(demos), ids, path), ids)


def read_scene_file(path: Path) -> RecordedScene:
    """The scene file's task and objects, each object a type the Spot knows."""
    data = read_mapping(path, "scene file")
    unknown = sorted(set(data) - set(_SCENE_FIELDS))
    if unknown:
        raise AlgaeError(
            f"{path}: unknown field '{unknown[0]}'; a scene file has {', '.join(_SCENE_FIELDS)}"
        )
    task = data.get("task")
    if not isinstance(task, str) or not task.strip():
        raise AlgaeError(f"{path}: field 'task' should be a sentence saying what the robot does")
    if "scenario" in data:
        scenario = data["scenario"]
        if not isinstance(scenario, str) or not re.fullmatch(_LABEL, scenario):
            raise AlgaeError(
                f"{path}: field 'scenario' should be a label of letters, digits, '_', '+' and '-'"
            )
    else:  # the file's name, made a label
        scenario = re.sub(r"[^A-Za-z0-9_+-]+", "_", Path(path).stem).strip("_") or "recording"
    raw = data.get("objects")
    if not isinstance(raw, list) or not raw:
        raise AlgaeError(f"{path}: field 'objects' should list the objects as {{name, xyz}}")
    objects = tuple(_scene_object(item, f"{path}: objects[{i}]") for i, item in enumerate(raw))
    return RecordedScene(scenario=scenario, task=task.strip(), objects=objects)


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
    return mobile_scene(
        DOMAIN,
        recorded.scenario,
        recorded.task,
        "train",
        "train",
        start,
        goal,
        list(recorded.objects),
        set_size,
    )


def _read_table(path: Path) -> pd.DataFrame:
    path = Path(path)
    if not path.exists():
        raise AlgaeError(f"{path}: trajectory file not found")
    suffix = path.suffix.lower()
    try:
        if suffix == ".csv":
            _refuse_repeated_header(path)
            # cells as written: "n/a" or an empty cell is reported as such, not as NaN; a
            # blank line stays a row, so that line numbers in errors are the file's
            return pd.read_csv(path, dtype=str, keep_default_na=False, skip_blank_lines=False)
        if suffix == ".parquet":
            return pd.read_parquet(path)
    except (ValueError, OSError, pd.errors.ParserError) as exc:
        raise AlgaeError(f"{path}: cannot be read as {suffix[1:]} ({exc})") from None
    raise AlgaeError(f"{path}: expected a .csv or .parquet trajectory file")


def _refuse_repeated_header(path: Path) -> None:
    """pandas would rename a second 'robot_x' to 'robot_x.1' and read the first one."""
    with open(path, newline="") as handle:
        header = next(csv.reader(handle), [])
    repeated = sorted({name for name in header if header.count(name) > 1})
    if repeated:
        raise AlgaeError(f"{path}: column '{repeated[0]}' appears more than once in the header")


def _numeric_column(table: pd.DataFrame, column: str, path: Path) -> np.ndarray:
    dtype = table[column].dtype
    if (
        pd.api.types.is_bool_dtype(dtype)
        or pd.api.types.is_datetime64_any_dtype(dtype)
        or (pd.api.types.is_timedelta64_dtype(dtype))
    ):
        raise AlgaeError(f"{path}: column '{column}' holds {dtype} values; expected numbers")
    values = pd.to_numeric(table[column], errors="coerce").to_numpy(dtype=float)
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        raw = table[column].iloc[bad[0]]
        shown = "empty" if raw == "" else repr(raw) if isinstance(raw, str) else str(raw)
        raise AlgaeError(
            f"{path}: column '{column}' at {_row(path, bad[0])} is {shown}; expected a finite "
            f"number ({bad.size} such row{'s' if bad.size > 1 else ''})"
        )
    return values


def _row(path: Path, index: int) -> str:
    """Where a row is, as a user opening the file would count from 1: a CSV's lines include
    the header; a Parquet file's rows do not."""
    return f"line {index + 2}" if Path(path).suffix.lower() == ".csv" else f"row {index + 1}"


def _unit_quaternions(demos: np.ndarray, ids: tuple[int, ...], path: Path) -> np.ndarray:
    length = np.linalg.norm(demos[..., QUATERNION], axis=-1)
    off = np.abs(length - 1.0)
    if off.max() > QUATERNION_TOLERANCE:
        d, t = np.unravel_index(int(np.argmax(off)), off.shape)
        raise AlgaeError(
            f"{path}: demo_id {ids[d]} timestep {t}: the hand quaternion (hand_qx..hand_qw) has "
            f"length {length[d, t]:.3f}; expected a unit quaternion (x, y, z, w)"
        )
    out = demos.copy()
    out[..., QUATERNION] /= length[..., None]
    return out


def _scene_object(item, where: str) -> tuple[str, str, tuple[float, float, float]]:
    if not isinstance(item, dict) or not isinstance(item.get("name"), str):
        raise AlgaeError(f"{where} should be a mapping with a 'name' and an 'xyz'")
    extra = sorted(set(item) - set(_OBJECT_FIELDS))
    if extra:
        raise AlgaeError(f"{where}: unknown field '{extra[0]}'; an object has a name and an xyz")
    kind = re.sub(r"[\s-]+", "_", item["name"].strip().lower())
    if kind not in KNOWN_OBJECTS:
        raise AlgaeError(
            f"{where}: unknown object '{item['name']}'; the Spot knows {', '.join(KNOWN_OBJECTS)}"
        )
    xyz = item.get("xyz")
    if (
        not isinstance(xyz, list)
        or len(xyz) != 3
        or not all(
            isinstance(v, int | float) and not isinstance(v, bool) and np.isfinite(v) for v in xyz
        )
    ):
        raise AlgaeError(f"{where} ({kind}): 'xyz' should be three numbers, the top centre (m)")
    return kind, KNOWN_OBJECTS[kind], (float(xyz[0]), float(xyz[1]), float(xyz[2]))


def _mean_pose(poses: np.ndarray) -> np.ndarray:
    """Mean of poses; quaternions turned to one hemisphere first (q and -q are one rotation)."""
    q = (
        poses[:, QUATERNION]
        * np.where(poses[:, QUATERNION] @ poses[0, QUATERNION] < 0, -1, 1)[:, None]
    )
    mean = poses.mean(axis=0)
    mean[QUATERNION] = q.mean(axis=0) / np.linalg.norm(q.mean(axis=0))
    return mean
