"""2D grid navigation (GridRobot, Lavaland, Island): scene specs, exact trajectory sets, features.

A trajectory is `moves + 1` cells from the start to the goal, one of the four moves per step,
never leaving the grid. With 8 moves on 5x5 there are at most 4^8 move sequences, so the set of
every feasible trajectory is enumerated outright and the learning problem over it is exact.
"""

from __future__ import annotations

import dataclasses
import itertools
import zlib
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from algae.domains.base import (
    Scene,
    SceneDraw,
    SceneObject,
    TrajectorySet,
    object_color,
)
from algae.errors import AlgaeError
from algae.features.spec import (
    COORDINATE,
    WRITTEN,
    FeatureSpec,
    check_object_name,
)
from algae.features.vocabulary import FeatureKind, check_spec, kind_values, kinds_table

KIND = "grid"
MOVES = np.array([(1, 0), (-1, 0), (0, 1), (0, -1)], dtype=np.int64)
RESERVED_TYPES = ("start", "goal")

_DISTANCES = "    d = np.linalg.norm(states[:, None, :] - targets[None, :, :], axis=-1)\n"

#: The grid's per-state vocabulary: the agent's position against the objects of a type.
KINDS = kinds_table(
    FeatureKind(
        "distance",
        "mean Euclidean distance from the agent to the objects of a type",
        "average distance from the robot to the {object}",
        _DISTANCES + "    return d.mean(axis=1)\n",
    ),
    FeatureKind(
        "nearest_distance",
        "Euclidean distance from the agent to the nearest object of a type",
        "distance from the robot to the nearest {object}",
        _DISTANCES + "    return d.min(axis=1)\n",
    ),
    FeatureKind(
        "proximity",
        "closeness within a radius: max(0, r - distance to the nearest object)",
        "how close the robot comes to the nearest {object}, within {r:g} cells",
        _DISTANCES + "    return np.maximum(0.0, r - d.min(axis=1))\n",
        parameter="radius",
        span="nearest_distance",
    ),
    FeatureKind(
        "on",
        "1 when the agent stands on a cell of the object type, else 0",
        "whether the robot stands on a {object} cell",
        _DISTANCES + "    return (d.min(axis=1) < 0.5).astype(float)\n",
    ),
)


def describe(spec: FeatureSpec) -> str:
    """A feature in words, as a user or a language model would read it."""
    if spec.kind in WRITTEN:
        return spec.description or spec.name
    if spec.kind == COORDINATE:
        return f"coordinate {'xy'[spec.index or 0]} of the robot at step {spec.step}"
    return KINDS[spec.kind].describe(spec) if spec.kind in KINDS else spec.name


# --------------------------------------------------------------------------------------------
# Scene specs: an ASCII map, an object legend, distractors, the shift object and the preference.


