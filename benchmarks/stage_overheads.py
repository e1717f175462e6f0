"""Four costs around the work, each measured both ways in one run: a sandbox job's memory,
a report figure's layout, Table 1's cells, and the count store's small files.

1. A job process of the sandbox (a fork of its server, one per code and batch) either maps
   each large array of its own, as the server does, or takes it from its heap and keeps what
   it frees (`_job_allocation`, the default). Measured on the arm's shapes: feature codes of
   the kinds a model writes, each on eleven (21000, 97) state arrays, run by `_run_job` as the
   server runs them (forked from this process). Target: heap / mapped below 1.
2. A training-scene figure (a row of panels) laid out by fixed margins (`_row_layout`, the
   default) or by matplotlib's tight_layout, drawn and encoded as PNG. Target: fixed /
   tight below 1.
3. Table 1's per-seed means: every cell in one pass (`cells_per_seed`) or one pass over the
   rows per cell (`per_seed`), on an evaluation of ten seeds' shape. Target: below 1.
4. A 1000-number column (a feature's counts over a set) put into and read back from the
   count store (`ArrayStore`) against the same file written by np.save after a makedirs and
   read through numpy's own header parse, as the store did before. Target: below 1.

Run from the repository root inside the venv:

    python benchmarks/stage_overheads.py [--write]

--write saves the numbers to benchmarks/results/stage_overheads.json.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULT = ROOT / "benchmarks" / "results" / "stage_overheads.json"

#: Feature codes over an arm's states (end effector at columns 88:91, a cup's rotation at
#: 61:70), the kinds a model writes: a distance, a height, a tilt, a proximity.
CODES = [
    "import numpy as np\ndef feature(states, scene):\n"
    "    return np.linalg.norm(states[:, 88:91] - np.array([0.3, -0.2, 0.7]), axis=1)\n",
    "import numpy as np\ndef feature(states, scene):\n    return states[:, 90] - 0.625\n",
    "import numpy as np\ndef feature(states, scene):\n"
    "    up = states[:, 61:70].reshape(-1, 3, 3)[:, :, 2]\n"
    "    return 1.0 - np.clip(up[:, 2], -1.0, 1.0)\n",
    "import numpy as np\ndef feature(states, scene):\n"
    "    d = np.linalg.norm(states[:, 88:90] - np.array([0.1, 0.4]), axis=1)\n"
    "    return np.exp(-((d / 0.3) ** 2))\n",
]


def job_seconds(with_heap: bool, rounds: int = 3) -> float:
    """Seconds per job, the best of `rounds` passes over CODES on eleven arm-sized inputs."""
    from algae import _sandbox_child as child

    rng = np.random.default_rng(0)
    inputs = []
    for _ in range(11):
        states = rng.normal(size=(21000, 97))
        states.setflags(write=False)
        inputs.append(states)
    scenes = [{} for _ in inputs]
    refused = child.syscall_filter()
    child._JOB_CPU_SECONDS = 10
    child._fixed_allocation()
    kept = child._job_allocation
    child._job_allocation = kept if with_heap else (lambda: None)
    try:
        best = np.inf
        for _ in range(rounds):
            start = time.perf_counter()
            for code in CODES:
                child._run_job(code, list(range(len(inputs))), scenes, inputs, 10.0, refused)
            best = min(best, (time.perf_counter() - start) / len(CODES))
    finally:
        child._job_allocation = kept
    return float(best)


def figure_seconds(fixed: bool, count: int = 6) -> float:
    """Seconds per training-scene figure of the grid (five panels), drawn and encoded."""
    from algae import figures
    from algae.domains import domain_for
    from algae.user.benchmark import load_benchmark
    from algae.user.oracle import sample_scenes

    train = sample_scenes(load_benchmark(ROOT / "scenes" / "gridrobot_spill.yaml"), 0, 0, 40)[0]
    states = domain_for(train.kind).trajectory_set(train).states
    kept = figures._row_layout
    figures._row_layout = kept if fixed else (lambda figure: figure.tight_layout())
    try:
        start = time.perf_counter()
        for _ in range(count):
            figure = figures.training_scene_figure(
                train, states[1], list(states[:4]), [f"reward 0.{k}" for k in range(4)]
            )
            figures.png_bytes(figure)
        return (time.perf_counter() - start) / count
    finally:
        figures._row_layout = kept


def cells_seconds(one_pass: bool) -> float:
    """Seconds for every Table 1 cell's per-seed means over rows shaped as ten seeds' are."""
    from algae.results import CELL_KEYS, cells_per_seed, per_seed

    rng = np.random.default_rng(1)
    rows = [
        {
            "method": method,
            "iteration": 3 if method == "ALGAE" else -1,
            "domain": "D",
            "scenario": f"S{column}",
            "split": split,
            "seed": seed,
            "normalized_reward": float(rng.uniform()),
        }
        for method in ("ALGAE", "Full-State", "LM-Feature", "LM-Reward", "Random")
        for column in range(19)
        for split in ("goal", "object")
        for seed in range(10)
        for _ in range(5)
    ]
    cells = {tuple(r[k] for k in CELL_KEYS) for r in rows}
    start = time.perf_counter()
    if one_pass:
        cells_per_seed(rows)
    else:
        for cell in cells:
            per_seed(rows, **dict(zip(CELL_KEYS, cell, strict=True)))
    return time.perf_counter() - start


def store_seconds(ours: bool, count: int = 2000) -> tuple[float, float]:
    """Seconds per put and per read of a 1000-number column, in a fresh temporary folder."""
    import tempfile

    from algae.store import ArrayStore

    column = np.random.default_rng(2).normal(size=1000)
    keys = [f"{k:064x}" for k in range(count)]
    with tempfile.TemporaryDirectory() as folder:
        store = ArrayStore(Path(folder))
        start = time.perf_counter()
        for key in keys:
            store.put(key, column) if ours else _saved(Path(folder), key, column)
        put = (time.perf_counter() - start) / count
        start = time.perf_counter()
        for key in keys:
            store.get(key, (1000,)) if ours else _loaded(Path(folder), key)
        return put, (time.perf_counter() - start) / count


def _saved(folder: Path, key: str, column: np.ndarray) -> None:
    """The store's put before: a makedirs, np.save, a rename."""
    path = folder / key[:2] / f"{key}.npy"
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.name}.partial")
    with open(partial, "wb") as out:
        np.save(out, column)
    partial.replace(path)


