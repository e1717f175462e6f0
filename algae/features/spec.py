"""A feature named by its kind and the object it relates to, e.g. proximity(stove, r=2).

The same vocabulary writes the simulated user's hidden reward in a scene spec, the learner's
initial feature set in params.yaml and the offline backend's candidates, so a feature
means one thing wherever it appears.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

from algae.errors import AlgaeError

_NAME = re.compile(r"^\s*(\w+)\s*\(\s*([\w\- ]+?)\s*(?:,\s*r\s*=\s*([0-9.]+)\s*)?\)\s*$")


CODE = "code"
COORDINATE = "coordinate"
#: A benchmark author's own hidden preference term, written as `feature(states, scene)` in a
#: scene spec: run in-process by the oracle stages like the vocabulary's code (it is ours, not
#: a model's), never shown to the learner, and no kind of the learner's vocabulary.
AUTHORED = "authored"
#: The kinds whose values come from source code with a label and a description.
WRITTEN = (CODE, AUTHORED)


@dataclass(frozen=True)
class FeatureSpec:
    """One per-state feature; its trajectory value is the sum over the trajectory's states.

    A vocabulary feature is (kind, object, radius). A synthesized feature has kind 'code': its
    `label` and `description` come from the language model and `code` is the checked source of
    `feature(states, scene)`, evaluated in the sandbox.
    """

    kind: str
    object: str = ""
    radius: float | None = None
    label: str | None = None
    description: str | None = None
    code: str | None = None
    step: int | None = None
    index: int | None = None

    @property
    def name(self) -> str:
        if self.kind in WRITTEN:
            return self.label or "unnamed"
        if self.kind == COORDINATE:
            return f"state[{self.step}][{self.index}]"
        if self.radius is None:
            return f"{self.kind}({self.object})"
        return f"{self.kind}({self.object}, r={self.radius:g})"

    def to_json(self) -> str:
        return json.dumps({k: v for k, v in asdict(self).items() if v is not None}, sort_keys=True)

    @staticmethod
    def from_json(text: str) -> FeatureSpec:
        return from_mapping(json.loads(text), where="feature spec")


#: Every task's own feature: the distance to the goal. It starts every reward, a scene's hidden
#: preference always holds it, and the zero-shot reward leans on it.
GOAL_DISTANCE = FeatureSpec("distance", "goal")

_OBJECT_NAME = re.compile(r"^\w[\w\- ]*$")


def check_object_name(name: object, where: str) -> str:
    """An object type's name as a feature can name it: letters, digits, '_', '-' and spaces
    (proximity(oil_spill, r=2)); a '.', a comma or a bracket could not be read back."""
    if isinstance(name, bool):
        raise AlgaeError(
            f'{where}: the name was read as the YAML boolean {name}; quote it ("{name}" is '
            "not the word you wrote: yes/no/on/off become booleans unquoted)"
        )
    if not isinstance(name, str) or not _OBJECT_NAME.match(name):
        raise AlgaeError(
            f"{where}: object name {name!r} cannot be named by a feature; use letters, digits, "
            "'_', '-' and spaces, e.g. oil_spill"
        )
    return name


def parse_name(text: str, where: str) -> FeatureSpec:
    """Parse 'kind(object)' or 'kind(object, r=2)'."""
    match = _NAME.match(text)
    if not match:
        raise AlgaeError(
            f"{where}: cannot read feature '{text}'; expected 'kind(object)' or "
            "'kind(object, r=RADIUS)', e.g. 'distance(goal)' or 'proximity(stove, r=2)'"
        )
    kind, obj, radius = match.groups()
    return FeatureSpec(kind=kind, object=obj, radius=float(radius) if radius else None)


def from_mapping(entry: Any, where: str) -> FeatureSpec:
    """Read {feature|kind: ..., object: ..., radius: ...} as written in YAML or JSON."""
    if isinstance(entry, dict) and entry.get("kind") == COORDINATE:
        step, index = entry.get("step"), entry.get("index")
        if not isinstance(step, int) or not isinstance(index, int):
            raise AlgaeError(f"{where}: a coordinate feature needs integer step and index")
        return FeatureSpec(kind=COORDINATE, step=step, index=index)
    if isinstance(entry, dict) and entry.get("kind") in WRITTEN:
        kind = entry["kind"]
        label, description, code = (entry.get(k) for k in ("label", "description", "code"))
        if not (isinstance(label, str) and isinstance(description, str) and isinstance(code, str)):
            raise AlgaeError(
                f"{where}: a feature of kind {kind} needs string fields label, description and code"
            )
        return FeatureSpec(kind=kind, label=label, description=description, code=code)
    if not isinstance(entry, dict):
        raise AlgaeError(f"{where}: expected a mapping with 'feature' and 'object', got {entry!r}")
    kind = entry.get("feature", entry.get("kind"))
    obj = entry.get("object")
    for field, value in (("feature", kind), ("object", obj)):
        if isinstance(value, bool):
            raise AlgaeError(
                f"{where}: '{field}' was read as the YAML boolean {value}; quote the word "
                f'(e.g. {field}: "on"): unquoted, yes/no/on/off are booleans'
            )
    if not isinstance(kind, str) or not isinstance(obj, str):
        raise AlgaeError(f"{where}: needs string fields 'feature' and 'object', got {entry!r}")
    radius = entry.get("radius")
    if radius is not None and (not isinstance(radius, int | float) or radius <= 0):
        raise AlgaeError(f"{where}: 'radius' must be a positive number, got {radius!r}")
    return FeatureSpec(kind=kind, object=obj, radius=None if radius is None else float(radius))


def parse_preference(
    entries: Any, source: str, check: Callable[[FeatureSpec, str], None]
) -> tuple[tuple[FeatureSpec, float], ...]:
    """A scene spec's HIDDEN preference: a non-empty list of features, each with a numeric
    'weight'. `check(spec, where)` applies the domain's own rules (vocabulary, objects);
    `where` is the entry's label, such as "preference[2]"."""
    if not isinstance(entries, list) or not entries:
        raise AlgaeError(f"{source}: field 'preference' should list weighted features")
    out: list[tuple[FeatureSpec, float]] = []
    for i, entry in enumerate(entries):
        where = f"preference[{i}]"
        spec = from_mapping(entry, f"{source}: {where}")
        check(spec, where)
        weight = entry.get("weight")
        if isinstance(weight, bool) or not isinstance(weight, int | float):
            raise AlgaeError(f"{source}: {where} needs a numeric 'weight'")
        if any(spec.name == known.name for known, _ in out):
            raise AlgaeError(f"{source}: {where} repeats the feature {spec.name}")
        out.append((spec, float(weight)))
    return tuple(out)
