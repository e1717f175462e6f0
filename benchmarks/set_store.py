"""Sampling an arm's trajectory set against reading it back from the set store, in one run.

Every stage of the loop reads the training and query scenes' sets again, each in a process of
its own; the first to sample one keeps it in the `sandbox.cache` folder (algae/domains/base.py,
`keep_sets_in`) and the others read it there. This samples the training sets of ten JACO
scenes, stores them, then reads them as a later stage would (nothing kept in memory), checks
that every number is the same, and prints milliseconds per set both ways and the ratio
(sampling / reading; the target is at least 5). Run from the repository root inside the venv:

    python benchmarks/set_store.py [--write]

--write saves the numbers to benchmarks/results/set_store.json.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("NUMPY_MADVISE_HUGEPAGE", "0")  # as the algae command has it (stages/cli.py)

import numpy as np

from algae.domains import arm, base
from algae.store import ArrayStore
from algae.user.benchmark import load_benchmark
from algae.user.oracle import sample_scenes

ROOT = Path(__file__).resolve().parents[1]
RESULT = ROOT / "benchmarks" / "results" / "set_store.json"


def main(argv: list[str]) -> None:
    benchmark = load_benchmark(ROOT / "scenes" / "jaco_laptop.yaml")
    scenes = [sample_scenes(benchmark, seed, 1, 1000)[0] for seed in range(100, 110)]
    sample = arm._trajectory_set.__wrapped__  # the sampler with its store, no memory kept
    with tempfile.TemporaryDirectory() as folder:
        base.keep_sets_in(ArrayStore(Path(folder)))
        try:
            start = time.perf_counter()
            made = [sample(scene.to_json()) for scene in scenes]
            sampled = (time.perf_counter() - start) / len(scenes) * 1000
            start = time.perf_counter()
            read = [sample(scene.to_json()) for scene in scenes]
            reading = (time.perf_counter() - start) / len(scenes) * 1000
        finally:
            base.keep_sets_in(None)
    same = all(np.array_equal(a.states, b.states) for a, b in zip(made, read, strict=True))
    result = {
        "sampled_ms": round(sampled, 1),
        "read_ms": round(reading, 1),
        "ratio": round(sampled / reading, 1),
        "identical": same,
    }
    print(json.dumps(result))
    if not same:
        raise SystemExit("a set read back differs from the one sampled")
    if "--write" in argv:
        RESULT.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
