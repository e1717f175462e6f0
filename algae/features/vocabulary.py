"""A domain's feature kinds, each defined once: its words, its code, and so its values.

A kind is a relation between the robot and an object type (or an axis of the robot's frame),
optionally with one continuous parameter r (a radius, a height). The kind's `body` is the
source of a per-state computation; from it come

- the code of `feature(states, scene)` that the offline backend answers with, which takes the
  same parsing, static checks and sandbox as a language model's code;
- the domain's own values, used by the hidden true reward and the learner alike: the same
  source, compiled once in-process (it is our code, not a model's);
- the words a user or a language model reads (`words`, formatted with the object and r).

So a feature means one thing wherever it appears, and a new kind is one entry in a domain's
table. The learner's candidates are every kind over every object type (or axis) of a scene;
a parameter is not listed anywhere but fitted (algae/features/candidates.py), within the range
that the kind's `span` kind takes over the scene's trajectory set.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from algae.errors import AlgaeError
from algae.features.spec import FeatureSpec

OBJECT, AXIS = "object", "axis"
AXES = ("x", "y", "z")


@dataclass(frozen=True)
class FeatureKind:
    """One relation a domain's state supports.

    `body` is indented code over `states` (n, state_dim) that returns one value per state; it
    may use `targets` (k, dims: the positions of the objects of the type, or of the goal or
    start), `axis` (0, 1, 2 for x, y, z) and `r` (the parameter), and `np`. `span` names the
    parameter-free kind of the same domain whose values over a trajectory set bound where r
    can matter (a radius below the nearest approach or above the farthest changes nothing).
    """

    name: str
    meaning: str
    words: str
    body: str
    takes: str = OBJECT
    parameter: str | None = None
    span: str | None = None

    def describe(self, spec: FeatureSpec) -> str:
        what = spec.object.replace("_", " ")
        return self.words.format(object=what, axis=spec.object, r=spec.radius or 0.0)


_TARGETS = {
    "goal": '    targets = np.array([scene["goal"]], dtype=float)\n',
    "start": '    targets = np.array([scene["start"]], dtype=float)\n',
}
_OBJECTS = (
    "    targets = np.array(\n"
    '        [o["position"] for o in scene["objects"] if o["type"] == {object!r}], dtype=float\n'
    "    )\n"
)


def feature_code(kind: FeatureKind, spec: FeatureSpec, description: str) -> str:
    """Source of `feature(states, scene)` for a feature of this kind; states are (n, dim)."""
    head = _code_head(kind, spec.object, description, "states, scene")
    if kind.parameter is not None:
        head += f"    r = {spec.radius!r}  # the {kind.parameter}\n"
    return head + kind.body


def _code_head(kind: FeatureKind, object_name: str, description: str, arguments: str) -> str:
    """feature_code up to the kind's parameter: the imports, the signature, the docstring and
    the targets (or the axis)."""
    lines = ["import numpy as np", "", "", f"def feature({arguments}):"]
    lines.append(f'    """{_docstring(description)}."""')
    head = "\n".join(lines) + "\n"
    if kind.takes == AXIS:
        head += f"    axis = {AXES.index(object_name)}  # the {object_name} axis\n"
    else:
        head += _TARGETS.get(object_name) or _OBJECTS.format(object=object_name)
    return head


def _docstring(text: str) -> str:
    """A description made safe to sit inside a triple-quoted docstring."""
    return text.rstrip(".").replace("\\", " ").replace('"""', "'''")


@lru_cache(maxsize=512)
def _compiled(code: str):
    namespace: dict[str, Any] = {}
    # our own code only: a kind's template, or a benchmark author's preference term, never a
    # model's (that runs in the sandbox)
    exec(compile(code, "<feature kind>", "exec"), namespace)
    return namespace["feature"]


def kind_values(
    kind: FeatureKind, scene_dict: Mapping[str, Any], states: np.ndarray, spec: FeatureSpec
) -> np.ndarray:
    """The kind's value at every state: (..., state_dim) -> (...), from its own code: the body
    of feature_code, compiled once per kind and object with the parameter `r` an argument
    (the same number feature_code writes out: a float's repr reads back as itself), since a
    profile over the parameter asks for dozens of its values and each new source costs a
    compile."""
    flat = np.ascontiguousarray(states, dtype=float).reshape(-1, states.shape[-1])
    function = _kind_function(kind, spec.object)
    values = function(flat, scene_dict, spec.radius)
    return np.asarray(values, dtype=float).reshape(states.shape[:-1])


@lru_cache(maxsize=512)
def _kind_function(kind: FeatureKind, object_name: str):
    return _compiled(_code_head(kind, object_name, kind.name, "states, scene, r") + kind.body)


def our_code_values(code: str, scene_dict: Mapping[str, Any], states: np.ndarray) -> np.ndarray:
    """`feature(states, scene)` of our own source (a kind's template, an authored preference
    term), run in this process at every state: (..., state_dim) -> (...)."""
    flat = np.ascontiguousarray(states, dtype=float).reshape(-1, states.shape[-1])
    return np.asarray(_compiled(code)(flat, scene_dict), dtype=float).reshape(states.shape[:-1])


def check_spec(
    kinds: Mapping[str, FeatureKind],
    spec: FeatureSpec,
    where: str,
    owner: str,
    object_types: Sequence[str],
) -> FeatureKind:
    """A domain's rules for a vocabulary feature: a kind it offers, a parameter exactly where
    the kind takes one, and an object type (or axis) the kind may refer to; else an error
    naming what is wrong. Returns the kind."""
    kind = kinds.get(spec.kind)
    if kind is None:
        raise AlgaeError(
            f"{where}: unknown feature '{spec.kind}'; {owner} offers {', '.join(kinds)}"
        )
    takers = [k.name for k in kinds.values() if k.parameter is not None]
    if (kind.parameter is not None) != (spec.radius is not None):
        raise AlgaeError(
            f"{where}: 'radius' is required by {', '.join(takers) or 'no kind'} and only by them"
        )
    allowed = AXES if kind.takes == AXIS else (*sorted(object_types), "goal", "start")
    if spec.object not in allowed:
        raise AlgaeError(
            f"{where}: feature {spec.kind} takes one of {', '.join(allowed)}, not '{spec.object}'"
        )
    return kind


def kinds_table(*kinds: FeatureKind) -> dict[str, FeatureKind]:
    return {k.name: k for k in kinds}
