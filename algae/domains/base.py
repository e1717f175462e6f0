"""The small interface every domain family offers, and the scene a learner is allowed to see.

A domain family (grid navigation, the JACO arm, the Spot robot) turns a learner-visible Scene
into a trajectory set and evaluates features on states. Everything grid-specific lives in its
own module; the learning code (IRL, planning, validation) only sees arrays from this interface.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import cachetools
import numpy as np

from algae.errors import AlgaeError
from algae.features.spec import FeatureSpec
from algae.features.vocabulary import FeatureKind
from algae.store import ArrayStore, implementation_digest, name_array

#: How the figures draw the colour names the shipped scenes use; any other colour a scene spec
#: names must be one matplotlib knows (a CSS colour name such as 'gold', or '#rrggbb').
PALETTE = {
    "red": "#d62728",
    "blue": "#1f77b4",
    "green": "#2ca02c",
    "orange": "#ff7f0e",
    "gray": "#7f7f7f",
    "white": "#dddddd",
    "purple": "#9467bd",
    "cyan": "#17becf",
    "brown": "#8c564b",
    "tan": "#d2b48c",
}


def drawn_color(name: str) -> str:
    """The colour a figure draws for a scene object's colour name."""
    return PALETTE.get(name.lower(), name)


def positive_field(data: dict[str, Any], name: str, default: float, source: str) -> float:
    """A scene spec's optional positive number (`relevance`, `min_travel`), or a clear error."""
    value = data.get(name, default)
    if isinstance(value, bool) or not isinstance(value, int | float) or value <= 0:
        raise AlgaeError(f"{source}: field '{name}' should be a positive number")
    return float(value)


def object_color(props: Any, where: str) -> str:
    """An object's `color` in a scene spec: a name the figures can draw, or a clear error
    (an unknown name used to come out gray in every figure without a word)."""
    from matplotlib.colors import is_color_like

    color = props.get("color") if isinstance(props, dict) else None
    if not isinstance(color, str):
        raise AlgaeError(f"{where} needs a 'color' string")
    if color.lower() not in PALETTE and not is_color_like(color):
        raise AlgaeError(
            f"{where}.color: '{color}' is not a colour name; use one of "
            f"{', '.join(PALETTE)}, another CSS colour name (e.g. 'gold') or '#rrggbb'"
        )
    return color


@dataclass(frozen=True)
class SceneObject:
    type: str
    color: str
    position: tuple[float, ...]


