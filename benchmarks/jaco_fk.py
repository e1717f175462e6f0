"""Batched numpy forward kinematics of the JACO against PyBullet's fastest batched call.

PyBullet's fastest way to get link frames for many configurations is one
resetJointStatesMultiDof plus one getLinkStates per waypoint (../shared/notes/peers.md). Both
sides compute the same 8 frames for the same waypoints; the script checks they agree and
prints waypoints per second and the ratio (target: numpy at least 10x faster).
"""

from __future__ import annotations

import json
import time

import numpy as np
import pybullet

from algae.domains.jaco_kinematics import BASE_POSITION, URDF, forward_kinematics, load_chain


def angles(n: int) -> np.ndarray:
    chain = load_chain()
    low = np.where(np.isfinite(chain.lower), chain.lower, -np.pi)
    high = np.where(np.isfinite(chain.upper), chain.upper, np.pi)
    return np.random.default_rng(0).uniform(low, high, size=(n, len(low)))


def pybullet_frames(q: np.ndarray) -> np.ndarray:
    client = pybullet.connect(pybullet.DIRECT)
    body = pybullet.loadURDF(
        str(URDF), basePosition=BASE_POSITION, useFixedBase=True, physicsClientId=client
    )
    joints, links = list(range(q.shape[1])), list(range(8))
    out = np.empty((len(q), 8, 3))
    for i, row in enumerate(q):
        pybullet.resetJointStatesMultiDof(body, joints, [[v] for v in row], physicsClientId=client)
        states = pybullet.getLinkStates(
            body, links, computeForwardKinematics=True, physicsClientId=client
        )
        out[i] = [s[4] for s in states]
    pybullet.disconnect(client)
    return out


def best_of(repeats: int, function, *args):
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = function(*args)
        times.append(time.perf_counter() - start)
    return min(times), result


def main() -> None:
    q = angles(21 * 2000)  # 2000 trajectories of 21 waypoints
    t_numpy, (positions, _) = best_of(5, forward_kinematics, q)
    t_bullet, reference = best_of(3, pybullet_frames, q)
    error = float(np.abs(positions - reference).max())
    report = {
        "waypoints": len(q),
        "numpy_waypoints_per_s": round(len(q) / t_numpy),
        "pybullet_waypoints_per_s": round(len(q) / t_bullet),
        "speedup": round(t_bullet / t_numpy, 1),
        "max_position_difference_m": error,
    }
    print(json.dumps(report, indent=2))
    if error > 1e-6:
        raise SystemExit("numpy and PyBullet disagree")


if __name__ == "__main__":
    main()
