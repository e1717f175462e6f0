"""The JACO scene in PyBullet: the arm on pybullet_data's table, a laptop and a person.

PyBullet is the reference for the numpy kinematics (tests/domains/test_jaco_kinematics.py) and
the renderer of the arm's pictures; learning never needs it. Everything runs in DIRECT mode
(no screen) with the TinyRenderer, so it works on a headless machine.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from algae.domains.base import Scene
from algae.domains.jaco_kinematics import BASE_POSITION, URDF

#: The laptop as a closed box (half extents, m) and the person as an upright capsule.
LAPTOP_HALF_EXTENTS = (0.17, 0.12, 0.01)
PERSON_RADIUS, PERSON_HEIGHT = 0.15, 0.5


@dataclass(frozen=True)
class World:
    client: int
    arm: int
    bodies: dict[str, int]  # object type -> body id (table, laptop, human)


@contextmanager
def jaco_world(scene: Scene) -> Iterator[World]:
    """The scene's world in a private DIRECT client, disconnected on exit."""
    import pybullet
    import pybullet_data

    client = pybullet.connect(pybullet.DIRECT)
    try:
        pybullet.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=client)
        arm = pybullet.loadURDF(
            str(URDF), basePosition=BASE_POSITION, useFixedBase=True, physicsClientId=client
        )
        bodies = {"table": pybullet.loadURDF("table/table.urdf", [0, 0, 0], physicsClientId=client)}
        present = set(scene.object_types())  # a recording may have neither
        if "laptop" in present:
            (laptop,) = scene.positions_of("laptop")
            bodies["laptop"] = _static_body(
                client,
                pybullet.GEOM_BOX,
                {"halfExtents": LAPTOP_HALF_EXTENTS},
                laptop + np.array([0.0, 0.0, LAPTOP_HALF_EXTENTS[2]]),
                (0.5, 0.5, 0.5, 1.0),
            )
        if "human" in present:
            (human,) = scene.positions_of("human")
            bodies["human"] = _static_body(
                client,
                pybullet.GEOM_CAPSULE,
                {"radius": PERSON_RADIUS, "height": PERSON_HEIGHT},
                human,
                (0.82, 0.71, 0.55, 1.0),
            )
        yield World(client, arm, bodies)
    finally:
        pybullet.disconnect(client)


def _static_body(client: int, shape: int, size: dict, position, rgba) -> int:
    import pybullet

    visual_size = {("length" if k == "height" else k): v for k, v in size.items()}
    return pybullet.createMultiBody(
        baseMass=0,
        baseCollisionShapeIndex=pybullet.createCollisionShape(
            shape, physicsClientId=client, **size
        ),
        baseVisualShapeIndex=pybullet.createVisualShape(
            shape, rgbaColor=rgba, physicsClientId=client, **visual_size
        ),
        basePosition=[float(v) for v in position],
        physicsClientId=client,
    )


def set_pose(world: World, q: Sequence[float] | np.ndarray) -> None:
    import pybullet

    for joint, angle in enumerate(q):
        pybullet.resetJointState(world.arm, joint, float(angle), physicsClientId=world.client)


def link_positions(world: World) -> np.ndarray:
    """World xyz of links 1-7 as PyBullet computes them, (7, 3)."""
    import pybullet

    states = pybullet.getLinkStates(
        world.arm, list(range(7)), computeForwardKinematics=True, physicsClientId=world.client
    )
    return np.array([s[4] for s in states])


def render(world: World, width: int = 320, height: int = 240) -> np.ndarray:
    """An RGB frame (height, width, 3) of the table from the front left, by TinyRenderer."""
    import pybullet

    view = pybullet.computeViewMatrix(
        cameraEyePosition=[0.7, -1.0, 1.45],
        cameraTargetPosition=[-0.4, 0.15, 0.85],
        cameraUpVector=[0, 0, 1],
    )
    projection = pybullet.computeProjectionMatrixFOV(
        fov=50, aspect=width / height, nearVal=0.05, farVal=5.0
    )
    _, _, rgba, _, _ = pybullet.getCameraImage(
        width,
        height,
        view,
        projection,
        renderer=pybullet.ER_TINY_RENDERER,
        physicsClientId=world.client,
    )
    return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[..., :3]


def render_poses(
    scene: Scene, poses: Sequence[Sequence[float] | np.ndarray], **size
) -> list[np.ndarray]:
    """One frame per pose of the arm in the scene."""
    frames = []
    with jaco_world(scene) as world:
        for q in poses:
            set_pose(world, q)
            frames.append(render(world, **size))
    return frames