def _loaded(folder: Path, key: str) -> np.ndarray:
    """The store's get before: numpy's header parse, the numbers read into an array."""
    import os

    path = folder / key[:2] / f"{key}.npy"
    with open(path, "rb") as stored:
        np.lib.format.read_magic(stored)
        shape, _, _ = np.lib.format.read_array_header_1_0(stored)
        array = np.empty(shape)
        stored.readinto(array.data.cast("B"))
    os.utime(path)
    return array


def main() -> None:
    heap, mapped = job_seconds(True), job_seconds(False)
    fixed, tight = figure_seconds(True), figure_seconds(False)
    one, each = cells_seconds(True), cells_seconds(False)
    (put, get), (saved, loaded) = store_seconds(True), store_seconds(False)
    result = {
        "job_ms": {"heap": round(1000 * heap, 1), "mapped": round(1000 * mapped, 1)},
        "job_ratio": round(heap / mapped, 2),
        "figure_ms": {"fixed": round(1000 * fixed, 1), "tight": round(1000 * tight, 1)},
        "figure_ratio": round(fixed / tight, 2),
        "cells_ms": {"one_pass": round(1000 * one, 1), "per_cell": round(1000 * each, 1)},
        "cells_ratio": round(one / each, 3),
        "store_put_us": {"ours": round(1e6 * put), "np_save": round(1e6 * saved)},
        "store_put_ratio": round(put / saved, 2),
        "store_get_us": {"ours": round(1e6 * get), "numpy_header": round(1e6 * loaded)},
        "store_get_ratio": round(get / loaded, 2),
    }
    print(json.dumps(result, indent=1))
    if "--write" in sys.argv[1:]:
        RESULT.write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