@dataclass(frozen=True)
class Scene:
    """What the learner (and the language model) may know about one scene: no reward in here."""

    kind: str
    domain: str
    scenario: str
    scene_id: str
    split: str
    task: str
    start: tuple[float, ...]
    goal: tuple[float, ...]
    objects: tuple[SceneObject, ...]
    layout: dict[str, Any] = field(default_factory=dict)

    def positions_of(self, object_type: str) -> np.ndarray:
        """Positions of every object of a type (the goal and start count as types)."""
        if object_type == "goal":
            return np.array([self.goal], dtype=float)
        if object_type == "start":
            return np.array([self.start], dtype=float)
        found = [o.position for o in self.objects if o.type == object_type]
        if not found:
            present = sorted({o.type for o in self.objects} | {"goal", "start"})
            raise AlgaeError(
                f"scene {self.domain}/{self.scenario}/{self.scene_id}: no object of type "
                f"'{object_type}' (present: {', '.join(present)})"
            )
        return np.array(found, dtype=float)

    def object_types(self) -> list[str]:
        return sorted({o.type for o in self.objects})

    def public_dict(self) -> dict[str, Any]:
        """The scene as a language model or its code sees it: positions, task and layout, but
        no benchmark identifiers (a scenario named 'Stove' would give the answer away)."""
        return json.loads(self.public_json)  # a fresh copy: the caller may change it

    @functools.cached_property
    def public_json(self) -> str:
        """public_dict as canonical JSON, made once per scene object: what keys the values
        computed from what a feature's code can read of the scene."""
        record = json.loads(self.to_json())
        for name in ("domain", "scenario", "scene_id", "split"):
            record.pop(name)
        record["layout"].pop(RECORDED, None)  # the set's business: long, and no feature's input
        return json.dumps(record, sort_keys=True)

    def to_json(self) -> str:
        """The scene as canonical JSON (sorted keys): what keys every cache of its trajectory
        set and feature values. Made once per scene object, since the stages key by it
        hundreds of thousands of times; a Scene is a value and nothing changes its layout."""
        return self._json

    @functools.cached_property
    def _json(self) -> str:
        record = {
            "kind": self.kind,
            "domain": self.domain,
            "scenario": self.scenario,
            "scene_id": self.scene_id,
            "split": self.split,
            "task": self.task,
            "start": list(self.start),
            "goal": list(self.goal),
            "objects": [
                {"type": o.type, "color": o.color, "position": list(o.position)}
                for o in self.objects
            ],
            "layout": self.layout,
        }
        return json.dumps(record, sort_keys=True)

    @staticmethod
    def from_json(text: str, where: str = "scene") -> Scene:
        try:
            r = json.loads(text)
            return Scene(
                kind=r["kind"],
                domain=r["domain"],
                scenario=r["scenario"],
                scene_id=r["scene_id"],
                split=r["split"],
                task=r["task"],
                start=tuple(float(v) for v in r["start"]),
                goal=tuple(float(v) for v in r["goal"]),
                objects=tuple(
                    SceneObject(o["type"], o["color"], tuple(float(v) for v in o["position"]))
                    for o in r["objects"]
                ),
                layout=dict(r.get("layout", {})),
            )
        except (ValueError, KeyError, TypeError) as exc:
            raise AlgaeError(f"{where}: scene description is not valid ({exc!r})") from None


#: How a scenario's scenes are drawn: given a maker of one candidate scene, where it is drawn
#: (for an error's message) and the errors of a draw that count as a miss, one scene. The
#: simulated user's (algae.user.oracle.relevant_draw) draws again until the hidden preference
#: matters in the scene; the domains take it as an argument so that they import no side of the
#: benchmark.
SceneDraw = Callable[[Callable[[], "Scene"], str, tuple[type[Exception], ...]], "Scene"]


#: The layout key under which a recording's scene keeps its demonstrations (in the domain's
#: own coordinates: the arm's joint angles, the Spot's states), so that its trajectory set holds
#: them (`with_recorded`).
RECORDED = "recorded"


def recording_scene(scene: Scene, demos: np.ndarray) -> Scene:
    """The scene with a recording's demonstrations kept in its layout (RECORDED), so that its
    trajectory set holds them and draws around them (`with_recorded`)."""
    return dataclasses.replace(scene, layout={**scene.layout, RECORDED: demos.tolist()})


@dataclass(frozen=True)
class TrajectorySet:
    """Candidate trajectories of one scene, states stacked as (|T|, horizon, state_dim).

    exact is True when the set holds every feasible trajectory (the grid), so that the MaxEnt
    partition function, the argmax and the best and worst trajectories are exact; otherwise the
    set is a sample and those are estimates over it.
    """

    states: np.ndarray
    exact: bool

    def __len__(self) -> int:
        return int(self.states.shape[0])

    def index_of(self, trajectory: np.ndarray) -> int:
        """Index of a trajectory in the set; -1 if it is not a member."""
        if trajectory.shape != self.states.shape[1:]:
            return -1
        # the rows close at the middle waypoint first: the whole set is megabytes, the rows
        # that pass there are few, and a member must pass everywhere
        middle = trajectory.shape[0] // 2
        rows = np.flatnonzero(
            np.all(np.isclose(self.states[:, middle], trajectory[middle]), axis=-1)
        )
        close = np.all(np.isclose(self.states[rows], trajectory[None]), axis=(1, 2))
        hits = rows[close]
        return int(hits[0]) if hits.size else -1


