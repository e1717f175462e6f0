"""Forward kinematics of the Kinova JACO2 j2s7s300 in numpy, batched over every waypoint.

The URDF in algae/domains/data is the one source of the kinematic chain; PyBullet loads the
same file as the reference and renderer, and tests/domains/test_jaco_kinematics.py holds the
two to 1e-6. Computing the 97-number states of a few thousand 21-waypoint trajectories is one
chain of batched 4x4 products here, instead of a PyBullet call per waypoint.
"""

from __future__ import annotations

import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

URDF = Path(__file__).parent / "data" / "jaco_j2s7s300.urdf"
#: Where the arm's base stands, on the table of pybullet_data (the authors' PyBullet scene).
BASE_POSITION = (-0.65, 0.0, 0.675)


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's fixed-axis roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (
        np.cos(roll),
        np.sin(roll),
        np.cos(pitch),
        np.sin(pitch),
        np.cos(yaw),
        np.sin(yaw),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


@dataclass(frozen=True)
class Chain:
    """Movable joints in order (each rotating about its z axis), then fixed frames after them."""

    names: tuple[str, ...]
    origins: np.ndarray  # (n_joints, 4, 4): parent link frame -> joint frame at q = 0
    lower: np.ndarray  # (n_movable,), -inf for continuous joints
    upper: np.ndarray
    movable: np.ndarray  # (n_joints,) bool


def _transform(xyz: str, rpy: str) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = rpy_matrix(*(float(v) for v in rpy.split()))
    t[:3, 3] = [float(v) for v in xyz.split()]
    return t


@lru_cache(maxsize=4)
def load_chain(path: Path = URDF) -> Chain:
    """The serial chain of a URDF whose joints follow each other (as the JACO's do)."""
    root = ElementTree.parse(path).getroot()
    names, origins, lower, upper, movable = [], [], [], [], []
    for joint in root.findall("joint"):
        origin = joint.find("origin")
        xyz = origin.get("xyz", "0 0 0") if origin is not None else "0 0 0"
        rpy = origin.get("rpy", "0 0 0") if origin is not None else "0 0 0"
        axis = joint.find("axis")
        if joint.get("type") != "fixed" and (
            axis is None or axis.get("xyz", "").split() != ["0", "0", "1"]
        ):
            raise ValueError(f"{path}: joint {joint.get('name')} must turn about z")
        names.append(joint.get("name", ""))
        origins.append(_transform(xyz, rpy))
        moves = joint.get("type") in ("revolute", "continuous")
        movable.append(moves)
        if moves:
            limit = joint.find("limit")
            if joint.get("type") == "revolute" and limit is not None:
                lower.append(float(limit.get("lower", "-inf")))
                upper.append(float(limit.get("upper", "inf")))
            else:
                lower.append(-np.inf)
                upper.append(np.inf)
    return Chain(
        tuple(names), np.array(origins), np.array(lower), np.array(upper), np.array(movable)
    )


def forward_kinematics(
    q: np.ndarray, chain: Chain | None = None, base_position=BASE_POSITION
) -> tuple[np.ndarray, np.ndarray]:
    """World frames of every joint's child link for joint angles q (..., n_movable).

    Returns positions (..., n_joints, 3) and rotations (..., n_joints, 3, 3); for the JACO,
    links 1-7 and then the end effector (0.16 m beyond joint 7 along link 7's -z).
    """
    q = np.asarray(q, dtype=float)
    batch = q.shape[:-1]
    positions, rotations = link_frames(q, chain, base_position)
    links = positions.shape[0]
    return (
        np.moveaxis(positions, -1, 0).reshape(*batch, links, 3),
        np.moveaxis(rotations, -1, 0).reshape(*batch, links, 3, 3),
    )


def link_frames(
    q: np.ndarray, chain: Chain | None = None, base_position=BASE_POSITION
) -> tuple[np.ndarray, np.ndarray]:
    """forward_kinematics' frames as computed, structure of arrays: positions (n_joints, 3, n)
    and rotations (n_joints, 3, 3, n) for the n = q.size / n_movable configurations in q's
    order, so that a caller who lays them out its own way copies them once.

    Each matrix entry is kept as one vector over the whole batch, so a 3x3 product is 27 long
    vector operations; entries of the fixed joint origins that are exactly 0 are skipped. This
    is several times faster than broadcasting (..., 3, 3) arrays.
    """
    chain = chain or load_chain()
    q = np.asarray(q, dtype=float)
    angles = q.reshape(-1, q.shape[-1]).T  # (n_movable, n): each joint's angles contiguous
    n = angles.shape[1]
    rotation: list[list] = [[1.0 if i == j else 0.0 for j in range(3)] for i in range(3)]
    position: list = [float(v) for v in base_position]
    positions = np.empty((len(chain.origins), 3, n))
    rotations = np.empty((len(chain.origins), 3, 3, n))
    k = 0
    for link, (origin, moves) in enumerate(zip(chain.origins, chain.movable, strict=True)):
        offset = origin[:3, 3]
        position = [
            _sum(position[i], *(rotation[i][j] * offset[j] for j in range(3) if offset[j]))
            for i in range(3)
        ]
        step: list[list] = [[_scalar(v) for v in row] for row in origin[:3, :3]]
        if moves:
            # turning about the joint's own z: R_origin @ Rz(q)
            c, s = np.cos(angles[k]), np.sin(angles[k])
            fixed = origin[:3, :3]
            step = [
                [
                    _sum(_scaled(c, fixed[r, 0]), _scaled(s, fixed[r, 1])),
                    _sum(_scaled(c, fixed[r, 1]), _scaled(s, -fixed[r, 0])),
                    _scalar(fixed[r, 2]),
                ]
                for r in range(3)
            ]
            k += 1
        rotation = [
            [
                _sum(
                    *(
                        rotation[i][m] * step[m][j]
                        for m in range(3)
                        if not _is_zero(rotation[i][m]) and not _is_zero(step[m][j])
                    )
                )
                for j in range(3)
            ]
            for i in range(3)
        ]
        for i in range(3):
            positions[link, i] = position[i]
            for j in range(3):
                rotations[link, i, j] = rotation[i][j]
    return positions, rotations


def _scalar(value: float) -> float:
    return float(value)


def _is_zero(value) -> bool:
    return isinstance(value, float) and value == 0.0


def _scaled(vector: np.ndarray, factor: float):
    """factor * vector, as the scalar 0.0 when factor is exactly 0 (a term to skip)."""
    return 0.0 if factor == 0.0 else vector * factor


def _sum(*terms):
    """The sum of terms (vectors or floats), left to right; 0.0 for none."""
    total = 0.0
    for term in terms:
        total = term if _is_zero(total) else total + term
    return total
