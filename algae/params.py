"""Checked reading of params.yaml values: numbers in range, whole counts, the seed list.

Every stage and the language-model factory read their knobs through these, so that a value
of the wrong type or out of range is an error naming the file and the field instead of a
traceback from int() or, worse, a run that goes on with nonsense (a negative L2 penalty).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from algae.errors import AlgaeError


def number(
    params: dict[str, Any],
    key: str,
    where: Path | str,
    at_least: float | None = None,
    at_most: float | None = None,
) -> float:
    """A finite numeric parameter within its bounds, or a clear error naming the field."""
    value = params[key]
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise AlgaeError(f"{where}: field '{key}' should be a finite number, got {value!r}")
    _require_within(value, key, where, at_least, at_most)
    return float(value)


def whole_number(params: dict[str, Any], key: str, where: Path | str, at_least: int = 0) -> int:
    """An integer parameter (a count, a size) of at least `at_least`, or a clear error."""
    value = params[key]
    if isinstance(value, bool) or not isinstance(value, int):
        raise AlgaeError(f"{where}: field '{key}' should be a whole number, got {value!r}")
    _require_within(value, key, where, at_least, None)
    return value


def flag(params: dict[str, Any], key: str, where: Path | str) -> bool:
    """A true/false parameter, or a clear error (a quoted "false" would read as on)."""
    value = params[key]
    if not isinstance(value, bool):
        raise AlgaeError(f"{where}: field '{key}' should be true or false, got {value!r}")
    return value


def seed_list(params: dict[str, Any], where: Path | str) -> list[int]:
    """params.yaml `seeds`: distinct non-negative integers, at least one."""
    seeds = params["seeds"]
    if (
        not isinstance(seeds, list)
        or not seeds
        or any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in seeds)
        or len(set(seeds)) != len(seeds)
    ):
        raise AlgaeError(
            f"{where}: field 'seeds' should list distinct non-negative integers, got {seeds!r}"
        )
    return seeds


def _require_within(value, key: str, where: Path | str, at_least, at_most) -> None:
    if at_least is not None and value < at_least:
        raise AlgaeError(f"{where}: field '{key}' is {value!r}, expected at least {at_least}")
    if at_most is not None and value > at_most:
        raise AlgaeError(f"{where}: field '{key}' is {value!r}, expected at most {at_most}")