def with_recorded(sampled: np.ndarray, around: np.ndarray, recorded: np.ndarray) -> TrajectorySet:
    """The set of a recorded scene: the sampler's own draws (|T|, horizon, d), as many drawn
    around the recording's demonstrations, and the demonstrations (n, horizon, d) themselves
    as members; read-only.

    MaxEnt IRL scores a demonstration against a partition function over the trajectories it
    was chosen from, so the set must hold it and the motions like it. The benchmark's
    simulated demonstrations are drawn from the set: they are members, and the set is where
    they come from. A recording's are neither. Over a set that lacks them, a feature that
    tells "recorded" from "sampled" gives them a likelihood above one and an unbounded weight
    (we saw +5e9); over a set that holds them but nothing like them, any trait of how the
    person moved that the sampler never makes (how far the hand swings out, a wrist held
    still) explains them as well as what they cared about. Draws of the sampler's own
    deformations bent around each demonstration, instead of around the straight line, cover
    that part of the space with motions of the person's style that differ in everything
    else, so what is left to explain a demonstration against its neighbours is what the
    person chose. As members the demonstrations are also what the planner is barred from."""
    out = np.concatenate([sampled, around, recorded])
    out.setflags(write=False)
    return TrajectorySet(states=out, exact=False)


class Domain(Protocol):
    """A domain family: trajectory sets and per-state features for its scenes."""

    kind: str
    #: the relations its state supports, each defined once (algae/features/vocabulary.py)
    kinds: dict[str, FeatureKind]

    def state_layout(self, scene: Scene) -> list[str]:
        """Names of the numbers in one state vector."""
        ...

    def trajectory_set(self, scene: Scene) -> TrajectorySet:
        """The candidate trajectories from the scene's start to its goal."""
        ...

    def state_features(self, scene: Scene, states: np.ndarray, spec: FeatureSpec) -> np.ndarray:
        """A feature's value at every state: (..., horizon, state_dim) -> (..., horizon)."""
        ...

    def check_feature(self, scene: Scene, spec: FeatureSpec) -> None:
        """Raise AlgaeError if the feature is not in this domain's vocabulary for the scene."""
        ...

    def describe(self, spec: FeatureSpec) -> str:
        """The feature in words, as a user or a language model reads it."""
        ...

    def query_scene(self, train: Scene, rng: np.random.Generator, scene_id: str) -> Scene:
        """A scene to ask the user for one more demonstration in, drawn from what the learner
        sees of the training scene (algae/asking.py)."""
        ...


