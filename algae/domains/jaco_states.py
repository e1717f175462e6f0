"""The JACO arm's 97-number states and its sampled trajectory sets (groundwork for the domain).

State layout per waypoint, as the paper's: [0:7] joint angles; [7:70] the row-major 3x3
rotation matrices of links 1-7; [70:91] the xyz of links 1-7 (so link 7, the end effector's
joint, is at [88:91]); [91:94] the human's xyz; [94:97] the laptop's xyz.
"""

from __future__ import annotations

import numpy as np

from algae.domains.jaco_kinematics import forward_kinematics, load_chain

WAYPOINTS = 21
STATE_SIZE = 97
N_LINKS = 7


def state_vectors(q: np.ndarray, human: np.ndarray, laptop: np.ndarray, frames=None) -> np.ndarray:
    """States (..., 97) for joint angles (..., 7) in a scene with the human and the laptop;
    `frames` passes forward_kinematics(q) when the caller has it already."""
    positions, rotations = frames if frames is not None else forward_kinematics(q)
    batch = q.shape[:-1]
    parts = [
        q,
        rotations[..., :N_LINKS, :, :].reshape(*batch, 9 * N_LINKS),
        positions[..., :N_LINKS, :].reshape(*batch, 3 * N_LINKS),
        np.broadcast_to(np.asarray(human, dtype=float), (*batch, 3)),
        np.broadcast_to(np.asarray(laptop, dtype=float), (*batch, 3)),
    ]
    return np.concatenate(parts, axis=-1)


def kept_state_vectors(
    rounds: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]],
    wanted: int,
    human: np.ndarray,
    laptop: np.ndarray,
) -> np.ndarray:
    """state_vectors of the first `wanted` kept trajectories of several rounds of draws, each
    round (q (count, waypoints, 7), its link_frames positions and rotations, which draws are
    kept (count,)), written straight into one array of its own: the same numbers as
    concatenating each round's kept states, without a copy per step on the way (a set is
    16 MB, and fresh memory is most of what copying it costs)."""
    waypoints = rounds[0][0].shape[1]
    out = np.empty((wanted, waypoints, STATE_SIZE))
    filled = 0
    for q, positions, rotations, kept in rounds:
        rows = np.flatnonzero(kept)[: wanted - filled]
        count, stop = q.shape[0], filled + len(rows)
        target = out[filled:stop]
        target[..., JOINTS] = q[rows]
        frames = rotations[:N_LINKS].reshape(9 * N_LINKS, count, waypoints)
        target[..., ROTATIONS] = frames[:, rows].transpose(1, 2, 0)
        frames = positions[:N_LINKS].reshape(3 * N_LINKS, count, waypoints)
        target[..., POSITIONS] = frames[:, rows].transpose(1, 2, 0)
        target[..., HUMAN] = np.asarray(human, dtype=float)
        target[..., LAPTOP] = np.asarray(laptop, dtype=float)
        filled = stop
        if filled == wanted:
            break
    return out


def sample_joint_trajectories(
    start: np.ndarray,
    goal: np.ndarray,
    count: int,
    rng: np.random.Generator,
    waypoints: int = WAYPOINTS,
    max_bends: int = 3,
    amplitude: float = 0.5,
) -> np.ndarray:
    """The straight line in joint space from start to goal, then `count - 1` smooth random
    deformations of it (`joint_deformations`), clipped to the joint limits. Returns (count,
    waypoints, 7)."""
    chain = load_chain()
    t = np.linspace(0.0, 1.0, waypoints)
    line = start + (goal - start) * t[:, None]
    deformation = joint_deformations(count - 1, len(start), rng, waypoints, max_bends, amplitude)
    out = np.concatenate([line[None], line + deformation], axis=0)
    return np.clip(out, chain.lower, chain.upper)


def joint_deformations(
    n: int,
    joints: int,
    rng: np.random.Generator,
    waypoints: int = WAYPOINTS,
    max_bends: int = 3,
    amplitude: float = 0.5,
) -> np.ndarray:
    """n smooth random deformations of a joint path, (n, waypoints, joints): sums of 1 to
    max_bends half-sine bumps per joint, zero at both ends."""
    t = np.linspace(0.0, 1.0, waypoints)
    bends = rng.integers(1, max_bends + 1, size=n)
    waves = rng.integers(1, 4, size=(n, max_bends))  # 1, 2 or 3 half waves per bump
    scale = rng.normal(0.0, 1.0, size=(n, max_bends, joints)) * (amplitude / bends)[:, None, None]
    scale[np.arange(max_bends)[None, :] >= bends[:, None]] = 0.0  # only `bends` bumps count
    shapes = np.sin(np.pi * waves[..., None] * t)  # (n, bumps, waypoints)
    deformation = np.einsum("nbw,nbj->nwj", shapes, scale)
    deformation[:, [0, -1]] = 0.0  # sin(pi k) is not exactly 0 in floating point
    return deformation


def joint_paths_around(demos: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """`count` paths (rounded up to a whole number per demonstration) drawn as the sampler
    draws its own, but bent around each demonstration's joint path (demos (n, waypoints, 7))
    instead of the straight line, clipped to the joint limits."""
    chain = load_chain()
    n, waypoints, joints = demos.shape
    each = -(-count // n)
    bends = joint_deformations(n * each, joints, rng, waypoints).reshape(n, each, waypoints, joints)
    return np.clip(
        (demos[:, None] + bends).reshape(-1, waypoints, joints), chain.lower, chain.upper
    )


#: Where the state keeps the joint angles, links 1-7's rotations and positions (the layout
#: above), the end effector's (link 7's) position and rotation, and the objects.
JOINTS = slice(0, 7)
ROTATIONS = slice(7, 7 + 9 * N_LINKS)
POSITIONS = slice(ROTATIONS.stop, ROTATIONS.stop + 3 * N_LINKS)
EE_POSITION = slice(88, 91)
EE_ROTATION = slice(61, 70)
HUMAN = slice(91, 94)
LAPTOP = slice(94, 97)
TABLE_TOP_Z = 0.625