@dataclass(frozen=True)
class GridScenario:
    """A grid world read from a scene spec: the map, its objects, the task and how shifts move
    things. The spec's hidden preference is the simulated user's (algae/user/benchmark.py)."""

    source: str
    domain: str
    scenario: str
    task: str
    width: int
    height: int
    moves: int
    start: tuple[int, int]
    goal: tuple[int, int]
    fixed: tuple[tuple[str, tuple[int, int]], ...]
    colors: dict[str, str]
    distractors: dict[str, int]
    shift_object: str

    kind: str = KIND

    def check_feature(self, spec: FeatureSpec, where: str) -> None:
        """Whether `spec` is a feature of this world (a kind of the grid's vocabulary, about an
        object type it declares), else an error naming the spec file and `where`."""
        _known_type(spec.object, self.colors, self.source, where)
        check_kind(spec, f"{self.source}: {where}")

    def sample_scenes(self, seed: int, n_test: int, set_size: int, draw: SceneDraw) -> list[Scene]:
        """The training scene and n_test Goal-shift and n_test Object-shift test scenes, each
        from `draw` (the grid's set is every walk, so set_size does not apply)."""
        rng = np.random.default_rng([seed, zlib.crc32(f"{self.domain}/{self.scenario}".encode())])
        occupied = {self.start, self.goal, *(cell for _, cell in self.fixed)}
        objects = list(self.fixed)
        for object_type, count in sorted(self.distractors.items()):
            for _ in range(count):
                free = [c for c in self._cells() if c not in occupied]
                if not free:
                    raise AlgaeError(
                        f"{self.source}: no free cell left for distractor {object_type}"
                    )
                cell = free[int(rng.integers(len(free)))]
                occupied.add(cell)
                objects.append((object_type, cell))
        scenes = [self._relevant(draw, "train", "train", lambda: (self.goal, objects))]
        for i in range(n_test):
            scenes.append(
                self._relevant(
                    draw, f"goal-{i}", "goal", lambda: (self._shifted_goal(rng, objects), objects)
                )
            )
        for i in range(n_test):
            scenes.append(
                self._relevant(
                    draw,
                    f"object-{i}",
                    "object",
                    lambda: (self.goal, self._shifted_objects(rng, objects)),
                )
            )
        return scenes

    def _relevant(self, draw: SceneDraw, scene_id: str, split: str, make) -> Scene:
        """A scene from `make` (goal, objects) as `draw` gives it: the simulated user's draws
        again until each hidden preference matters in it, as the arm's and Spot's are: a test
        scene where the task alone is already best cannot tell learners apart. The training
        scene's map is fixed, so there only a bad spec fails, with the score."""
        return draw(
            lambda: self._scene(scene_id, split, *make()),
            f"{self.source} ({split} scene)",
            (),
        )

    def _cells(self) -> list[tuple[int, int]]:
        return [(x, y) for y in range(self.height) for x in range(self.width)]

    def _scene(self, scene_id: str, split: str, goal, objects) -> Scene:
        return Scene(
            kind=KIND,
            domain=self.domain,
            scenario=self.scenario,
            scene_id=scene_id,
            split=split,
            task=self.task,
            start=tuple(float(v) for v in self.start),
            goal=tuple(float(v) for v in goal),
            objects=tuple(
                SceneObject(t, self.colors[t], (float(c[0]), float(c[1]))) for t, c in objects
            ),
            layout={"width": self.width, "height": self.height, "moves": self.moves},
        )

    def _shifted_goal(self, rng: np.random.Generator, objects) -> tuple[int, int]:
        """A new goal the start can reach in exactly `moves` moves, off every object."""
        taken = {cell for _, cell in objects} | {self.start, self.goal}
        free = [c for c in self._cells() if c not in taken]
        candidates = goal_cells(free, self.start, self.moves)
        if not candidates:
            raise AlgaeError(f"{self.source}: no cell can serve as a shifted goal")
        return candidates[int(rng.integers(len(candidates)))]

    def _shifted_objects(self, rng: np.random.Generator, objects):
        """Every object of the shift type translated by one random offset, shape kept."""
        moving = [cell for t, cell in objects if t == self.shift_object]
        others = {cell for t, cell in objects if t != self.shift_object} | {self.start, self.goal}
        offsets = []
        for dx, dy in itertools.product(
            range(-self.width + 1, self.width), range(-self.height + 1, self.height)
        ):
            moved = [(x + dx, y + dy) for x, y in moving]
            if (dx, dy) != (0, 0) and all(
                0 <= x < self.width and 0 <= y < self.height and (x, y) not in others
                for x, y in moved
            ):
                offsets.append((dx, dy))
        if not offsets:
            raise AlgaeError(
                f"{self.source}: 'shift_object' {self.shift_object} cannot move anywhere"
            )
        dx, dy = offsets[int(rng.integers(len(offsets)))]
        return [
            (t, (c[0] + dx, c[1] + dy)) if t == self.shift_object else (t, c) for t, c in objects
        ]


def goal_cells(free: list[tuple[int, int]], start: tuple[int, int], moves: int) -> list:
    """The free cells a goal may take: reachable from the start in exactly `moves` moves, and
    at least two cells away from it."""
    return [c for c in free if _reachable(start, c, moves) and _manhattan(start, c) >= 2]


def _manhattan(a, b) -> int:
    return abs(a[0] - b[0]) + abs(a[1] - b[1])


def _reachable(a, b, moves: int) -> bool:
    d = _manhattan(a, b)
    return d <= moves and (moves - d) % 2 == 0


