"""Filling fresh large arrays with and without numpy's transparent huge pages, in one run.

On Linux numpy asks the kernel for huge pages (madvise MADV_HUGEPAGE) for every large array;
the `algae` command turns that off (NUMPY_MADVISE_HUGEPAGE=0, stages/cli.py) because a stage
fills hundreds of fresh trajectory sets of 16 MB and keeps them. This measures, each in a
process of its own started both ways: filling and keeping fresh (1000, 21, 97) float64 arrays
(an arm's set), and sampling the arm's trajectory sets of ten scenes (algae's own code, the
arrays it makes kept as a stage keeps them). It prints milliseconds per array or set and the
ratio (huge pages / none). The target is the sampler's ratio: at least 1 (huge pages no faster
for the work a stage does). Filling alone is shown for contrast: there huge pages can win, as
one fault maps 2 MB; the sampler makes and drops arrays of a few megabytes by the dozen.
Run from the repository root inside the venv:

    python benchmarks/huge_pages.py [--write]

--write saves the numbers to benchmarks/results/huge_pages.json.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULT = ROOT / "benchmarks" / "results" / "huge_pages.json"

#: What each process measures: milliseconds per fresh array filled and per arm set sampled.
PROBE = r"""
import json, sys, time
import numpy as np
from algae.domains import arm
from algae.user.benchmark import load_benchmark
from algae.user.oracle import sample_scenes

kept = []
start = time.perf_counter()
for _ in range(40):
    array = np.empty((1000, 21, 97))
    array[:] = 1.0
    kept.append(array)
fill = (time.perf_counter() - start) / 40 * 1000
scenes = sample_scenes(load_benchmark("scenes/jaco_laptop.yaml"), 0, 9, 1000)
build = arm._trajectory_set.__wrapped__  # the sampler itself, without the kept sets
start = time.perf_counter()
for scene in scenes:
    kept.append(build(scene.to_json()))
sample = (time.perf_counter() - start) / len(scenes) * 1000
print(json.dumps({"fill_ms": fill, "arm_set_ms": sample}))
"""


def measure(huge: bool) -> dict[str, float]:
    env = {**os.environ, "NUMPY_MADVISE_HUGEPAGE": "1" if huge else "0"}
    done = subprocess.run(
        [sys.executable, "-c", PROBE], cwd=ROOT, env=env, capture_output=True, text=True, check=True
    )
    return json.loads(done.stdout)


def main(argv: list[str]) -> None:
    rounds = [(measure(True), measure(False)) for _ in range(3)]
    result = {}
    for name in ("fill_ms", "arm_set_ms"):
        huge = min(r[0][name] for r in rounds)
        none = min(r[1][name] for r in rounds)
        result[name] = {"huge_pages": round(huge, 1), "none": round(none, 1)}
        result[name]["ratio"] = round(huge / none, 2)
        print(f"{name}: huge pages {huge:.1f} ms, none {none:.1f} ms, ratio {huge / none:.2f}")
    if "--write" in argv:
        RESULT.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
