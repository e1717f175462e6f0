"""Domain families behind one interface, and loading of benchmark scene specs."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import yaml

from algae.domains import arm, grid, mobile
from algae.domains.base import Domain
from algae.errors import AlgaeError
from algae.features.spec import FeatureSpec

DOMAINS: dict[str, Domain] = {
    grid.KIND: grid.GridDomain(),
    arm.KIND: arm.ArmDomain(),
    mobile.KIND: mobile.MobileDomain(),
}
_SCENARIO_PARSERS: dict[str, Callable[[dict, str], Scenario]] = {
    grid.KIND: grid.parse_scenario,
    arm.KIND: arm.parse_scenario,
    mobile.KIND: mobile.parse_scenario,
}

#: The top-level fields each kind of scene spec may have: a misspelt optional field (`mvoes`)
#: would otherwise fall back to its default without a word.
_SPEC_FIELDS = {
    grid.KIND: {"moves", "map", "legend", "distractors", "shift_object", "relevance"},
    arm.KIND: {"shift_objects", "min_travel", "relevance"},
    mobile.KIND: {"safe_zone", "shift_objects", "min_travel", "relevance"},
}
_COMMON_FIELDS = {"kind", "domain", "scenario", "task", "objects", "preference", "iterative"}

Scenario = grid.GridScenario | arm.ArmScenario | mobile.MobileScenario


def domain_for(kind: str) -> Domain:
    if kind not in DOMAINS:
        raise AlgaeError(f"unknown domain kind '{kind}'; known: {', '.join(DOMAINS)}")
    return DOMAINS[kind]


def read_mapping(path: Path, what: str) -> dict:
    """A YAML (or JSON) file whose top level is a mapping of fields, or a clear error."""
    path = Path(path)
    if not path.exists():
        raise AlgaeError(f"{path}: {what} not found")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise AlgaeError(f"{path}: not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise AlgaeError(f"{path}: expected a mapping of fields at the top level")
    return data


def load_scenario(path: Path) -> Scenario:
    """Read a scene spec file; its 'kind' field (default grid) picks the domain family."""
    data = read_mapping(path, "scene spec")
    kind = data.get("kind", grid.KIND)
    if kind not in _SCENARIO_PARSERS:
        raise AlgaeError(f"{path}: field 'kind' is '{kind}'; known: {', '.join(_SCENARIO_PARSERS)}")
    known = _COMMON_FIELDS | _SPEC_FIELDS[kind]
    unknown = sorted(map(str, set(data) - known))
    if unknown:
        raise AlgaeError(
            f"{path}: unknown field(s) {', '.join(unknown)} in a {kind} scene spec; "
            f"the fields are {', '.join(sorted(known))}"
        )
    scenario = _SCENARIO_PARSERS[kind](data, str(path))
    return dataclasses.replace(scenario, iterative=_iterative_field(data, scenario, path))


def _iterative_field(data: dict, scenario: Scenario, path: Path) -> bool:
    """`iterative: true` marks a scenario with several missing features (the paper's
    iterative experiment): it feeds the iterative figure and stays out of Table 1."""
    flag = data.get("iterative", False)
    if not isinstance(flag, bool):
        raise AlgaeError(f"{path}: field 'iterative' should be true or false, got {flag!r}")
    task = FeatureSpec("distance", "goal")
    missing = [spec for spec, _ in scenario.true_reward if spec != task]
    if flag and len(missing) < 2:
        raise AlgaeError(
            f"{path}: 'iterative: true' needs at least two preferences besides the distance to "
            f"the goal (one missing feature per iteration); this spec has {len(missing)}"
        )
    return flag
