"""What every robot's recording shares on its way in: a trajectory table read and checked, its
rows grouped into demonstrations in their recorded order, resampled to the domain's number of
states, and the scene file's task, label and objects.

Recordings are untrusted input: every check names the file, the column or field, the row and
what was expected, so that a recording can be fixed rather than guessed at. Pickles are never
read (loading one runs code); the README shows how to turn one into a CSV.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from algae.domains import read_mapping
from algae.errors import AlgaeError

_LABEL = r"[A-Za-z0-9_+-]+"
#: Ids pass through float64 on the way in; beyond 2^53 two ids could become one.
_LARGEST_ID = 2.0**53
#: Colours of object names a figure knows; any other object is drawn gray unless given one.
KNOWN_COLORS = {
    "watering_can": "green",
    "plant_pot": "brown",
    "apple": "red",
    "towel": "white",
    "textbook": "blue",
    "laptop": "gray",
    "human": "tan",
    "table": "brown",
}
_OBJECT_FIELDS = ("name", "xyz", "color")


@dataclass(frozen=True)
class Demonstration:
    """One demonstration's rows in recorded order: its states (n, d) and where each lies along
    the recording (the clock, or the index where there is none)."""

    demo_id: int
    states: np.ndarray
    order: np.ndarray
    rows: np.ndarray  # indices into the table, for messages
    clocked: bool


def read_table(path: Path) -> pd.DataFrame:
    """A CSV or Parquet trajectory file, every cell as written (CSV cells stay strings)."""
    path = Path(path)
    if not path.exists():
        raise AlgaeError(f"{path}: trajectory file not found")
    suffix = path.suffix.lower()
    if suffix in (".pkl", ".pickle"):
        raise AlgaeError(
            f"{path}: pickles are not read (loading one runs code); convert it to a CSV "
            "(README, 'Recorded demonstrations')"
        )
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


def require_columns(
    table: pd.DataFrame, columns: tuple[str, ...], path: Path, hint: str = ""
) -> None:
    missing = [c for c in columns if c not in table.columns]
    if missing:
        raise AlgaeError(
            f"{path}: missing column '{missing[0]}'; a trajectory file has the columns "
            f"{', '.join(columns)}{hint}"
        )
    if table.empty:
        raise AlgaeError(f"{path}: no rows; expected one row per state of each demonstration")


def numeric_column(table: pd.DataFrame, column: str, path: Path) -> np.ndarray:
    """A column as finite float64 numbers, or an error naming the first bad row."""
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
        missing = raw is None or (not isinstance(raw, str) and bool(pd.isna(raw)))
        shown = "empty" if missing or raw == "" else repr(raw) if isinstance(raw, str) else str(raw)
        raise AlgaeError(
            f"{path}: column '{column}' at {row_label(path, bad[0])} is {shown}; expected a "
            f"finite number ({bad.size} such row{'s' if bad.size > 1 else ''})"
        )
    return values


def whole_numbers(values: np.ndarray, column: str, path: Path) -> np.ndarray:
    bad = np.flatnonzero((values != np.round(values)) | (np.abs(values) > _LARGEST_ID))
    if bad.size:
        raise AlgaeError(
            f"{path}: column '{column}' at {row_label(path, bad[0])} is {values[bad[0]]}; "
            "expected a whole number below 2^53"
        )
    return values


def row_label(path: Path, index: int) -> str:
    """Where a row is, as a user opening the file would count from 1: a CSV's lines include
    the header; a Parquet file's rows do not."""
    return f"line {index + 2}" if Path(path).suffix.lower() == ".csv" else f"row {index + 1}"


def demonstrations(
    table: pd.DataFrame,
    path: Path,
    state_columns: tuple[str, ...],
    clock: str,
    index: str,
    at_least: int,
) -> list[Demonstration]:
    """The table's demonstrations by demo_id (ascending). Where the file has the `clock`
    column (seconds), each demonstration's rows are taken in file order and the clock must
    increase row by row (one that repeats or runs back is a fault of the recording); else
    the rows are ordered by the `index` column (whole numbers, each once, rows in any order)."""
    ids = whole_numbers(numeric_column(table, "demo_id", path), "demo_id", path)
    clocked = clock in table.columns
    if not clocked and index not in table.columns:
        raise AlgaeError(
            f"{path}: no column '{clock}' (seconds) or '{index}' (0, 1, 2, ...) to order each "
            "demonstration's rows by"
        )
    order_column = clock if clocked else index
    order = numeric_column(table, order_column, path)
    if not clocked:
        whole_numbers(order, index, path)
    states = np.stack([numeric_column(table, c, path) for c in state_columns], axis=1)
    out = []
    for demo_id in np.unique(ids):
        rows = np.flatnonzero(ids == demo_id)
        if not clocked:
            rows = rows[np.argsort(order[rows], kind="stable")]
        steps = np.diff(order[rows])
        if steps.size and not (steps > 0).all():
            at = rows[1:][steps <= 0][0]
            raise AlgaeError(
                f"{path}: demo_id {int(demo_id)}: column '{order_column}' is {order[at]:g} at "
                f"{row_label(path, at)}, not later than the row before; each demonstration's "
                f"{order_column} must increase row by row"
                if clocked
                else f"{path}: demo_id {int(demo_id)} has '{index}' {order[at]:g} twice "
                f"({row_label(path, at)}); each waypoint once"
            )
        if rows.size < at_least:
            raise AlgaeError(
                f"{path}: demo_id {int(demo_id)} has {rows.size} row(s); a demonstration needs "
                f"at least {at_least}"
            )
        out.append(Demonstration(int(demo_id), states[rows], order[rows], rows, clocked))
    return out


