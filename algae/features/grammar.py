"""The offline backend's candidate features: a typed grammar of (relation x object type).

Candidates come from the learner-visible scene alone (the object types present), never from
the hidden reward. Each candidate also has source code implementing it as a
`feature(states, scene)` function, so the offline backend's features take the same path
through parsing, the static checks and the sandbox as a language model's.
"""

from __future__ import annotations

from algae.domains.base import Scene
from algae.features.spec import FeatureSpec

GRID_RADII = (1.5, 2.5)
#: The arm's proximity radii (m): a doubling ladder from a hand's width to an arm's reach.
ARM_RADII = (0.1, 0.2, 0.4)
ARM_RELATIONS = ("distance", "xy_distance", "z_distance")
ARM_AXES = ("x", "y", "z")
#: Spot's radii (m) around an object in the plane, and heights above an object for the hand.
MOBILE_RADII = (0.25, 0.5, 1.0)
MOBILE_HEIGHTS = (0.15, 0.3, 0.6)
MOBILE_RELATIONS = ("robot_xy_distance", "hand_distance", "hand_xy_distance", "hand_z_distance")


def candidates(scene: Scene) -> list[FeatureSpec]:
    """Every vocabulary feature of the scene's domain over its object types, in a fixed order."""
    if scene.kind == "arm":
        return arm_candidates(scene)
    if scene.kind == "mobile":
        return mobile_candidates(scene)
    return grid_candidates(scene)


def candidate_code(scene: Scene, spec: FeatureSpec, description: str) -> str | None:
    """Source of `feature(states, scene)` for a candidate of the scene's grammar (or the task's
    own distance to the goal); None for anything else."""
    if spec not in [*candidates(scene), FeatureSpec("distance", "goal")]:
        return None
    header = f'import numpy as np\n\n\ndef feature(states, scene):\n    """{description}."""\n'
    if scene.kind == "arm":
        return header + _arm_body(spec)
    if scene.kind == "mobile":
        return header + _mobile_body(spec)
    return header + _grid_body(spec)


def grid_candidates(scene: Scene) -> list[FeatureSpec]:
    out: list[FeatureSpec] = []
    for object_type in scene.object_types():
        count = sum(o.type == object_type for o in scene.objects)
        out.append(FeatureSpec("distance", object_type))
        if count > 1:
            out.append(FeatureSpec("nearest_distance", object_type))
        out += [FeatureSpec("proximity", object_type, r) for r in GRID_RADII]
        out.append(FeatureSpec("on", object_type))
    return out


def arm_candidates(scene: Scene) -> list[FeatureSpec]:
    """Relations of the cup to every object, at a few radii, and its tilt per axis; the table
    is a plane, so only the height above it counts (its centre point means nothing)."""
    out: list[FeatureSpec] = []
    for object_type in scene.object_types():
        if object_type == "table":
            out.append(FeatureSpec("z_distance", object_type))
            continue
        out += [FeatureSpec(relation, object_type) for relation in ARM_RELATIONS]
        out += [FeatureSpec("proximity", object_type, r) for r in ARM_RADII]
        out += [FeatureSpec("xy_proximity", object_type, r) for r in ARM_RADII]
    return out + [FeatureSpec("tilt", axis) for axis in ARM_AXES]


def mobile_candidates(scene: Scene) -> list[FeatureSpec]:
    """Relations of the robot's body and hand to every object, at a few radii and heights
    above it, and the hand's tilt."""
    out: list[FeatureSpec] = []
    for object_type in scene.object_types():
        out += [FeatureSpec(relation, object_type) for relation in MOBILE_RELATIONS]
        out += [FeatureSpec("hand_height_above", object_type, h) for h in MOBILE_HEIGHTS]
        out += [FeatureSpec("robot_xy_proximity", object_type, r) for r in MOBILE_RADII]
        out += [FeatureSpec("hand_xy_proximity", object_type, r) for r in MOBILE_RADII]
    return [*out, FeatureSpec("hand_tilt", "z")]


