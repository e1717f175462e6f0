"""The JACO 7-DoF arm carrying a cup over a table: scene specs, sampled trajectory sets, features.

A scene fixes the arm's start and goal joint angles and where the objects stand. Its trajectory
set is the straight line in joint space plus smooth random deformations of it (jaco_states),
drawn from a stream seeded by the scene itself, so every stage rebuilds the same set; a
trajectory that brings any link below the table top is dropped. The set is a sample, so the
MaxEnt partition function over it is the importance-sampled estimate (uniform proposal).
"""

from __future__ import annotations

import dataclasses
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache, partial
from typing import Any

import numpy as np

from algae.domains.base import (
    RECORDED,
    Scene,
    SceneDraw,
    SceneObject,
    TrajectorySet,
    kept_sets,
    object_color,
    positive_field,
    region_box,
    scattered,
    with_recorded,
)
from algae.domains.jaco_kinematics import forward_kinematics, link_frames, load_chain
from algae.domains.jaco_states import (
    EE_POSITION,
    WAYPOINTS,
    joint_paths_around,
    kept_state_vectors,
    sample_joint_trajectories,
    state_vectors,
)
from algae.errors import AlgaeError
from algae.features.spec import (
    COORDINATE,
    WRITTEN,
    FeatureSpec,
    check_object_name,
)
from algae.features.vocabulary import AXES, AXIS, FeatureKind, check_spec, kind_values, kinds_table

KIND = "arm"
#: The objects whose xyz every state carries, in the state's order ([91:94], [94:97]).
STATE_OBJECTS = ("human", "laptop")

_FROM_HAND = "    offset = states[:, None, 88:91] - targets[None, :, :]  # from the end effector\n"
_NEAREST = {
    "": "    d = np.linalg.norm(offset, axis=-1).min(axis=1)\n",
    "xy_": "    d = np.linalg.norm(offset[:, :, :2], axis=-1).min(axis=1)\n",
}

#: The arm's per-state vocabulary: the end effector (link 7, which holds the cup) against the
#: objects of a type, and the tilt of each of its axes.
KINDS = kinds_table(
    FeatureKind(
        "distance",
        "distance from the end effector to the nearest object of a type (m)",
        "distance from the cup to the {object}",
        _FROM_HAND + _NEAREST[""] + "    return d\n",
    ),
    FeatureKind(
        "xy_distance",
        "distance in the horizontal plane from the end effector to an object (m)",
        "horizontal distance from the cup to the {object}",
        _FROM_HAND + _NEAREST["xy_"] + "    return d\n",
    ),
    FeatureKind(
        "z_distance",
        "vertical distance between the end effector and an object (m)",
        "height of the cup above or below the {object}",
        _FROM_HAND + "    return np.abs(offset[:, :, 2]).min(axis=1)\n",
    ),
    FeatureKind(
        "proximity",
        "closeness within a radius: max(0, r - distance)",
        "how close the cup comes to the {object}, within {r:g} m",
        _FROM_HAND + _NEAREST[""] + "    return np.maximum(0.0, r - d)\n",
        parameter="radius",
        span="distance",
    ),
    FeatureKind(
        "xy_proximity",
        "closeness in the horizontal plane: max(0, r - xy distance)",
        "how close the cup passes over or beside the {object}, within {r:g} m",
        _FROM_HAND + _NEAREST["xy_"] + "    return np.maximum(0.0, r - d)\n",
        parameter="radius",
        span="xy_distance",
    ),
    FeatureKind(
        "height_above",
        "vertical distance of the end effector from the point r metres above an object",
        "how far the cup is from {r:g} m above the {object}",
        _FROM_HAND + "    return np.abs(offset[:, :, 2] - r).min(axis=1)\n",
        parameter="height",
        span="z_distance",
    ),
    FeatureKind(
        "tilt",
        "1 - (an end-effector axis . world up): 0 when that axis points straight up",
        "how far the cup's {axis} axis tilts away from pointing straight up",
        "    rotation = states[:, 61:70].reshape(-1, 3, 3)  # the end effector's, row-major\n"
        "    return 1.0 - rotation[:, 2, axis]\n",
        takes=AXIS,
    ),
)

#: Where the arm's poses may be: the end effector above the table and in front of the base.
EE_BOX = ((-0.5, 0.4), (-0.6, 0.6), (0.75, 1.1))
#: Lowest height any link from 2 on, or the hand 0.16 m beyond link 7, may reach on a path,
#: and at a start or goal pose, above the table top.
CLEARANCE = 0.02
POSE_CLEARANCE = 0.05
#: Rounds of sampling before a scene counts as too cramped.
SAMPLING_ROUNDS = 6


