"""Pipeline time against seeds, scenarios and workers, each configuration a fresh run.

For each configuration it clones this checkout's last commit into a scratch folder, sets the
clone's params.yaml (`seeds`, `workers`, and which domains run), and times `dvc repro` there
from nothing, with this Python's environment (its algae is this checkout's, installed
editable, so algae/ and stages/ must be as committed). The configurations: the 2D group
(GridRobot, Lavaland, Island: 5 scenarios) at 3, 6 and 12 seeds, serial (workers 1) and on 2
workers; and, at 3 seeds, one domain against the group (GridRobot's 2 scenarios against 5).
Ratios are taken within the run (2 workers against serial; n seeds against 3), so they
compare on one machine at one time. Run it from the repository root, inside the venv, while
nothing else runs on the machine:

    python benchmarks/scaling.py [--write]

With --write the table replaces benchmarks/results/scaling.md and the README's scaling table
(between its `scaling:begin` and `scaling:end` markers). Not a test: it takes about twenty
minutes on 2 cores.
"""

from __future__ import annotations

import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import yaml
from scratch_run import ROOT, fresh_repro, write_result

RESULT = ROOT / "benchmarks" / "results" / "scaling.md"
NAV2D = ("GridRobot", "Lavaland", "Island")


@dataclass(frozen=True)
class Config:
    seeds: int
    workers: int
    domains: tuple[str, ...]

    @property
    def scenarios(self) -> int:
        params = yaml.safe_load((ROOT / "params.yaml").read_text())
        return sum(len(params["domains"][d]) for d in self.domains)


def timed_run(clone: Path, config: Config) -> float:
    """Seconds of a fresh `dvc repro` in a new clone with the configuration's params."""

    def configure(params: dict) -> None:
        params["seeds"] = list(range(config.seeds))
        params["workers"] = config.workers
        params["groups"] = {"run": list(config.domains)}
        params["domains"] = {d: params["domains"][d] for d in config.domains}

    what = f"{config.scenarios} scenarios x {config.seeds} seeds, {config.workers} worker(s)"
    return fresh_repro(clone, configure, what)[0]


def table(seconds: dict[Config, float]) -> str:
    base = seconds[Config(3, 1, NAV2D)]
    lines = [
        "| domains (scenarios) | seeds | runs | serial (s) | 2 workers (s) | speedup | serial / "
        "serial at 3 seeds |",
        "|---|---|---|---|---|---|---|",
    ]
    for domains in ((NAV2D[0],), NAV2D):
        for seeds in (3, 6, 12):
            serial, pooled = Config(seeds, 1, domains), Config(seeds, 2, domains)
            if serial not in seconds:
                continue
            a, b = seconds[serial], seconds.get(pooled)
            lines.append(
                f"| {', '.join(domains)} ({serial.scenarios}) | {seeds} | "
                f"{serial.scenarios * seeds} | {a:.0f} | "
                + (f"{b:.0f} | {a / b:.2f}x" if b else "- | -")
                + f" | {a / base:.2f} |"
            )
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> None:
    configs = [Config(seeds, w, NAV2D) for seeds in (3, 6, 12) for w in (1, 2)]
    configs += [Config(3, w, (NAV2D[0],)) for w in (1, 2)]
    with tempfile.TemporaryDirectory() as scratch:
        seconds = {c: timed_run(Path(scratch) / f"run-{i}", c) for i, c in enumerate(configs)}
    cores = os.cpu_count()
    text = (
        "# Pipeline time against seeds, scenarios and workers\n\n"
        f"Written by `benchmarks/scaling.py`: each row a fresh `dvc repro` of the root "
        f"pipeline in a new clone, on this machine ({cores} cores), the report stage "
        "included.\n\n" + table(seconds)
    )
    print(text)
    if "--write" in argv:
        write_result(RESULT, text, "scaling", table(seconds))


if __name__ == "__main__":
    main(sys.argv[1:])
