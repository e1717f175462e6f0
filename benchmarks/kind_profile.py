"""A parameter profile over one trajectory set: a kind's part before r kept, against its whole
code run for every r.

The candidate search fits a kind's parameter by asking for its values at 16 grid values of r
and a bounded search between them, on the same sets (algae/features/candidates.py). Over a
lasting set, kind_values keeps what the kind's code computes before it reads r (offsets and
distances) and runs the rest per r (algae/features/vocabulary.py). This script times both
ways on JACO and Spot training scenes' sets, for every parametric kind and object, checks the
values are bit for bit the same, and prints the ratio (target: the kept part at least 2x
faster over a 16-value profile). `--write` replaces results/kind_profile.json.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from algae.domains import domain_for
from algae.features import vocabulary
from algae.features.spec import FeatureSpec
from algae.user.benchmark import load_benchmark
from algae.user.oracle import sample_scenes

ROOT = Path(__file__).resolve().parents[1]
SCENES = ("jaco_vase.yaml", "spot_get_watering_can.yaml")
RADII = tuple(0.05 + 0.06 * i for i in range(16))


def profile_seconds(scene, states, kept: bool) -> tuple[float, list[np.ndarray]]:
    """Seconds for every parametric kind and object at every radius, and the values."""
    domain = domain_for(scene.kind)
    vocabulary._BEFORE_R.clear()
    values, start = [], time.perf_counter()
    for kind in domain.kinds.values():
        if kind.parameter is None:
            continue
        for name in scene.object_types():
            for r in RADII:
                spec = FeatureSpec(kind.name, name, radius=r)
                key = scene.public_json if kept else None
                values.append(vocabulary.kind_values(kind, scene.public_dict(), states, spec, key))
    return time.perf_counter() - start, values


def main() -> None:
    report = {}
    for spec_file in SCENES:
        scene = sample_scenes(load_benchmark(ROOT / "scenes" / spec_file), 0, 0)[0]
        states = domain_for(scene.kind).trajectory_set(scene).states
        whole = min(profile_seconds(scene, states, kept=False)[0] for _ in range(3))
        part, kept_values = min(
            (profile_seconds(scene, states, kept=True) for _ in range(3)), key=lambda t: t[0]
        )
        _, whole_values = profile_seconds(scene, states, kept=False)
        same = all(np.array_equal(a, b) for a, b in zip(kept_values, whole_values, strict=True))
        report[spec_file] = {
            "states": int(np.prod(states.shape[:-1])),
            "whole_code_s": round(whole, 4),
            "kept_part_s": round(part, 4),
            "ratio": round(whole / part, 2),
            "bit_identical": same,
        }
    text = json.dumps(report, indent=2)
    print(text)
    if "--write" in sys.argv[1:]:
        (ROOT / "benchmarks" / "results" / "kind_profile.json").write_text(text + "\n")


if __name__ == "__main__":
    main()