def _field(data: dict, name: str, types, source: str):
    if name not in data:
        raise AlgaeError(f"{source}: missing field '{name}'")
    value = data[name]
    if not isinstance(value, types):
        raise AlgaeError(f"{source}: field '{name}' should be {types}, got {value!r}")
    return value


def moves_field(data: dict[str, Any], source: str) -> int:
    """The spec's `moves` (default 8): a positive whole number."""
    moves = data.get("moves", 8)
    if isinstance(moves, bool) or not isinstance(moves, int) or moves < 1:
        raise AlgaeError(
            f"{source}: field 'moves' should be a positive whole number, got {moves!r}"
        )
    return moves


def parse_scenario(data: dict[str, Any], source: str) -> GridScenario:
    """Read a grid scene spec (already parsed from YAML) into a scenario, checking every field."""
    domain = _field(data, "domain", str, source)
    scenario = _field(data, "scenario", str, source)
    task = _field(data, "task", str, source)
    moves = moves_field(data, source)
    raw_map = _field(data, "map", str, source)
    rows = [row.replace(" ", "") for row in raw_map.strip().splitlines()]
    if not rows or len({len(r) for r in rows}) != 1:
        raise AlgaeError(f"{source}: field 'map' must be a rectangle of equal-length rows")
    legend = _field(data, "legend", dict, source)
    types = _field(data, "objects", dict, source)
    colors = {}
    for name, props in types.items():
        check_object_name(name, f"{source}: objects.{name}")
        if name in RESERVED_TYPES:
            raise AlgaeError(f"{source}: objects.{name}: '{name}' is reserved; use the legend")
        colors[name] = object_color(props, f"{source}: objects.{name}")

    def known(object_type: str, where: str) -> str:
        return _known_type(object_type, colors, source, where)

    start = goal = None
    fixed: list[tuple[str, tuple[int, int]]] = []
    for y, row in enumerate(rows):
        for x, char in enumerate(row):
            if char == ".":
                continue
            if char not in legend:
                raise AlgaeError(f"{source}: map cell ({x},{y}) is '{char}', not in the legend")
            object_type = known(str(legend[char]), f"legend '{char}'")
            if object_type == "start":
                if start is not None:
                    raise AlgaeError(f"{source}: map has more than one start")
                start = (x, y)
            elif object_type == "goal":
                if goal is not None:
                    raise AlgaeError(f"{source}: map has more than one goal")
                goal = (x, y)
            else:
                fixed.append((object_type, (x, y)))
    if start is None or goal is None:
        raise AlgaeError(f"{source}: map needs one start and one goal cell")
    if not _reachable(start, goal, moves):
        raise AlgaeError(
            f"{source}: the goal {goal} cannot be reached from the start {start} in exactly "
            f"{moves} moves (Manhattan distance and moves must have the same parity)"
        )

    distractors = {}
    for name, count in (data.get("distractors") or {}).items():
        known(name, f"distractors.{name}")
        if not isinstance(count, int) or count < 0:
            raise AlgaeError(f"{source}: distractors.{name} should be a count, got {count!r}")
        distractors[name] = count
    shift_object = known(_field(data, "shift_object", str, source), "shift_object")
    if not any(t == shift_object for t, _ in fixed):
        raise AlgaeError(f"{source}: shift_object '{shift_object}' is not on the map")

    return GridScenario(
        source=source,
        domain=domain,
        scenario=scenario,
        task=task,
        width=len(rows[0]),
        height=len(rows),
        moves=moves,
        start=start,
        goal=goal,
        fixed=tuple(fixed),
        colors=colors,
        distractors=distractors,
        shift_object=shift_object,
    )


def _known_type(object_type: str, colors: dict[str, str], source: str, where: str) -> str:
    """The object type if the spec declares it (or it is the start or the goal), else an
    error that lists the declared ones."""
    if object_type not in colors and object_type not in RESERVED_TYPES:
        raise AlgaeError(
            f"{source}: {where}: unknown object type '{object_type}'; declared types are "
            f"{', '.join(sorted(colors))} (add it under 'objects' with a color)"
        )
    return object_type


