"""Where a fresh pipeline run spends its time, stage by stage (#19's profile).

It clones this checkout's last commit into a scratch folder and runs every stage's command of
the DVC graph there, in DVC's own order, timing each, as a fresh `dvc repro` would run them
(without DVC's bookkeeping between stages, which `dvc_noop.py` measures). It prints, and with
--write saves to benchmarks/results/stage_profile.md, the time per stage kind (fit-irl,
evaluate, ...), per group of domains and the slowest single stages; then it runs the three
slowest stages again, each in one process (`workers: 1` in the clone's params.yaml, so that
the profiler sees every run's work) under cProfile, and lists the functions they spend their
time in. Run from the repository root inside the venv, while nothing else runs on the
machine:

    python benchmarks/stage_profile.py [--workdir DIR] [--write]

Not a test: it takes a fresh pipeline run and then the three slowest stages again, one process
each under the profiler (about 45 minutes on 2 cores with the shipped ten seeds).
"""

from __future__ import annotations

import pstats
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import yaml
from scratch_run import ROOT, venv_env, workdir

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
        env = venv_env()
        timings = []
        stages = ordered_stages(clone)
        store = yaml.safe_load((clone / "params.yaml").read_text())["sandbox"].get("cache")
        kept: dict[str, frozenset[str]] = {}
        for i, (name, cmd, wdir) in enumerate(stages, 1):
            print(f"[{i}/{len(stages)}] {name}", file=sys.stderr)
            kept[name] = stored_counts(clone / store) if store else frozenset()
            began = time.perf_counter()
            subprocess.run(
                cmd, shell=True, cwd=wdir, env=env, check=True, stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )  # fmt: skip
            timings.append((name, time.perf_counter() - began))
        slowest = sorted(zip(timings, stages, strict=True), key=lambda ts: -ts[0][1])[:3]
        inside = [
            (name, profile(clone, cmd, wdir, env, kept[name]))
            for (name, _), (_, cmd, wdir) in slowest
        ]
    text = report(timings) + "".join(within(name, stats, ROOT) for name, stats in inside)
    print(text)
    if "--write" in argv:
        RESULT.write_text(text)


def stored_counts(folder: Path) -> frozenset[str]:
    """The files of a store of counts (params' sandbox.cache), relative to it."""
    if not folder.is_dir():
        return frozenset()
    return frozenset(p.relative_to(folder).as_posix() for p in folder.rglob("*.npy"))


#: The stage's command in this process under cProfile, as the console script runs it. -P keeps
#: the working folder (the clone) off sys.path: with it the clone's algae would be imported
#: while the sandbox's child imports the installed one, and every generated feature would
#: fail (so a profile of 2 s once stood for a failed stage). A stage's failure is an error.
PROFILER = """
import cProfile, sys
from stages.cli import main
out = sys.argv[1]
sys.argv = ["algae", *sys.argv[2:]]
profiler = cProfile.Profile()
try:
    profiler.runcall(main)
except SystemExit as ended:
    if ended.code not in (None, 0):
        raise
finally:
    profiler.dump_stats(out)
"""


def profile(
    clone: Path, cmd: str, wdir: Path, env: dict, kept_before: frozenset[str]
) -> pstats.Stats:
    """One stage's command again, in one process, under cProfile, with no language-model
    answer cached and the counts kept before the stage first ran (`kept_before`, paths in
    params' sandbox.cache) as its store (it rewrites the clone's outputs; its caches are
    thrown away with the clone)."""
    params = clone / "params.yaml"
    data = yaml.safe_load(params.read_text())
    # one process, and empty caches: a language-model cache, so that propose and synthesize
    # compute their answers as in a fresh run instead of replaying the run's, and a store of
    # counts holding only what the stages before this one kept (the run's own store holds
    # this stage's counts too)
    cache = clone / "profile-lm-cache"
    shutil.rmtree(cache, ignore_errors=True)
    counts = clone / "profile-feature-cache"
    shutil.rmtree(counts, ignore_errors=True)
    for kept in kept_before:
        (counts / kept).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(clone / data["sandbox"]["cache"] / kept, counts / kept)
    serial = {
        **data,
        "workers": 1,
        "lm": {**data["lm"], "cache": str(cache)},
        "sandbox": {**data["sandbox"], "cache": str(counts)},
    }
    params.write_text(yaml.safe_dump(serial, sort_keys=False))
    out = clone / "stage.prof"
    assert cmd.startswith("algae "), cmd
    command = [sys.executable, "-P", "-c", PROFILER, str(out), *shlex.split(cmd)[1:]]
    try:
        print(f"profiling: {cmd}", file=sys.stderr)
        done = subprocess.run(
            command, cwd=wdir, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
            text=True,
        )  # fmt: skip
        if done.returncode != 0:
            sys.exit(f"profiling {cmd} failed:\n{done.stderr[-2000:]}")
    finally:
        params.write_text(yaml.safe_dump(data, sort_keys=False))
    return pstats.Stats(str(out))


def within(name: str, stats: pstats.Stats, code: Path, top: int = 8) -> str:
    """The library functions (algae/ under `code`, the installed checkout; not the stage's
    command or the pool that hands it the runs) a profiled stage spends most time in, by
    cumulative time (a caller includes its callees), with the share of the stage's whole
    time."""
    entries = stats.stats  # type: ignore[attr-defined]
    total = max(cumulative for _, _, _, cumulative, _ in entries.values())
    ours = []
    for (file, line, function), (_, _, own, cumulative, _) in entries.items():
        path = Path(file)
        if not path.is_relative_to(code):
            continue
        where = path.relative_to(code).as_posix()
        if where.startswith("algae/") and where != "algae/workers.py":
            ours.append((cumulative, own, f"{where}:{line} {function}"))
    lines = [
        "",
        f"Within {name}, in one process ({total:.1f} s under the profiler): the library's "
        "functions by cumulative time.",
        "",
        "| function | cumulative s | share | own s |",
        "|---|---|---|---|",
    ]
    for cumulative, own, where in sorted(ours, reverse=True)[:top]:
        share = 100 * cumulative / total
        lines.append(f"| {where} | {cumulative:.1f} | {share:.0f} % | {own:.1f} |")
    return "\n".join(lines) + "\n"


def report(timings: list[tuple[str, float]]) -> str:
    total = sum(t for _, t in timings)
    by_kind: dict[str, list[float]] = defaultdict(list)
    by_group: dict[str, float] = defaultdict(float)
    for name, seconds in timings:
        base = name.split(":")[-1]
        kind, _, item = base.partition("@")
        by_kind[kind].append(seconds)
        group = "examples" if ":" in name else item.split("-")[0] if item else "(none)"
        by_group[group] += seconds
    lines = [
        "# Where a fresh pipeline run spends its time",
        "",
        "Written by `benchmarks/stage_profile.py`: every stage's command of the DVC graph run in",
        "a fresh clone, in DVC's order, one after the other on this machine, each stage's runs on",
        "its `workers` (params.yaml).",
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
