"""How long a no-op `dvc repro` takes, and what ruamel.yaml's C parser buys it.

A no-op repro is much YAML parsing: DVC reads params.yaml once per stage and dvc.lock twice.
The script times the project's own params.yaml and dvc.lock parsed the way DVC parses them
(YAML(typ="safe"), which uses the C parser when ruamel.yaml.clib is installed) against
ruamel's pure-Python parser in the same run, then times a no-op `dvc repro`, best of three
(target: at most 2 s; run it after `make pipeline`, so that every stage is up to date).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

from ruamel.yaml import YAML

ROOT = Path(__file__).resolve().parents[1]


def parse_seconds(texts: list[str], pure: bool, rounds: int = 3) -> float:
    """Best-of-rounds time to parse every text once, as DVC's parse_yaml does."""
    best = float("inf")
    for _ in range(rounds):
        start = time.perf_counter()
        for text in texts:
            YAML(typ="safe", pure=pure).load(text)
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    params = (ROOT / "params.yaml").read_text()
    lock = (ROOT / "dvc.lock").read_text()
    stages = len(YAML(typ="safe").load(lock)["stages"])  # params.yaml per stage, the lock twice
    texts = [params] * stages + [lock] * 2
    c_parser = parse_seconds(texts, pure=False)
    python_parser = parse_seconds(texts, pure=True)
    dvc = Path(sys.executable).with_name("dvc")
    # the root pipeline only: the example's (data/examples) runs with `make example`, not here
    status = subprocess.run(
        [str(dvc), "status", "dvc.yaml"], cwd=ROOT, capture_output=True, text=True
    )
    if "up to date" not in status.stdout:  # a repro now would run stages, not time a no-op
        sys.exit("benchmarks/dvc_noop.py: the pipeline is not up to date; run `make pipeline`")
    noop = float("inf")
    for _ in range(3):
        start = time.perf_counter()
        done = subprocess.run([str(dvc), "repro"], cwd=ROOT, capture_output=True, text=True)
        noop = min(noop, time.perf_counter() - start)
    up_to_date = "Data and pipelines are up to date" in done.stdout
    print(
        json.dumps(
            {
                "yaml_parse_s": {"c": round(c_parser, 3), "python": round(python_parser, 3)},
                "yaml_speedup": round(python_parser / c_parser, 1),
                "stages": stages,
                "noop_repro_s": round(noop, 2),
                "noop_was_up_to_date": up_to_date,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
