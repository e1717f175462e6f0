"""Write examples/jaco_people/: JACO recordings of simulated people who move as people do.

Three preferences, one scene each (objects in the arm's base frame, as a recording's authors
give them): keep the cup from passing over a laptop, keep it low over the table, keep it away
from a person. For each, three sessions of three demonstrations (the loop runs on each session
alone, as three seeds), written by algae/user/arm_motions.py: hand paths through via points
the person chooses by a cost of their own, minimum-jerk timing, pauses, an uneven clock,
encoder noise, and in every session one demonstration in another arm configuration and one
with its continuous joints wound a turn further. Nothing here uses the learner's sampler or its
feature vocabulary; `intended.yaml` says, in the learner's words, which features would mean
the loop found each preference, and only the example's check stage reads it.

Run: python scripts/make_people_recordings.py  (deterministic: the same files every time)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from algae.arm_recording import JOINT_COLUMNS
from algae.domains.jaco_kinematics import BASE_POSITION, forward_kinematics, load_chain
from algae.user.arm_motions import (
    HAND,
    PersonPreference,
    Workspace,
    clear_of,
    keep_away,
    keep_horizontally_clear,
    keep_low,
    other_configuration,
    pose_for,
    teleoperated,
)

OUT = Path(__file__).resolve().parent.parent / "examples" / "jaco_people"
BASE = np.asarray(BASE_POSITION)
TABLE_TOP = -0.05  # m in the base frame
#: a pose of the domain's sampler, whose hand frame every person holds the cup in
HOLD_FROM = np.array([-0.154, 1.494, -2.878, 3.559, 0.788, 2.552, -3.07])
SESSIONS, PER_SESSION = 3, 3
#: where a person steers the hand, base frame (m): in front of the arm, above the table
WORKSPACE = Workspace(
    BASE + np.array([0.1, -0.65, TABLE_TOP + 0.07]),
    BASE + np.array([0.9, 0.65, 0.5]),
    floor=BASE[2] + TABLE_TOP + 0.03,  # no link within 3 cm of the table top
)

SCENES = {
    "Laptop": {
        "task": "A robot arm carries a cup of coffee across a desk.",
        "start": [0.55, -0.42, 0.22],
        "goal": [0.45, 0.42, 0.22],
        "objects": [
            ("laptop", [0.5, 0.0, -0.03]),
            ("mug", [0.82, -0.32, 0.02]),
            ("book", [0.22, 0.36, -0.03]),
        ],
        "said": "keep the cup from passing over the laptop",
        "found_by": [("xy_proximity", "laptop", -1), ("xy_distance", "laptop", 1)],
    },
    "Table": {
        "task": "A robot arm carries a cup of coffee from one side of the table to the other.",
        "start": [0.5, -0.42, 0.3],
        "goal": [0.5, 0.42, 0.3],
        "objects": [("fruit bowl", [0.78, 0.1, 0.02]), ("plant", [0.28, -0.12, 0.12])],
        "said": "keep the cup low over the table",
        "found_by": [("z_distance", "table", -1), ("height_above", "table", -1)],
    },
    "Person": {
        "task": "A robot arm carries a cup of coffee past a person sitting at the table.",
        "start": [0.4, -0.45, 0.22],
        "goal": [0.45, 0.45, 0.25],
        "objects": [("person", [0.72, 0.05, 0.3]), ("vase", [0.3, 0.05, 0.08])],
        "said": "keep the cup away from the person",
        "found_by": [
            ("distance", "person", 1),
            ("proximity", "person", -1),
            ("xy_distance", "person", 1),
            ("xy_proximity", "person", -1),
        ],
    },
}


def preference(name: str, spec: dict) -> PersonPreference:
    """The person's own cost, in the world frame (what no file carries)."""
    objects = {n: BASE + np.asarray(xyz) for n, xyz in spec["objects"]}
    if name == "Laptop":
        return PersonPreference(spec["said"], keep_horizontally_clear(objects["laptop"], 0.3))
    if name == "Table":
        return PersonPreference(spec["said"], keep_low(BASE[2] + TABLE_TOP))
    return PersonPreference(spec["said"], keep_away(objects["person"], 0.45))


def recording_lines(rng: np.random.Generator, start_q, goal, pref, first_id: int) -> list[str]:
    free = ~np.isfinite(load_chain().lower)
    lines = []
    flipped = other_configuration(start_q, rng, floor=WORKSPACE.floor)
    for d in range(PER_SESSION):
        motion = teleoperated(flipped if d == 1 else start_q, goal, pref, WORKSPACE, rng)
        q = motion.q.copy()
        if d == 2:
            q[:, free] += 2 * np.pi
        for t, angles in zip(motion.time, q, strict=True):
            lines.append(",".join([str(first_id + d), f"{t:.3f}", *(f"{v:.5f}" for v in angles)]))
    return lines


def main() -> None:
    rng = np.random.default_rng(31)
    _, held = (f[0, HAND] for f in forward_kinematics(HOLD_FROM[None]))
    intended = {}
    for name, spec in SCENES.items():
        start_q, off = pose_for(BASE + np.asarray(spec["start"]), held, HOLD_FROM, stay=0.0)
        assert off < 1e-3, f"{name}: start out of reach ({off:.3f} m)"
        assert clear_of(start_q, WORKSPACE.floor), f"{name}: the start pose touches the table"
        goal = BASE + np.asarray(spec["goal"])
        folder = OUT / name.lower()
        folder.mkdir(parents=True, exist_ok=True)
        pref = preference(name, spec)
        for session in range(SESSIONS):
            lines = [",".join(("demo_id", "time", *JOINT_COLUMNS))]
            lines += recording_lines(rng, start_q, goal, pref, 100 * (session + 1))
            (folder / f"session-{session}.csv").write_text("\n".join(lines) + "\n")
        scene_file = {
            "scenario": name,
            "task": spec["task"],
            "table_top": TABLE_TOP,
            "objects": [{"name": n, "xyz": xyz} for n, xyz in spec["objects"]],
        }
        header = "# The scene as the recording gives it: objects in the arm's base frame (m).\n"
        body = yaml.safe_dump(scene_file, sort_keys=False, default_flow_style=None, width=100)
        (folder / "scene.yaml").write_text(header + body)
        intended[name] = {
            "said": spec["said"],
            "found_by": [
                {"kind": k, "object": o.replace(" ", "_"), "sign": s}
                for k, o, s in spec["found_by"]
            ],
        }
        print(f"wrote {folder}: {SESSIONS} sessions of {PER_SESSION} demonstrations")
    header = (
        "# What each simulated person wanted, in the learner's words: the loop found it when one\n"
        "# of these features enters its reward with this sign. Read only by the check stage.\n"
    )
    (OUT / "intended.yaml").write_text(header + yaml.safe_dump(intended, sort_keys=False))


if __name__ == "__main__":
    main()
