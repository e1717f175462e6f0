"""Write the shipped JACO recording example, examples/jaco_candle/.

Third-party JACO recordings without a licence may not be committed, so this stands in for one,
in their format: twelve demonstrations of a person teleoperating the arm from one start pose to
one goal pose across a table, carrying a cup round a lit candle (keeping about 0.2 m from it,
horizontally), each 41 waypoints of 7 joint angles in radians with a clock that does not tick
evenly, a little encoder noise, and the continuous joints of every other demonstration wound
one turn further; the objects are given in the arm's base frame. The person's choices come from
a preference this script alone holds (the domain's own trajectory sampler, scored by
`distance(goal)` and `xy_proximity(candle, r=0.2)` and drawn Boltzmann-rationally): no file
carries it, and no demonstration is one of the trajectories the learner samples.

Run: python scripts/make_arm_recording_example.py  (deterministic: the same files every time)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from algae.arm_recording import JOINT_COLUMNS
from algae.domains import domain_for
from algae.domains.arm import arm_scene, end_effector
from algae.domains.jaco_kinematics import BASE_POSITION, load_chain
from algae.features.spec import FeatureSpec
from algae.features.values import feature_matrix
from algae.user.demos import sample_demonstrations

OUT = Path(__file__).resolve().parent.parent / "examples" / "jaco_candle"
TASK = "A robot arm carries a cup of coffee from its start pose to its goal pose."
TABLE_TOP = -0.05  # m, in the base frame: the table top 5 cm below the arm's base
OBJECTS = [  # name, top centre in the base frame (m)
    ("candle", [0.5, 0.05, 0.1]),
    ("fruit bowl", [0.75, -0.35, 0.0]),
    ("notebook", [0.3, -0.45, -0.04]),
]
#: joint angles (rad) drawn by the domain's pose sampler: the straight line passes the candle
START = np.array([-0.154, 1.494, -2.878, 3.559, 0.788, 2.552, -3.07])
GOAL = np.array([0.842, 2.571, -0.425, 5.355, 0.676, 1.882, -3.692])
PREFERENCE = [
    (FeatureSpec("distance", "goal"), -1.0),
    (FeatureSpec("xy_proximity", "candle", radius=0.2), -40.0),
]
DEMONSTRATIONS, RECORDED_WAYPOINTS = 12, 41


def domain_objects() -> list[tuple[str, str, tuple[float, ...]]]:
    base = np.asarray(BASE_POSITION)
    table = ("table", "brown", (base[0], base[1], base[2] + TABLE_TOP))
    return [table] + [
        (name.replace(" ", "_"), "gray", tuple(base + np.asarray(xyz))) for name, xyz in OBJECTS
    ]


def main() -> None:
    rng = np.random.default_rng(2024)
    scene = arm_scene(
        ("JACO", "Candle", TASK, "train", "train"),
        START,
        GOAL,
        domain_objects(),
        2000,
        BASE_POSITION[2] + TABLE_TOP,
    )
    domain = domain_for(scene.kind)
    trajectories = domain.trajectory_set(scene)
    specs, weights = zip(*PREFERENCE, strict=True)
    values = feature_matrix(domain, scene, trajectories.states, specs) @ np.array(weights)
    picks = sample_demonstrations(values, DEMONSTRATIONS, 50.0, rng)
    free = ~np.isfinite(load_chain().lower)
    lines = [",".join(("demo_id", "time", *JOINT_COLUMNS))]
    for d, pick in enumerate(picks):
        q = trajectories.states[pick][:, :7]
        # 41 waypoints along the demonstration, at an uneven pace, read by noisy encoders
        pace = np.cumsum(rng.uniform(0.5, 1.5, RECORDED_WAYPOINTS - 1))
        at = np.concatenate([[0.0], pace / pace[-1]])
        fine = np.stack(
            [np.interp(at, np.linspace(0, 1, len(q)), q[:, j]) for j in range(7)], axis=1
        )
        fine[1:-1] += rng.normal(0.0, 0.002, size=(RECORDED_WAYPOINTS - 2, 7))
        if d % 2:
            fine[:, free] += 2 * np.pi
        clock = 0.25 * np.concatenate([[0.0], pace])
        for t, angles in zip(clock, fine, strict=True):
            lines.append(",".join([str(101 + d), f"{t:.3f}", *(f"{v:.5f}" for v in angles)]))
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "demos.csv").write_text("\n".join(lines) + "\n")
    scene_file = {
        "scenario": "Candle",
        "task": TASK,
        "table_top": TABLE_TOP,
        "objects": [{"name": n, "xyz": xyz} for n, xyz in OBJECTS],
    }
    header = (
        "# The table as the recording's scene file gives it: objects in the arm's base frame (m).\n"
    )
    body = yaml.safe_dump(scene_file, sort_keys=False, default_flow_style=None, width=100)
    (OUT / "scene.yaml").write_text(header + body)
    starts = [end_effector(tuple(trajectories.states[p][0, :7])) for p in picks[:1]]
    print(f"wrote {OUT}: {DEMONSTRATIONS} demonstrations; start {starts[0].round(3)}")


if __name__ == "__main__":
    main()
