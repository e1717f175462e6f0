"""A simulated Spot: a legged base with an arm, moving a hand through a room of objects.

The robot is kinematic: a state is the paper's 10 numbers, the body's xyz, the hand's xyz and
the hand's rotation as a unit quaternion (x, y, z, w). A trajectory is 5 states from the start
pose to the goal pose. A scene's set is the straight interpolation (body and hand position
linearly, the hand's rotation by normalized quaternion interpolation) plus smooth random
deformations of it, drawn from a stream seeded by the scene itself, as for the arm; a state
whose hand is out of the arm's reach or below the floor is clipped back into it. The set is a
sample, so the MaxEnt partition function over it is the sampled estimate.

Poses at test time are drawn only within the scene spec's safe zone. Objects may stand on a
table or the floor: an object's position is its top's centre, so changing the plant pot's
height moves its z.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from algae.domains.base import (
    RECORDED,
    Box,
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
from algae.errors import AlgaeError
from algae.features.spec import (
    COORDINATE,
    WRITTEN,
    FeatureSpec,
    check_object_name,
)
from algae.features.vocabulary import AXIS, FeatureKind, check_spec, kind_values, kinds_table

KIND = "mobile"
STATES = 5
STATE_SIZE = 10
BODY, HAND, QUATERNION = slice(0, 3), slice(3, 6), slice(6, 10)
#: Height of the body's centre above the floor, how far the hand reaches from the body in the
#: horizontal plane, and the hand's height range.
BODY_HEIGHT = 0.5
REACH = 0.9
HAND_Z = (0.1, 1.6)

_FROM_BODY = "    offset = states[:, None, 0:3] - targets[None, :, :]  # from the body\n"
_FROM_HAND = "    offset = states[:, None, 3:6] - targets[None, :, :]  # from the hand\n"
_NEAREST = "    d = np.linalg.norm(offset, axis=-1).min(axis=1)\n"
_NEAREST_XY = "    d = np.linalg.norm(offset[:, :, :2], axis=-1).min(axis=1)\n"

#: The robot's per-state vocabulary: its body and its hand against the objects of a type, and
#: the tilt of each of the hand's axes.
KINDS = kinds_table(
    FeatureKind(
        "distance",
        "distance from the robot's body to T (m)",
        "distance from the robot to the {object}",
        _FROM_BODY + _NEAREST + "    return d\n",
    ),
    FeatureKind(
        "robot_xy_distance",
        "distance in the horizontal plane from the robot's body to T",
        "horizontal distance from the robot's body to the {object}",
        _FROM_BODY + _NEAREST_XY + "    return d\n",
    ),
    FeatureKind(
        "hand_distance",
        "distance from the hand to T",
        "distance from the robot's hand to the {object}",
        _FROM_HAND + _NEAREST + "    return d\n",
    ),
    FeatureKind(
        "hand_xy_distance",
        "distance in the horizontal plane from the hand to T",
        "horizontal distance from the robot's hand to the {object}",
        _FROM_HAND + _NEAREST_XY + "    return d\n",
    ),
    FeatureKind(
        "hand_z_distance",
        "vertical distance between the hand and T",
        "height of the robot's hand above or below the {object}",
        _FROM_HAND + "    return np.abs(offset[:, :, 2]).min(axis=1)\n",
    ),
    FeatureKind(
        "hand_height_above",
        "vertical distance of the hand from the point r metres above T",
        "how far the hand is from {r:g} m above the {object}",
        _FROM_HAND + "    return np.abs(offset[:, :, 2] - r).min(axis=1)\n",
        parameter="height",
        span="hand_z_distance",
    ),
    FeatureKind(
        "robot_xy_proximity",
        "closeness of the body in the plane: max(0, r - xy distance)",
        "how close the robot's body comes to the {object}, within {r:g} m",
        _FROM_BODY + _NEAREST_XY + "    return np.maximum(0.0, r - d)\n",
        parameter="radius",
        span="robot_xy_distance",
    ),
    FeatureKind(
        "hand_xy_proximity",
        "closeness of the hand in the plane: max(0, r - xy distance)",
        "how close the hand passes over or beside the {object}, within {r:g} m",
        _FROM_HAND + _NEAREST_XY + "    return np.maximum(0.0, r - d)\n",
        parameter="radius",
        span="hand_xy_distance",
    ),
    FeatureKind(
        "hand_tilt",
        "1 - (one of the hand's axes . world up): 0 while it points straight up",
        "how far the hand's {axis} axis tilts away from pointing straight up",
        "    x, y, z, w = (states[:, 6 + i] for i in range(4))  # the hand's unit quaternion\n"
        "    up = [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)]\n"
        "    return 1.0 - up[axis]\n",
        takes=AXIS,
    ),
)


def describe(spec: FeatureSpec) -> str:
    """A feature in words, as a user or a language model would read it."""
    if spec.kind in WRITTEN:
        return spec.description or spec.name
    if spec.kind == COORDINATE:
        return f"state number {spec.index} of the robot at state {spec.step}"
    return KINDS[spec.kind].describe(spec) if spec.kind in KINDS else spec.name


# --------------------------------------------------------------------------------------------
# Scene specs.


@dataclass(frozen=True)
class MobileObject:
    type: str
    color: str
    position: tuple[float, float, float]  # the top's centre
    region: Box | None  # where an Object shift may move it in the plane
    heights: tuple[float, float] | None  # the range an Object shift may give its top's z


@dataclass(frozen=True)
class MobileScenario:
    """A Spot world read from a scene spec: its objects, the task, how far a path must travel and
    how shifts move things. The spec's hidden preference is the simulated user's
    (algae/user/benchmark.py)."""

    source: str
    domain: str
    scenario: str
    task: str
    objects: tuple[MobileObject, ...]
    safe_zone: Box
    shift_objects: tuple[str, ...]
    min_travel: float

    kind: str = KIND

    def check_feature(self, spec: FeatureSpec, where: str) -> None:
        """Whether `spec` is a feature of this world (a kind of the domain's vocabulary,
        about one of its object types), else an error naming the spec file and `where`."""
        check_kind(spec, {o.type for o in self.objects}, f"{self.source}: {where}")

    def sample_scenes(self, seed: int, n_test: int, set_size: int, draw: SceneDraw) -> list[Scene]:
        """The training scene, then n_test Goal-shift (a new goal pose in the safe zone) and
        n_test Object-shift test scenes (each shift object moved in its region or given a new
        height, the poses kept). Every scene comes from `draw`: the simulated user's draws
        again until the hidden preference matters in it, as for the arm
        (`score_missing_some` below `relevance`; with Spot's one preference: the set's best
        trajectory for the distance to the goal alone)."""
        rng = np.random.default_rng([seed, zlib.crc32(f"{self.domain}/{self.scenario}".encode())])
        placed = {o.type: o.position for o in self.objects}

        def one(scene_id: str, split: str, make: Callable[[], tuple[Any, Any, dict]]) -> Scene:
            return draw(
                lambda: self._scene(scene_id, split, *make(), set_size),
                f"{self.source} ({split} scene)",
                (),
            )

        train = one("train", "train", lambda: (*self._start_goal(rng), placed))
        start = np.array(train.layout["start_pose"])
        goal = np.array(train.layout["goal_pose"])
        scenes = [train]
        for i in range(n_test):
            scenes.append(
                one(f"goal-{i}", "goal", lambda: (start, self._goal_from(rng, start), placed))
            )
        for i in range(n_test):
            scenes.append(one(f"object-{i}", "object", lambda: (start, goal, self._moved(rng))))
        return scenes

    def _start_goal(self, rng: np.random.Generator):
        start = self._pose(rng)
        return start, self._goal_from(rng, start)

    def _pose(self, rng: np.random.Generator) -> np.ndarray:
        return random_pose(rng, self.safe_zone)

    def _goal_from(self, rng: np.random.Generator, start: np.ndarray) -> np.ndarray:
        for _ in range(1000):
            goal = self._pose(rng)
            if np.linalg.norm(goal[:2] - start[:2]) >= self.min_travel:
                return goal
        raise AlgaeError(f"{self.source}: no goal {self.min_travel} m from the start found")

    def _moved(self, rng: np.random.Generator) -> dict:
        placed = {}
        for o in self.objects:
            x, y, z = o.position
            if o.type in self.shift_objects:
                if o.region is not None:
                    (x0, x1), (y0, y1) = o.region
                    x, y = rng.uniform(x0, x1), rng.uniform(y0, y1)
                if o.heights is not None:
                    z = rng.uniform(*o.heights)
            placed[o.type] = (float(x), float(y), float(z))
        return placed

    def _scene(self, scene_id, split, start, goal, placed: dict, set_size: int) -> Scene:
        objects = [(o.type, o.color, placed[o.type]) for o in self.objects]
        return mobile_scene(
            self.domain, self.scenario, self.task, scene_id, split, start, goal, objects, set_size
        )


def mobile_scene(
    domain: str,
    scenario: str,
    task: str,
    scene_id: str,
    split: str,
    start: np.ndarray,
    goal: np.ndarray,
    objects: list[tuple[str, str, tuple[float, ...]]],
    set_size: int,
) -> Scene:
    """A learner-visible Spot scene from its start and goal poses (10 numbers each) and its
    objects (type, colour, top centre): what a sampled benchmark scene and an imported
    recording both become."""
    return Scene(
        kind=KIND,
        domain=domain,
        scenario=scenario,
        scene_id=scene_id,
        split=split,
        task=task,
        start=tuple(round(float(v), 6) for v in start[BODY]),
        goal=tuple(round(float(v), 6) for v in goal[BODY]),
        objects=tuple(
            SceneObject(name, color, tuple(round(float(v), 6) for v in xyz))
            for name, color, xyz in objects
        ),
        layout={
            "start_pose": [round(float(v), 6) for v in start],
            "goal_pose": [round(float(v), 6) for v in goal],
            "states": STATES,
            "trajectories": int(set_size),
        },
    )


def random_pose(rng: np.random.Generator, body_box) -> np.ndarray:
    """A pose (body xyz, hand xyz, hand quaternion): the body uniform within body_box
    ((x0, x1), (y0, y1)) at its standing height, the hand within reach and upright."""
    (x0, x1), (y0, y1) = body_box
    body = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1), BODY_HEIGHT])
    angle, distance = rng.uniform(-np.pi, np.pi), rng.uniform(0.2, REACH)
    hand = body + np.array([distance * np.cos(angle), distance * np.sin(angle), 0.0])
    hand[2] = rng.uniform(0.4, 1.2)
    return np.concatenate([body, hand, _random_upright(rng)])


def _random_upright(rng: np.random.Generator) -> np.ndarray:
    """A hand rotation: any heading, tilted at most ~0.3 rad from upright; (x, y, z, w)."""
    yaw = rng.uniform(-np.pi, np.pi)
    tilt_axis = rng.uniform(-np.pi, np.pi)
    tilt = rng.uniform(0.0, 0.3)
    q_yaw = np.array([0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)])
    axis = np.array([np.cos(tilt_axis), np.sin(tilt_axis), 0.0])
    q_tilt = np.append(axis * np.sin(tilt / 2), np.cos(tilt / 2))
    return _quaternion_product(q_tilt, q_yaw)


def _quaternion_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a * b for quaternions (..., 4) stored as (x, y, z, w)."""
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def parse_scenario(data: dict[str, Any], source: str) -> MobileScenario:
    """Read a mobile-manipulator scene spec (parsed YAML) into a scenario, checking every field."""
    for name in ("domain", "scenario", "task"):
        if not isinstance(data.get(name), str):
            raise AlgaeError(f"{source}: field '{name}' should be a string")
    raw_objects = data.get("objects")
    if not isinstance(raw_objects, dict) or not raw_objects:
        raise AlgaeError(f"{source}: field 'objects' should map object names to their fields")
    objects = []
    for name, props in raw_objects.items():
        where = f"{source}: objects.{name}"
        check_object_name(name, where)
        color = object_color(props, where)
        position = props.get("position")
        if (
            not isinstance(position, list)
            or len(position) != 3
            or not all(isinstance(v, int | float) for v in position)
        ):
            raise AlgaeError(f"{where}.position should be [x, y, z] (the top's centre, m)")
        region = region_box(props["region"], f"{where}.region") if "region" in props else None
        heights = props.get("heights")
        if heights is not None and (
            not isinstance(heights, list)
            or len(heights) != 2
            or not all(isinstance(v, int | float) for v in heights)
            or not 0 <= heights[0] < heights[1]
        ):
            raise AlgaeError(f"{where}.heights should be [lowest, highest] top z with 0 <= lo < hi")
        objects.append(
            MobileObject(
                name,
                color,
                tuple(float(v) for v in position),  # type: ignore[arg-type]
                region,
                tuple(float(v) for v in heights) if heights else None,  # type: ignore[arg-type]
            )
        )
    safe_zone = region_box(data.get("safe_zone"), f"{source}: safe_zone")
    shift = data.get("shift_objects")
    if not isinstance(shift, list) or not shift:
        raise AlgaeError(f"{source}: field 'shift_objects' should list the objects a shift moves")
    for name in shift:
        found = [o for o in objects if o.type == name]
        if not found:
            raise AlgaeError(f"{source}: shift_objects: unknown object '{name}'")
        if found[0].region is None and found[0].heights is None:
            raise AlgaeError(
                f"{source}: objects.{name} changes in a shift, so it needs a 'region' or 'heights'"
            )
    min_travel = positive_field(data, "min_travel", 1.0, source)
    return MobileScenario(
        source=source,
        domain=data["domain"],
        scenario=data["scenario"],
        task=data["task"],
        objects=tuple(objects),
        safe_zone=safe_zone,
        shift_objects=tuple(shift),
        min_travel=min_travel,
    )