class TooFewClear(AlgaeError):
    """Too few sampled trajectories of a scene clear the table."""


def describe(spec: FeatureSpec) -> str:
    """A feature in words, as a user or a language model would read it."""
    if spec.kind in WRITTEN:
        return spec.description or spec.name
    if spec.kind == COORDINATE:
        return f"state number {spec.index} of the arm at waypoint {spec.step}"
    return KINDS[spec.kind].describe(spec) if spec.kind in KINDS else spec.name


# --------------------------------------------------------------------------------------------
# Scene specs.


@dataclass(frozen=True)
class ArmObject:
    type: str
    color: str
    position: tuple[float, ...]  # x, y, z
    region: tuple[tuple[float, float], tuple[float, float]] | None  # where a shift may put it


@dataclass(frozen=True)
class ArmScenario:
    """An arm world read from a scene spec: its objects, the task, how far a path must travel and
    how shifts move things. The spec's hidden preference is the simulated user's
    (algae/user/benchmark.py)."""

    source: str
    domain: str
    scenario: str
    task: str
    objects: tuple[ArmObject, ...]
    shift_objects: tuple[str, ...]
    min_travel: float

    kind: str = KIND

    def check_feature(self, spec: FeatureSpec, where: str) -> None:
        """Whether `spec` is a feature of this world (a kind of the domain's vocabulary,
        about one of its object types), else an error naming the spec file and `where`."""
        check_kind(spec, {o.type for o in self.objects}, f"{self.source}: {where}")

    def sample_scenes(self, seed: int, n_test: int, set_size: int, draw: SceneDraw) -> list[Scene]:
        """The training scene, then n_test Goal-shift and n_test Object-shift test scenes.

        Every scene comes from `draw`: the simulated user's draws again until each hidden
        preference matters in it (`score_missing_some` below `relevance`): the set's best
        trajectory for the true reward without any of them, or without any one, must score
        low under the true reward (else the scene could not tell a learner that knows the
        preference from one that does not).
        """
        rng = np.random.default_rng([seed, zlib.crc32(f"{self.domain}/{self.scenario}".encode())])
        objects = {o.type: o.position for o in self.objects}

        def one(scene_id: str, split: str, make: Callable[[], tuple[Any, Any, dict]]) -> Scene:
            return draw(
                lambda: self._scene(scene_id, split, *make(), set_size),
                f"{self.source} ({split} scene)",
                (TooFewClear,),  # poses so near the table that hardly any path clears it
            )

        train = one("train", "train", lambda: (*self._start_goal(rng), objects))
        start = tuple(train.layout["start_joints"])
        scenes = [train]
        for i in range(n_test):
            scenes.append(
                one(f"goal-{i}", "goal", lambda: (start, self._goal_from(rng, start), objects))
            )
        goal = tuple(train.layout["goal_joints"])
        for i in range(n_test):
            scenes.append(
                one(f"object-{i}", "object", lambda: (start, goal, self._moved(rng, objects)))
            )
        return scenes

    def _start_goal(self, rng: np.random.Generator):
        start = _pose(rng, self.source)
        return start, self._goal_from(rng, start)

    def _goal_from(self, rng: np.random.Generator, start) -> tuple[float, ...]:
        start_ee = end_effector(start)
        for _ in range(1000):
            goal = _pose(rng, self.source)
            if np.linalg.norm(end_effector(goal) - start_ee) >= self.min_travel:
                return goal
        raise AlgaeError(f"{self.source}: no goal pose {self.min_travel} m from the start found")

    def _moved(self, rng: np.random.Generator, objects: dict) -> dict:
        moved = dict(objects)
        for o in self.objects:
            if o.type in self.shift_objects and o.region is not None:  # the spec says it has one
                (x0, x1), (y0, y1) = o.region
                moved[o.type] = (
                    float(rng.uniform(x0, x1)),
                    float(rng.uniform(y0, y1)),
                    o.position[2],
                )
        return moved

    def _scene(self, scene_id, split, start, goal, placed: dict, set_size: int) -> Scene:
        start_q, goal_q = np.array(start), _nearest_turn(np.array(start), np.array(goal))
        objects = [(o.type, o.color, placed[o.type]) for o in self.objects]
        return arm_scene(
            (self.domain, self.scenario, self.task, scene_id, split),
            start_q,
            goal_q,
            objects,
            set_size,
            float(placed["table"][2]),
        )


