"""Where a fresh pipeline run spends its time, stage by stage (#19's profile).

It clones this checkout's last commit into a scratch folder and runs every stage's command of
the DVC graph there, in DVC's own order, timing each, as a fresh `dvc repro` would run them
(without DVC's bookkeeping between stages, which `dvc_noop.py` measures). It prints, and with
--write saves to benchmarks/results/stage_profile.md, the time per stage kind (fit-irl,
evaluate, ...), per group of domains and the slowest single stages. Run from the repository
root inside the venv, while nothing else runs on the machine:

    python benchmarks/stage_profile.py [--workdir DIR] [--write]

Not a test: it takes as long as a fresh pipeline run (about 11 minutes on 2 cores).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

from scratch_run import ROOT, workdir

RESULT = ROOT / "benchmarks" / "results" / "stage_profile.md"


def ordered_stages(clone: Path) -> list[tuple[str, str, Path]]:
    """(name, command, working folder) of every stage, dependencies first (DVC's order)."""
    from dvc.repo import Repo

    with Repo(str(clone)) as repo:
        graph = repo.index.graph
        import networkx as nx

        order = list(reversed(list(nx.topological_sort(graph))))
        out = []
        for stage in order:
            if not getattr(stage, "cmd", None):
                continue
            cmd = stage.cmd if isinstance(stage.cmd, str) else " && ".join(stage.cmd)
            where = Path(stage.path).resolve().relative_to(clone.resolve())
            name = stage.name if where == Path("dvc.yaml") else f"{where}:{stage.name}"
            out.append((name, cmd, Path(stage.wdir)))
        return out


def main(argv: list[str]) -> None:
    keep = workdir(argv)
    with tempfile.TemporaryDirectory() as scratch:
        clone = (keep or Path(scratch)) / "algae"
        if not (clone / ".git").exists():
            subprocess.run(["git", "clone", "--quiet", str(ROOT), str(clone)], check=True)
        env = {**os.environ, "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}"}
        timings = []
        stages = ordered_stages(clone)
        for i, (name, cmd, wdir) in enumerate(stages, 1):
            print(f"[{i}/{len(stages)}] {name}", file=sys.stderr)
            began = time.perf_counter()
            subprocess.run(
                cmd, shell=True, cwd=wdir, env=env, check=True, stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )  # fmt: skip
            timings.append((name, time.perf_counter() - began))
    text = report(timings)
    print(text)
    if "--write" in argv:
        RESULT.write_text(text)


def report(timings: list[tuple[str, float]]) -> str:
    total = sum(t for _, t in timings)
    by_kind: dict[str, list[float]] = defaultdict(list)
    by_group: dict[str, float] = defaultdict(float)
    for name, seconds in timings:
        base = name.split(":")[-1]
        kind, _, item = base.partition("@")
        by_kind[kind].append(seconds)
        group = "examples" if ":" in name else item.split("-")[0] if item else "all"
        by_group[group] += seconds
    lines = [
        "# Where a fresh pipeline run spends its time",
        "",
        "Written by `benchmarks/stage_profile.py`: every stage's command of the DVC graph run in",
        "a fresh clone, in DVC's order, one after the other on this machine.",
        "",
        f"{len(timings)} stages, {total:.0f} s in all (the examples' stages included).",
        "",
        "| stage kind | runs | seconds | share |",
        "|---|---|---|---|",
    ]
    for kind, values in sorted(by_kind.items(), key=lambda kv: -sum(kv[1])):
        lines.append(
            f"| {kind} | {len(values)} | {sum(values):.1f} | {100 * sum(values) / total:.0f} % |"
        )
    lines += ["", "| group | seconds |", "|---|---|"]
    for group, seconds in sorted(by_group.items(), key=lambda kv: -kv[1]):
        lines.append(f"| {group} | {seconds:.1f} |")
    lines += ["", "The ten slowest stages:", "", "| stage | seconds |", "|---|---|"]
    for name, seconds in sorted(timings, key=lambda kv: -kv[1])[:10]:
        lines.append(f"| {name} | {seconds:.1f} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main(sys.argv)