def resample(states: np.ndarray, along: np.ndarray, count: int) -> np.ndarray:
    """`count` states at equal steps of `along` (the clock, or the path length travelled; one
    value per state, non-decreasing), each coordinate interpolated linearly; the first and
    last states are kept as they are. Where `along` does not move (a robot standing still
    throughout), the states are spaced by their order instead."""
    along = np.asarray(along, dtype=float)
    span = along[-1] - along[0]
    if not span > 1e-12:
        along, span = np.arange(len(states), dtype=float), float(len(states) - 1)
    # a pause (the same value twice) must not hide a state: each a hair later than the last
    along = along + 1e-9 * span * np.arange(len(along))
    span = along[-1] - along[0]
    at = along[0] + span * np.linspace(0.0, 1.0, count)
    return np.stack([np.interp(at, along, states[:, j]) for j in range(states.shape[1])], axis=1)


def path_length(points: np.ndarray) -> np.ndarray:
    """Cumulative distance travelled along points (n, d), from 0."""
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])


def scene_mapping(path: Path, fields: tuple[str, ...], required: tuple[str, ...]) -> dict[str, Any]:
    data = read_mapping(path, "scene file")
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise AlgaeError(
            f"{path}: unknown field '{unknown[0]}'; a scene file has {', '.join(fields)}"
        )
    for name in ("task", *required):
        if name not in data:
            raise AlgaeError(f"{path}: missing field '{name}'")
    task = data.get("task")
    if not isinstance(task, str) or not task.strip():
        raise AlgaeError(f"{path}: field 'task' should be a sentence saying what the robot does")
    return data


def scenario_label(data: dict[str, Any], path: Path) -> str:
    """The scene file's `scenario` label, or its file name made one."""
    if "scenario" in data:
        scenario = data["scenario"]
        if not isinstance(scenario, str) or not re.fullmatch(_LABEL, scenario):
            raise AlgaeError(
                f"{path}: field 'scenario' should be a label of letters, digits, '_', '+' and '-'"
            )
        return scenario
    return re.sub(r"[^A-Za-z0-9_+-]+", "_", Path(path).stem).strip("_") or "recording"


def scene_objects(raw: Any, path: Path) -> tuple[tuple[str, str, tuple[float, float, float]], ...]:
    """The scene file's objects as (type, colour, xyz): any name (made a snake_case type), an
    xyz of three numbers, an optional colour (else the known one for the name, or gray)."""
    if not isinstance(raw, list) or not raw:
        raise AlgaeError(f"{path}: field 'objects' should list the objects as {{name, xyz}}")
    out = [_scene_object(item, f"{path}: objects[{i}]") for i, item in enumerate(raw)]
    names = [name for name, _, _ in out]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise AlgaeError(
            f"{path}: objects: '{repeated[0]}' is listed more than once; give each object "
            "its own name (cup_1, cup_2)"
        )
    return tuple(out)


def _scene_object(item: Any, where: str) -> tuple[str, str, tuple[float, float, float]]:
    if not isinstance(item, dict) or not isinstance(item.get("name"), str):
        raise AlgaeError(f"{where} should be a mapping with a 'name' and an 'xyz'")
    extra = sorted(set(item) - set(_OBJECT_FIELDS))
    if extra:
        raise AlgaeError(
            f"{where}: unknown field '{extra[0]}'; an object has a name, an xyz and a colour"
        )
    kind = re.sub(r"[^a-z0-9_]+", "_", item["name"].strip().lower()).strip("_")
    if not kind or not kind[0].isalpha():
        raise AlgaeError(f"{where}: name '{item['name']}' should start with a letter")
    if kind in ("start", "goal"):  # the features' words for the scene's own start and goal
        raise AlgaeError(f"{where}: '{kind}' names the scene's own {kind}; call the object else")
    xyz = item.get("xyz")
    if (
        not isinstance(xyz, list)
        or len(xyz) != 3
        or not all(
            isinstance(v, int | float) and not isinstance(v, bool) and np.isfinite(v) for v in xyz
        )
    ):
        raise AlgaeError(f"{where} ({kind}): 'xyz' should be three numbers (m)")
    color = item.get("color", KNOWN_COLORS.get(kind, "gray"))
    if not isinstance(color, str) or not color.strip():
        raise AlgaeError(f"{where} ({kind}): 'color' should be a colour name")
    return kind, color.strip(), (float(xyz[0]), float(xyz[1]), float(xyz[2]))