def check_kind(spec: FeatureSpec, object_types, where: str) -> None:
    check_spec(KINDS, spec, where, "the robot", tuple(object_types))


# --------------------------------------------------------------------------------------------
# Trajectory sets and features.


def sample_trajectories(
    start: np.ndarray, goal: np.ndarray, count: int, rng: np.random.Generator
) -> np.ndarray:
    """The straight interpolation from start to goal, then `count - 1` smooth deformations
    (1-2 half-sine bumps on the body's path, the hand's offset from the body and the hand's
    rotation), within reach and above the floor. Returns (count, STATES, 10)."""
    t = np.linspace(0.0, 1.0, STATES)[:, None]
    body = start[BODY] + (goal[BODY] - start[BODY]) * t
    offset = (start[HAND] - start[BODY]) + (
        (goal[HAND] - goal[BODY]) - (start[HAND] - start[BODY])
    ) * t
    q_goal = goal[QUATERNION] * (1.0 if start[QUATERNION] @ goal[QUATERNION] >= 0 else -1.0)
    quaternion = start[QUATERNION] + (q_goal - start[QUATERNION]) * t
    line = np.concatenate([body, body + offset, quaternion], axis=-1)
    bent = _bent(body, offset, quaternion, count - 1, rng)
    return _feasible(np.concatenate([line[None], bent]))


