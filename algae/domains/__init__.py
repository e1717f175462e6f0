"""Domain families behind one interface, and loading of benchmark scene specs."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import yaml

from algae.domains import arm, grid, mobile
from algae.domains.base import Domain
from algae.errors import AlgaeError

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
    grid.KIND: {"moves", "map", "legend", "distractors", "shift_object"},
    arm.KIND: {"shift_objects", "min_travel"},
    mobile.KIND: {"safe_zone", "shift_objects", "min_travel"},
}
_COMMON_FIELDS = {"kind", "domain", "scenario", "task", "objects"}
#: A benchmark spec's fields for the simulated user (the hidden preference, how much it must
#: matter in a drawn scene, several missing features), which algae/user/benchmark.py reads; a
#: world accepts them and reads nothing from them.
USER_FIELDS = {"preference", "relevance", "iterative"}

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
    """Read the world of a scene spec file (scenario_of). A benchmark's hidden preference in
    the same file is the simulated user's to read (algae.user.benchmark.load_benchmark)."""
    return scenario_of(read_mapping(path, "scene spec"), str(path))


def scenario_of(data: dict, source: str) -> Scenario:
    """The world of a scene spec's fields (already read from YAML); its 'kind' field (default
    grid) picks the domain family. Errors name `source`, the field and what was expected."""
    kind = data.get("kind", grid.KIND)
    if kind not in _SCENARIO_PARSERS:
        raise AlgaeError(
            f"{source}: field 'kind' is '{kind}'; known: {', '.join(_SCENARIO_PARSERS)}"
        )
    known = _COMMON_FIELDS | _SPEC_FIELDS[kind] | USER_FIELDS
    unknown = sorted(map(str, set(data) - known))
    if unknown:
        raise AlgaeError(
            f"{source}: unknown field(s) {', '.join(unknown)} in a {kind} scene spec; "
            f"the fields are {', '.join(sorted(known))}"
        )
    return _SCENARIO_PARSERS[kind](data, source)
