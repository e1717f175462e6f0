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

import ast
import textwrap
import threading
import weakref
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import cachetools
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
    kind: FeatureKind,
    scene_dict: Mapping[str, Any],
    states: np.ndarray,
    spec: FeatureSpec,
    scene_key: str | None = None,
) -> np.ndarray:
    """The kind's value at every state: (..., state_dim) -> (...), from its own code: the body
    of feature_code, compiled once per kind and object with the parameter `r` an argument
    (the same number feature_code writes out: a float's repr reads back as itself), since a
    profile over the parameter asks for dozens of its values and each new source costs a
    compile.

    Over a lasting array (a trajectory set) of a scene named by `scene_key` (its public JSON:
    what the code can read of it), a parametric kind runs in two parts (`_kind_parts`): what
    its code computes before it reads r is kept, so the next value of r computes only the
    rest, with the same operations on the same numbers."""
    if kind.parameter is None or scene_key is None or not lasting(states):
        return _per_state(_kind_function(kind, spec.object), states, scene_dict, spec.radius)
    parts = _kind_parts(kind, spec.object)
    key = (id(states), scene_key, kind, spec.object)
    with _BEFORE_R_LOCK:
        kept = _BEFORE_R.get(key)
    if kept is None or kept.states() is not states:
        kept = _BeforeR(weakref.ref(states), _read_only(parts.before_r(_rows(states), scene_dict)))
        with _BEFORE_R_LOCK:
            _BEFORE_R[key] = kept
    return _per_state(parts.after_r, states, scene_dict, spec.radius, *kept.values)


def lasting(states: np.ndarray) -> bool:
    """Whether the array cannot change under us, so that what is computed from it may be kept
    by its identity: read-only and owning its memory (a read-only view of a writable array
    can change). Trajectory sets are such arrays; a batch of plans is not."""
    return not states.flags.writeable and states.base is None


@lru_cache(maxsize=512)
def _kind_function(kind: FeatureKind, object_name: str):
    return _compiled(_code_head(kind, object_name, kind.name, "states, scene, r") + kind.body)


@dataclass(frozen=True)
class _KindParts:
    """A parametric kind's code cut before its first statement that reads r: `before_r`
    returns the values of the names the rest reads, `after_r` takes them after r."""

    before_r: Callable[..., tuple[Any, ...]]
    after_r: Callable[..., Any]


@lru_cache(maxsize=512)
def _kind_parts(kind: FeatureKind, object_name: str) -> _KindParts:
    lines = kind.body.splitlines(keepends=True)
    statements = ast.parse(textwrap.dedent(kind.body)).body
    cut = next(
        (i for i, statement in enumerate(statements) if "r" in _names(statement, ast.Load)),
        len(statements) - 1,
    )
    first_after = statements[cut].lineno - 1
    before = _code_head(kind, object_name, kind.name, "states, scene") + "".join(
        lines[:first_after]
    )
    made = _names(ast.parse(before + "    pass\n"), ast.Store)  # the targets, and what follows
    read = set().union(*(_names(statement, ast.Load) for statement in statements[cut:]))
    passed = sorted(made & read)
    before += f"    return ({', '.join(passed)},)\n"
    after = "import numpy as np\n\n\ndef feature(" + ", ".join(["states", "scene", "r", *passed])
    after += "):\n" + "".join(lines[first_after:])
    return _KindParts(_compiled(before), _compiled(after))


def _read_only(values: tuple[Any, ...]) -> tuple[Any, ...]:
    """Kept values made read-only, so that code after r that changed one in place would
    fail instead of changing what the next value of r reads."""
    for value in values:
        if isinstance(value, np.ndarray):
            value.setflags(write=False)
    return values


def _names(tree: ast.AST, context: type) -> set[str]:
    """The names a statement reads (ast.Load) or binds (ast.Store)."""
    return {
        node.id
        for node in ast.walk(tree)
        if isinstance(node, ast.Name) and isinstance(node.ctx, context)
    }


@dataclass(frozen=True)
class _BeforeR:
    """What a parametric kind's code computed before reading r, over one lasting array of
    states (held weakly: its identity is checked on use, as another array may take its id)."""

    states: weakref.ref
    values: tuple[Any, ...]


def _before_r_size(kept: _BeforeR) -> int:
    return sum(getattr(value, "nbytes", 64) for value in kept.values)


#: The most bytes of kept values before r: a profile over a parameter asks for dozens of
#: values of r on the same few sets.
BEFORE_R_BYTES = 128 << 20
_BEFORE_R: cachetools.LRUCache = cachetools.LRUCache(BEFORE_R_BYTES, getsizeof=_before_r_size)
_BEFORE_R_LOCK = threading.Lock()


def our_code_values(code: str, scene_dict: Mapping[str, Any], states: np.ndarray) -> np.ndarray:
    """`feature(states, scene)` of our own source (a kind's template, an authored preference
    term), run in this process at every state: (..., state_dim) -> (...)."""
    return _per_state(_compiled(code), states, scene_dict)


def _per_state(function: Callable[..., Any], states: np.ndarray, *arguments: Any) -> np.ndarray:
    """`function(states, *arguments)` of a feature's code, which takes states as rows
    (n, state_dim), over states of any leading shape: (..., state_dim) -> (...)."""
    return np.asarray(function(_rows(states), *arguments), dtype=float).reshape(states.shape[:-1])


def _rows(states: np.ndarray) -> np.ndarray:
    """States of any leading shape as the rows (n, state_dim) a feature's code takes."""
    return np.ascontiguousarray(states, dtype=float).reshape(-1, states.shape[-1])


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