def _bent(
    body: np.ndarray, offset: np.ndarray, quaternion: np.ndarray, n: int, rng: np.random.Generator
) -> np.ndarray:
    """n smooth deformations of one path, given as the body's positions, the hand's offsets
    from them and the hand's quaternions (STATES, 3 or 4 each): 1-2 half-sine bumps on each,
    zero at both ends."""
    t = np.linspace(0.0, 1.0, STATES)[:, None]
    waves = rng.integers(1, 3, size=(n, 1, 1))
    bump = np.sin(np.pi * waves * t[None])  # (n, STATES, 1), zero at both ends
    body_path = body[None] + bump * rng.normal(0.0, 0.6, size=(n, 1, 3)) * [1.0, 1.0, 0.0]
    offsets = offset[None] + bump * rng.normal(0.0, 0.25, size=(n, 1, 3))
    turn = bump * rng.normal(0.0, 0.25, size=(n, 1, 3))  # small rotation vectors, rad
    rotated = _quaternion_product(_from_rotation_vector(turn), quaternion[None])
    return np.concatenate([body_path, body_path + offsets, rotated], axis=-1)


def paths_around(demos: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """`count` paths (rounded up to a whole number per demonstration) drawn as the sampler
    draws its own, but bent around each demonstration (demos (n, STATES, 10)) instead of the
    straight interpolation; within reach and above the floor."""
    each = -(-count // len(demos))
    return _feasible(
        np.concatenate(
            [_bent(d[:, BODY], d[:, HAND] - d[:, BODY], d[:, QUATERNION], each, rng) for d in demos]
        )
    )


def _from_rotation_vector(v: np.ndarray) -> np.ndarray:
    angle = np.linalg.norm(v, axis=-1, keepdims=True)
    axis = np.divide(v, angle, out=np.zeros_like(v), where=angle > 0)
    return np.concatenate([axis * np.sin(angle / 2), np.cos(angle / 2)], axis=-1)


def _feasible(states: np.ndarray) -> np.ndarray:
    """Hands pulled back within reach and the height range, quaternions of unit length."""
    out = states.copy()
    offset = out[..., 3:5] - out[..., 0:2]
    length = np.linalg.norm(offset, axis=-1, keepdims=True)
    out[..., 3:5] = out[..., 0:2] + offset * np.minimum(1.0, REACH / np.maximum(length, 1e-12))
    out[..., 5] = np.clip(out[..., 5], *HAND_Z)
    out[..., QUATERNION] /= np.linalg.norm(out[..., QUATERNION], axis=-1, keepdims=True)
    return out


@kept_sets
def _trajectory_set(scene_json: str) -> TrajectorySet:
    scene = Scene.from_json(scene_json)
    layout = scene.layout
    rng = np.random.default_rng(zlib.crc32(scene_json.encode()))
    states = sample_trajectories(
        np.array(layout["start_pose"]),
        np.array(layout["goal_pose"]),
        int(layout["trajectories"]),
        rng,
    )
    if RECORDED in layout:
        demos = np.array(layout[RECORDED])
        return with_recorded(states, paths_around(demos, int(layout["trajectories"]), rng), demos)
    states.setflags(write=False)
    return TrajectorySet(states=states, exact=False)


class MobileDomain:
    """The simulated Spot behind the Domain interface."""

    kind = KIND
    kinds = KINDS

    def query_scene(self, train: Scene, rng: np.random.Generator, scene_id: str) -> Scene:
        """A scene to ask the user for one more demonstration in: new start and goal poses,
        the body within the box its training start and goal span (the floor the learner saw
        it cross), the hand within reach and upright, travelling at least half as far as in
        training; in half of the draws every object also moves within that box and to a
        height between the lowest and the highest of the scene's objects (a room's objects
        stand on floors, shelves and tables: a relation to an object's height can only be told
        from one to another's where they stand at other heights; see `scattered`). Only what
        the learner sees is used."""
        start0, goal0 = np.array(train.layout["start_pose"]), np.array(train.layout["goal_pose"])
        low, high = np.minimum(start0[:2], goal0[:2]), np.maximum(start0[:2], goal0[:2])
        crossed = ((float(low[0]), float(high[0])), (float(low[1]), float(high[1])))
        travel = float(np.linalg.norm(goal0[:2] - start0[:2]))
        placed = train.objects
        if rng.random() < 0.5:
            tops = [o.position[2] for o in placed]
            placed = scattered(placed, rng, crossed, (min(tops), max(tops)))
        for _ in range(1000):
            start, goal = random_pose(rng, crossed), random_pose(rng, crossed)
            if np.linalg.norm(goal[:2] - start[:2]) >= 0.5 * travel:
                objects = [(o.type, o.color, o.position) for o in placed]
                return mobile_scene(
                    train.domain,
                    train.scenario,
                    train.task,
                    scene_id,
                    "query",
                    start,
                    goal,
                    objects,
                    int(train.layout["trajectories"]),
                )
        raise AlgaeError(f"scene {train.domain}/{train.scenario}: no start and goal to ask in")

    def describe(self, spec: FeatureSpec) -> str:
        return describe(spec)

    def state_layout(self, scene: Scene) -> list[str]:
        return [
            *(f"body_{a}" for a in "xyz"),
            *(f"hand_{a}" for a in "xyz"),
            *(f"hand_q{a}" for a in "xyzw"),
        ]

    def trajectory_set(self, scene: Scene) -> TrajectorySet:
        return _trajectory_set(scene.to_json())

    def positions(self, states: np.ndarray) -> np.ndarray:
        """The body's xyz at every state."""
        return states[..., BODY]

    #: what `deformations` bends: the body's x and y, and the hand's offset from the body
    deformed_coordinates = 5

    def deformations(
        self, scene: Scene, base: np.ndarray, coefficients: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Trajectories near `base` (5, 10) for a local optimizer (algae/refine.py):
        coefficients (n, waves, 5) scale 1..waves half-sine bumps, zero at both ends, on the
        body's xy and the hand's offset from the body; hands are pulled back within reach and
        the height range as for the set, so every one is feasible."""
        t = np.linspace(0.0, 1.0, base.shape[0])
        shapes = np.sin(np.pi * np.arange(1, coefficients.shape[1] + 1)[:, None] * t)
        shapes[:, [0, -1]] = 0.0
        bumps = np.einsum("bw,nbc->nwc", shapes, coefficients)
        out = np.repeat(base[None], len(coefficients), axis=0)
        out[..., 0:2] += bumps[..., 0:2]
        out[..., HAND] += bumps[..., 0:3] * [1.0, 1.0, 0.0] + bumps[..., 2:5]
        return _feasible(out), np.ones(len(out), dtype=bool)

    def check_feature(self, scene: Scene, spec: FeatureSpec) -> None:
        check_kind(spec, scene.object_types(), f"feature {spec.name}")

    def state_features(self, scene: Scene, states: np.ndarray, spec: FeatureSpec) -> np.ndarray:
        self.check_feature(scene, spec)
        return kind_values(
            KINDS[spec.kind], scene.public_dict(), states, spec, scene_key=scene.public_json
        )