def check_kind(spec: FeatureSpec, where: str) -> None:
    """The grid's vocabulary rules for a kind and its radius; the object type is checked
    where the scene is known (its legend, or the scene's objects)."""
    check_spec(KINDS, spec, where, "the grid", (spec.object,))


# --------------------------------------------------------------------------------------------
# Trajectory sets and features.


@lru_cache(maxsize=64)
def _walks(width: int, height: int, moves: int, start: tuple[int, int], goal: tuple[int, int]):
    """Every in-grid walk of exactly `moves` moves from start to goal, as (n, moves + 1, 2)."""
    # every sequence of `moves` moves, in itertools.product's order (row k: k's base-4 digits),
    # kept where the moves add up to the way from start to goal, in that order
    sequences = np.indices((4,) * moves, dtype=np.int64).reshape(moves, -1).T
    steps = MOVES[sequences]
    steps = steps[np.all(steps.sum(1) == np.subtract(goal, start), axis=1)]
    cells = np.concatenate(
        [np.broadcast_to(np.array(start), (len(steps), 1, 2)), np.array(start) + steps.cumsum(1)],
        axis=1,
    )
    inside = np.all((cells[..., 0] >= 0) & (cells[..., 0] < width), axis=1) & np.all(
        (cells[..., 1] >= 0) & (cells[..., 1] < height), axis=1
    )
    walks = cells[inside].astype(float)
    walks.setflags(write=False)
    return walks


class GridDomain:
    """The grid family behind the Domain interface."""

    kind = KIND
    kinds = KINDS

    def describe(self, spec: FeatureSpec) -> str:
        return describe(spec)

    def state_layout(self, scene: Scene) -> list[str]:
        return ["x", "y"]

    def trajectory_set(self, scene: Scene) -> TrajectorySet:
        layout = scene.layout
        start = tuple(int(v) for v in scene.start)
        goal = tuple(int(v) for v in scene.goal)
        walks = _walks(
            int(layout["width"]), int(layout["height"]), int(layout["moves"]), start, goal
        )
        return TrajectorySet(states=walks, exact=True)

    def query_scene(self, train: Scene, rng: np.random.Generator, scene_id: str) -> Scene:
        """A scene to ask the user for one more demonstration in: a new start and goal (free
        cells, the goal reachable in exactly `moves` moves and at least two cells away), and in
        half of the draws every object moved to a cell of its own, since "near it" and "on
        average far from it" part ways mostly once the object is elsewhere (the learner does
        not know which object matters, so all move). Only what the learner sees is used."""
        width, height, moves = (int(train.layout[k]) for k in ("width", "height", "moves"))
        objects = train.objects
        if rng.random() < 0.5:
            cells = [(x, y) for y in range(height) for x in range(width)]
            picked = rng.choice(len(cells), size=len(objects), replace=False)
            objects = tuple(
                dataclasses.replace(o, position=tuple(float(v) for v in cells[int(i)]))
                for o, i in zip(objects, picked, strict=True)
            )
        taken = {tuple(int(v) for v in o.position) for o in objects}
        free = [(x, y) for y in range(height) for x in range(width) if (x, y) not in taken]
        for _ in range(1000):
            start = free[int(rng.integers(len(free)))]
            goals = goal_cells(free, start, moves)
            if goals:
                goal = goals[int(rng.integers(len(goals)))]
                return dataclasses.replace(
                    train,
                    scene_id=scene_id,
                    split="query",
                    start=tuple(float(v) for v in start),
                    goal=tuple(float(v) for v in goal),
                    objects=objects,
                )
        raise AlgaeError(f"scene {train.domain}/{train.scenario}: no start and goal to ask in")

    def check_feature(self, scene: Scene, spec: FeatureSpec) -> None:
        check_kind(spec, f"feature {spec.name}")
        scene.positions_of(spec.object)

    def state_features(self, scene: Scene, states: np.ndarray, spec: FeatureSpec) -> np.ndarray:
        self.check_feature(scene, spec)
        return kind_values(
            KINDS[spec.kind], scene.public_dict(), states, spec, scene_key=scene.public_json
        )