@runtime_checkable
class Deformable(Domain, Protocol):
    """A domain whose plans a local optimizer may bend beyond the sampled set (algae/refine.py)."""

    #: how many coordinates per waypoint `deformations` bends
    deformed_coordinates: int

    def deformations(
        self, scene: Scene, base: np.ndarray, coefficients: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Trajectories near `base` for coefficients (n, waves, deformed_coordinates), and which
        ones are feasible."""
        ...


Box = tuple[tuple[float, float], tuple[float, float]]


def region_box(value: Any, where: str) -> Box:
    """A scene spec's [[x min, x max], [y min, y max]] (a shift region, Spot's safe zone)."""
    if (
        not isinstance(value, list)
        or len(value) != 2
        or not all(
            isinstance(side, list)
            and len(side) == 2
            and all(isinstance(v, int | float) for v in side)
            and side[0] < side[1]
            for side in value
        )
    ):
        raise AlgaeError(f"{where} should be [[x min, x max], [y min, y max]] with min < max")
    return tuple(tuple(float(v) for v in side) for side in value)  # type: ignore[return-value]


def scattered(
    objects: Sequence[SceneObject],
    rng: np.random.Generator,
    box: Box,
    heights: tuple[float, float] | None = None,
) -> tuple[SceneObject, ...]:
    """Every object moved to a point drawn uniformly in the plane's `box`, at its own height
    or, given `heights` (low, high), at one drawn uniformly between them.

    Query scenes use it: two candidate features about different objects, or about one object
    in different relations ("near it" against "on average far from it"), predict the same
    demonstrations while the objects stay where training had them, and part ways once they
    are elsewhere. The learner does not know which object matters, so all of them move."""
    (x0, x1), (y0, y1) = box
    moved = []
    for o in objects:
        x, y = float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))
        rest = o.position[2:]
        if heights is not None:
            rest = (round(float(rng.uniform(*heights)), 6),)
        moved.append(dataclasses.replace(o, position=(round(x, 6), round(y, 6), *rest)))
    return tuple(moved)


#: The most bytes of trajectory sets a process keeps, per domain that samples them. A stage
#: builds every run's training set before its workers fork (to send them to the sandbox in a
#: few batches), and the workers find those sets ready only if they were kept: an arm's set
#: is ~16 MB and takes ~60 ms to sample, and the shipped scenes give a stage 60 of them.
SET_CACHE_BYTES = 1536 << 20

#: The scenes whose sampled sets go to the store of `keep_sets_in`: the training scene and the
#: scenes the learner asked in, which every stage of the loop reads again (some forty stages of
#: the shipped pipeline, each in a process of its own). A test scene is read by evaluation
#: alone, and a run has ten of them: kept, they would fill a disk for little.
STORED_SPLITS = frozenset({"train", "query"})


@dataclass
class _SetStoreInCharge:
    """The store sampled sets are kept in between stages (None: this process only)."""

    store: ArrayStore | None = None


_set_store = _SetStoreInCharge()


def keep_sets_in(store: ArrayStore | None) -> None:
    """Keep the sampled trajectory sets of the learner's scenes (STORED_SPLITS) of the domains
    whose sets cost more to sample than to read (`kept_sets(stored=True)`) in `store`, for
    the stages after this one; None keeps them in this process only. A stage sets it once,
    before its workers fork (they inherit it)."""
    _set_store.store = store


def kept_sets(
    build: Callable[[str], TrajectorySet], stored: bool = False
) -> Callable[[str], TrajectorySet]:
    """`build` (a scene's JSON -> its sampled trajectory set) with its sets kept, the least
    recently used going first once they pass SET_CACHE_BYTES; with `stored`, the sets of the
    learner's scenes are also read from, and written to, the store of `keep_sets_in`. A set
    read there is the very numbers `build` made (its key is the scene and algae's code)."""

    def read_or_build(scene_json: str) -> TrajectorySet:
        key = _set_key(build, scene_json)
        made = _read_or_build(key, scene_json)
        name_array(made.states, f"set {key}")  # its numbers are the key's, read or made
        return made

    def _read_or_build(key: str, scene_json: str) -> TrajectorySet:
        store = _set_store.store if stored else None
        if store is None or json.loads(scene_json)["split"] not in STORED_SPLITS:
            return build(scene_json)
        states = store.get(key)
        if states is not None and states.ndim == 3:
            states.setflags(write=False)
            return TrajectorySet(states=states, exact=False)
        made = build(scene_json)
        if not made.exact:  # an enumerated set is not sampled: it is never stored
            store.put(key, made.states)
        return made

    cache: cachetools.LRUCache = cachetools.LRUCache(
        maxsize=SET_CACHE_BYTES, getsizeof=lambda kept: kept.states.nbytes
    )
    return cachetools.cached(cache, lock=threading.Lock())(read_or_build)


def _set_key(build: Callable[[str], TrajectorySet], scene_json: str) -> str:
    digest = hashlib.sha256(implementation_digest().encode())
    digest.update(f"{build.__module__}.{build.__qualname__}\0".encode())
    digest.update(scene_json.encode())
    return digest.hexdigest()
