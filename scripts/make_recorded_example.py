"""Write the shipped recorded-demonstration example, examples/spot_kitchen/.

We have no recording of a real Spot, so the example stands in for one: a kitchen scene as a
perception pipeline would describe it (captioned names, top centres) and three demonstrations
in which a person walks the robot from its start, past the watering can (stopping beside it,
about 0.3 m away, as if to pick it up) to its goal, each a little differently, with sensor
noise (1 cm on positions, a little on the hand's rotation). Like a real recording, no
demonstration is one of the trajectories the learner samples, and no file carries a reward.

Run: python scripts/make_recorded_example.py  (deterministic: the same files every time)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from algae.domains.mobile import STATES
from algae.spot_recording import TRAJECTORY_COLUMNS

OUT = Path(__file__).resolve().parent.parent / "examples" / "spot_kitchen"
TASK = "A legged robot with an arm walks through a kitchen from its start pose to its goal pose."
OBJECTS = [  # name as captioned, top centre (m)
    ("watering can", [0.35, 0.95, 0.31]),
    ("plant pot", [-1.3, -0.9, 0.42]),
    ("apple", [1.2, -1.0, 0.79]),
    ("towel", [1.45, -0.7, 0.77]),
    ("textbook", [-0.2, -1.2, 0.8]),
]
START = np.array([-1.6, 0.1, 0.5, -1.1, 0.2, 0.8, 0.0, 0.0, 0.0, 1.0])
GOAL = np.array([1.7, 0.2, 0.5, 2.1, 0.5, 0.9, 0.0, 0.0, 0.7071068, 0.7071068])
CAN = np.array(OBJECTS[0][1][:2])
BESIDE_CAN = 0.3  # m, where the person stops the robot by the can


def demonstration(rng: np.random.Generator) -> np.ndarray:
    """Start, two steps to beside the can, two on to the goal; the hand carried along."""
    stop = CAN + BESIDE_CAN * np.array([0.0, -1.0]) + rng.normal(0.0, 0.05, size=2)
    body = np.array(
        [
            START[:2],
            (START[:2] + stop) / 2 + rng.normal(0.0, 0.08, size=2),
            stop,
            (stop + GOAL[:2]) / 2 + rng.normal(0.0, 0.08, size=2),
            GOAL[:2],
        ]
    )
    t = np.linspace(0.0, 1.0, STATES)[:, None]
    offset = (START[3:5] - START[:2]) + ((GOAL[3:5] - GOAL[:2]) - (START[3:5] - START[:2])) * t
    hand_z = START[5] + (GOAL[5] - START[5]) * t
    quaternion = START[6:] + (GOAL[6:] - START[6:]) * t
    states = np.concatenate(
        [body, np.full((STATES, 1), START[2]), body + offset, hand_z, quaternion], axis=1
    )
    states[:, :6] += rng.normal(0.0, 0.01, size=(STATES, 6))
    states[:, 6:] += rng.normal(0.0, 0.005, size=(STATES, 4))
    states[:, 6:] /= np.linalg.norm(states[:, 6:], axis=1, keepdims=True)
    return states


def main() -> None:
    rng = np.random.default_rng(2024)
    demos = [demonstration(rng) for _ in range(3)]
    OUT.mkdir(parents=True, exist_ok=True)
    lines = [",".join(("time_s", *TRAJECTORY_COLUMNS))]
    for d, demo in enumerate(demos):
        for t, state in enumerate(demo):
            lines.append(
                ",".join([f"{2.5 * t:.1f}", str(d + 1), str(t), *(f"{v:.4f}" for v in state)])
            )
    (OUT / "demos.csv").write_text("\n".join(lines) + "\n")
    scene_file = {
        "scenario": "Kitchen",
        "task": TASK,
        "objects": [{"name": n, "xyz": xyz} for n, xyz in OBJECTS],
    }
    header = "# The kitchen as a perception pipeline described it: names, top centres (m).\n"
    body = yaml.safe_dump(scene_file, sort_keys=False, default_flow_style=None, width=100)
    (OUT / "scene.yaml").write_text(header + body)


if __name__ == "__main__":
    main()