def arm_scene(
    names: tuple[str, str, str, str, str],
    start_q: np.ndarray,
    goal_q: np.ndarray,
    objects: list[tuple[str, str, tuple[float, ...]]],
    set_size: int,
    table_top: float,
) -> Scene:
    """A learner-visible arm scene, (domain, scenario, task, scene_id, split) named, from its
    start and goal joint angles and its objects (type, colour, xyz): what a sampled benchmark
    scene and an imported recording both become."""
    domain, scenario, task, scene_id, split = names
    return Scene(
        kind=KIND,
        domain=domain,
        scenario=scenario,
        scene_id=scene_id,
        split=split,
        task=task,
        start=tuple(round(float(v), 6) for v in end_effector(tuple(start_q))),
        goal=tuple(round(float(v), 6) for v in end_effector(tuple(goal_q))),
        objects=tuple(
            SceneObject(name, color, tuple(float(v) for v in xyz)) for name, color, xyz in objects
        ),
        layout={
            "start_joints": [round(float(v), 6) for v in start_q],
            "goal_joints": [round(float(v), 6) for v in goal_q],
            "waypoints": WAYPOINTS,
            "trajectories": int(set_size),
            "table_top": float(table_top),
        },
    )


def state_objects(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """The human's and the laptop's xyz for the state vector's last six numbers (the paper's
    97). A scene without one of them (a recording of other objects) fills its place with the
    table's xyz: the features read every object from the scene itself, not from the state."""
    types = set(scene.object_types())
    (table,) = scene.positions_of("table")
    human, laptop = (
        scene.positions_of(name)[0] if name in types else table for name in STATE_OBJECTS
    )
    return human, laptop


@lru_cache(maxsize=4096)
def end_effector(q: tuple[float, ...]) -> np.ndarray:
    """The end effector's xyz at one pose; memoized, since sampling a scenario's scenes asks
    for the same start pose again and again."""
    positions, _ = forward_kinematics(np.array(q))
    out = positions[6]
    out.setflags(write=False)
    return out


def _pose(rng: np.random.Generator, source: str) -> tuple[float, ...]:
    """Joint angles, uniform within the limits, whose end effector lies in EE_BOX and whose
    links stay above the table."""
    chain = load_chain()
    low = np.where(np.isfinite(chain.lower), chain.lower, -np.pi)
    high = np.where(np.isfinite(chain.upper), chain.upper, np.pi)
    for _ in range(50):
        q = rng.uniform(low, high, size=(256, len(low)))
        positions, _ = forward_kinematics(q)
        ee = positions[:, 6]
        inside = np.all(
            [(ee[:, i] >= lo) & (ee[:, i] <= hi) for i, (lo, hi) in enumerate(EE_BOX)], 0
        )
        clear = positions[:, 1:, 2].min(axis=1) >= _table_top() + POSE_CLEARANCE
        good = np.flatnonzero(inside & clear)
        if good.size:
            return tuple(round(float(v), 6) for v in q[good[0]])
    raise AlgaeError(f"{source}: could not sample an arm pose above the table")


def _table_top() -> float:
    from algae.domains.jaco_states import TABLE_TOP_Z

    return TABLE_TOP_Z


def _nearest_turn(start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """The goal's continuous joints turned by whole turns to lie within π of the start, so the
    straight line takes the short way round."""
    chain = load_chain()
    free = ~np.isfinite(chain.lower)
    out = goal.copy()
    out[free] = start[free] + (goal[free] - start[free] + np.pi) % (2 * np.pi) - np.pi
    return out


def _number_list(value, size: int, where: str) -> tuple[float, ...]:
    if (
        not isinstance(value, list)
        or len(value) != size
        or not all(isinstance(v, int | float) for v in value)
    ):
        raise AlgaeError(f"{where} should be a list of {size} numbers, got {value!r}")
    return tuple(float(v) for v in value)


def parse_scenario(data: dict[str, Any], source: str) -> ArmScenario:
    """Read an arm scene spec (already parsed from YAML) into a scenario, checking every field."""
    for name in ("domain", "scenario", "task"):
        if not isinstance(data.get(name), str):
            raise AlgaeError(f"{source}: field '{name}' should be a string")
    raw_objects = data.get("objects")
    if not isinstance(raw_objects, dict):
        raise AlgaeError(f"{source}: field 'objects' should map object names to their fields")
    objects = []
    for name, props in raw_objects.items():
        where = f"{source}: objects.{name}"
        check_object_name(name, where)
        color = object_color(props, where)
        position = _number_list(props.get("position"), 3, f"{where}.position")
        region = None
        if "region" in props:
            region = region_box(props["region"], f"{where}.region")
        objects.append(ArmObject(name, color, position, region))
    names = {o.type for o in objects}
    for needed in (*STATE_OBJECTS, "table"):
        if needed not in names:
            raise AlgaeError(f"{source}: objects needs a '{needed}' (the arm's state holds it)")
    (table,) = [o for o in objects if o.type == "table"]
    if abs(table.position[2] - _table_top()) > 1e-9:
        raise AlgaeError(
            f"{source}: objects.table.position: z is {table.position[2]:g}, but the arm stands "
            f"on pybullet_data's table, whose top is at {_table_top():g} m"
        )
    shift = data.get("shift_objects")
    if not isinstance(shift, list) or not shift:
        raise AlgaeError(f"{source}: field 'shift_objects' should list the objects a shift moves")
    for name in shift:
        found = [o for o in objects if o.type == name]
        if not found:
            raise AlgaeError(f"{source}: shift_objects: unknown object '{name}'")
        if found[0].region is None:
            raise AlgaeError(f"{source}: objects.{name} moves in a shift, so it needs a 'region'")
    min_travel = positive_field(data, "min_travel", 0.4, source)
    return ArmScenario(
        source=source,
        domain=data["domain"],
        scenario=data["scenario"],
        task=data["task"],
        objects=tuple(objects),
        shift_objects=tuple(shift),
        min_travel=min_travel,
    )


def check_kind(spec: FeatureSpec, object_types, where: str) -> None:
    check_spec(KINDS, spec, where, "the arm", tuple(object_types))


# --------------------------------------------------------------------------------------------
# Trajectory sets and features.


def clear_of_table(positions: np.ndarray, table_top: float) -> np.ndarray:
    """Which trajectories keep links 2-7 and the hand (frames 1-7 of forward_kinematics, per
    waypoint) at least CLEARANCE above the table top: (n, waypoints, 8, 3) -> (n,)."""
    return positions[..., 1:, 2].min(axis=(-1, -2)) >= table_top + CLEARANCE


def frames_clear_of_table(positions: np.ndarray, count: int, table_top: float) -> np.ndarray:
    """clear_of_table for link_frames' positions (8, 3, count * waypoints) of `count`
    trajectories, read in place (a view in clear_of_table's layout): (count,)."""
    frames = positions.transpose(2, 0, 1).reshape(count, -1, *positions.shape[:2])
    return clear_of_table(frames, table_top)


@partial(kept_sets, stored=True)
def _trajectory_set(scene_json: str) -> TrajectorySet:
    scene = Scene.from_json(scene_json)
    layout = scene.layout
    start, goal = np.array(layout["start_joints"]), np.array(layout["goal_joints"])
    rng = np.random.default_rng(zlib.crc32(scene_json.encode()))
    wanted = int(layout["trajectories"])
    table_top = float(layout["table_top"])
    human, laptop = state_objects(scene)
    # per round: the draws, their frames, which of them clear the table
    rounds: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
    found = drawn = 0
    for _ in range(SAMPLING_ROUNDS):
        # draw what the clearance rate seen so far says is missing, with a margin: forward
        # kinematics of the draws is most of a set's cost
        rate = max(found / drawn, 0.05) if drawn else 1.0
        count = min(int(np.ceil(1.25 * (wanted - found) / rate)) + 16, 8 * wanted)
        q = sample_joint_trajectories(start, goal, count, rng, int(layout["waypoints"]))
        if rounds:
            q = q[1:]  # the straight line comes first, once
        positions, rotations = link_frames(q)
        clear = frames_clear_of_table(positions, len(q), table_top)
        rounds.append((q, positions, rotations, clear))
        found, drawn = found + int(clear.sum()), drawn + len(q)
        if found >= wanted:
            break
    if found < wanted:
        raise TooFewClear(
            f"scene {scene.domain}/{scene.scenario}/{scene.scene_id}: only {found} of "
            f"{wanted} sampled trajectories stay above the table"
        )
    states = kept_state_vectors(rounds, wanted, human, laptop)
    if RECORDED in layout:
        demos = np.array(layout[RECORDED])
        near = joint_paths_around(demos, wanted, rng)
        near_frames = forward_kinematics(near)
        clear = clear_of_table(near_frames[0], table_top)
        around = state_vectors(near[clear], human, laptop, tuple(f[clear] for f in near_frames))
        return with_recorded(states, around, state_vectors(demos, human, laptop))
    states.setflags(write=False)
    return TrajectorySet(states=states, exact=False)


class ArmDomain:
    """The JACO family behind the Domain interface."""

    kind = KIND
    kinds = KINDS
    deformed_coordinates = 7  # the joints that `deformations` bends

    def describe(self, spec: FeatureSpec) -> str:
        return describe(spec)

    def state_layout(self, scene: Scene) -> list[str]:
        names = [f"joint_{i + 1}" for i in range(7)]
        names += [f"link_{i + 1}_R{r}{c}" for i in range(7) for r in range(3) for c in range(3)]
        names += [f"link_{i + 1}_{a}" for i in range(7) for a in AXES]
        return names + [f"{o}_{a}" for o in STATE_OBJECTS for a in AXES]

    def trajectory_set(self, scene: Scene) -> TrajectorySet:
        return _trajectory_set(scene.to_json())

    def positions(self, states: np.ndarray) -> np.ndarray:
        """The end effector's xyz at every state."""
        return states[..., EE_POSITION]

    def deformations(
        self, scene: Scene, base: np.ndarray, coefficients: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Trajectories near `base` (waypoints, 97) for a local optimizer (algae/refine.py):
        coefficients (n, waves, 7) scale 1..waves half-sine bumps per joint, zero at both
        ends, so start and goal stay; joint limits clip as for the set. Returns the states
        (n, waypoints, 97) and which ones keep every link and the hand clear of the table."""
        chain = load_chain()
        t = np.linspace(0.0, 1.0, base.shape[0])
        shapes = np.sin(np.pi * np.arange(1, coefficients.shape[1] + 1)[:, None] * t)
        shapes[:, [0, -1]] = 0.0
        bumps = np.einsum("bw,nbj->nwj", shapes, coefficients)
        q = np.clip(base[None, :, :7] + bumps, chain.lower, chain.upper)
        frames = forward_kinematics(q)
        clear = clear_of_table(frames[0], float(scene.layout["table_top"]))
        human, laptop = state_objects(scene)
        return state_vectors(q, human, laptop, frames), clear

    def query_scene(self, train: Scene, rng: np.random.Generator, scene_id: str) -> Scene:
        """A scene to ask the user for one more demonstration in: new start and goal poses
        (uniform within the joint limits, the end effector in front of the arm and above the
        table, as any scene's), travelling at least half as far as the training scene's start
        and goal; in half of the draws every object also moves, within the plane of the
        workspace the end effector is drawn in (EE_BOX), at its own height (see
        `scattered`). Only what the learner sees is used."""
        where = f"scene {train.domain}/{train.scenario}"
        travel = float(np.linalg.norm(np.subtract(train.goal, train.start)))
        objects = train.objects
        if rng.random() < 0.5:
            objects = scattered(objects, rng, (EE_BOX[0], EE_BOX[1]))
        for _ in range(1000):
            start_q = np.array(_pose(rng, where))
            goal_q = _nearest_turn(start_q, np.array(_pose(rng, where)))
            start_ee, goal_ee = end_effector(tuple(start_q)), end_effector(tuple(goal_q))
            if np.linalg.norm(goal_ee - start_ee) >= 0.5 * travel:
                return dataclasses.replace(
                    train,
                    scene_id=scene_id,
                    split="query",
                    start=tuple(round(float(v), 6) for v in start_ee),
                    goal=tuple(round(float(v), 6) for v in goal_ee),
                    objects=objects,
                    layout={
                        **train.layout,
                        "start_joints": [round(float(v), 6) for v in start_q],
                        "goal_joints": [round(float(v), 6) for v in goal_q],
                    },
                )
        raise AlgaeError(f"{where}: no start and goal poses to ask in")

    def check_feature(self, scene: Scene, spec: FeatureSpec) -> None:
        check_kind(spec, scene.object_types(), f"feature {spec.name}")

    def state_features(self, scene: Scene, states: np.ndarray, spec: FeatureSpec) -> np.ndarray:
        self.check_feature(scene, spec)
        return kind_values(
            KINDS[spec.kind], scene.public_dict(), states, spec, scene_key=scene.public_json
        )