_TARGETS = """    targets = np.array(
        [o["position"] for o in scene["objects"] if o["type"] == {object!r}], dtype=float
    )
"""
_GOAL = """    targets = np.array([scene["goal"]], dtype=float)
"""


def _targets(spec: FeatureSpec) -> str:
    return _GOAL if spec.object == "goal" else _TARGETS.format(object=spec.object)


_GRID_RESULT = {
    "distance": "    return d.mean(axis=1)\n",
    "nearest_distance": "    return d.min(axis=1)\n",
    "proximity": "    return np.maximum(0.0, {radius!r} - d.min(axis=1))\n",
    "on": "    return (d.min(axis=1) < 0.5).astype(float)\n",
}


def _grid_body(spec: FeatureSpec) -> str:
    distances = "    d = np.linalg.norm(states[:, None, :] - targets[None, :, :], axis=-1)\n"
    return _targets(spec) + distances + _GRID_RESULT[spec.kind].format(radius=spec.radius)


_ARM_DISTANCE = {
    "distance": "    d = np.linalg.norm(offset, axis=-1).min(axis=1)\n",
    "proximity": "    d = np.linalg.norm(offset, axis=-1).min(axis=1)\n",
    "xy_distance": "    d = np.linalg.norm(offset[:, :, :2], axis=-1).min(axis=1)\n",
    "xy_proximity": "    d = np.linalg.norm(offset[:, :, :2], axis=-1).min(axis=1)\n",
    "z_distance": "    d = np.abs(offset[:, :, 2]).min(axis=1)\n",
}


def _arm_body(spec: FeatureSpec) -> str:
    if spec.kind == "tilt":
        column = ARM_AXES.index(spec.object)
        return (
            "    rotation = states[:, 61:70].reshape(-1, 3, 3)  # the end effector's, row-major\n"
            f"    return 1.0 - rotation[:, 2, {column}]\n"
        )
    body = (
        _targets(spec)
        + "    offset = states[:, None, 88:91] - targets[None, :, :]  # from the end effector\n"
        + _ARM_DISTANCE[spec.kind]
    )
    if spec.radius is not None:
        return body + f"    return np.maximum(0.0, {spec.radius!r} - d)\n"
    return body + "    return d\n"


_MOBILE_DISTANCE = {
    "distance": "    d = np.linalg.norm(offset, axis=-1).min(axis=1)\n",
    "robot_xy_distance": "    d = np.linalg.norm(offset[:, :, :2], axis=-1).min(axis=1)\n",
    "robot_xy_proximity": "    d = np.linalg.norm(offset[:, :, :2], axis=-1).min(axis=1)\n",
    "hand_distance": "    d = np.linalg.norm(offset, axis=-1).min(axis=1)\n",
    "hand_xy_distance": "    d = np.linalg.norm(offset[:, :, :2], axis=-1).min(axis=1)\n",
    "hand_xy_proximity": "    d = np.linalg.norm(offset[:, :, :2], axis=-1).min(axis=1)\n",
    "hand_z_distance": "    d = np.abs(offset[:, :, 2]).min(axis=1)\n",
}


def _mobile_body(spec: FeatureSpec) -> str:
    if spec.kind == "hand_tilt":
        return (
            "    x, y = states[:, 6], states[:, 7]  # the hand quaternion [6:10] is (x, y, z, w)\n"
            "    return 2.0 * (x * x + y * y)\n"
        )
    robot = spec.kind in ("distance", "robot_xy_distance", "robot_xy_proximity")
    part = (
        "0:3] - targets[None, :, :]  # from the body"
        if robot
        else ("3:6] - targets[None, :, :]  # from the hand")
    )
    body = _targets(spec) + f"    offset = states[:, None, {part}\n"
    if spec.kind == "hand_height_above":
        return body + f"    return np.abs(offset[:, :, 2] - {spec.radius!r}).min(axis=1)\n"
    body += _MOBILE_DISTANCE[spec.kind]
    if spec.kind.endswith("proximity"):
        return body + f"    return np.maximum(0.0, {spec.radius!r} - d)\n"
    return body + "    return d\n"
