"""Held out means held out (issue #30): the pipeline on scenes and seeds of our own that no
choice of this project was ever tuned on, reported apart from Table 1:

    python benchmarks/heldout.py [--workdir DIR] [--write]

It clones this checkout's last commit, copies the scene specs of benchmarks/heldout_scenes/
(eight, at least two per domain family, designed for kinds of difficulty: two objects at one
height, a wide attraction, a height a tilt could pass for, a confound in the training scene, a
preference the task alone nearly meets; each spec says which) into the clone's scenes/heldout/,
and changes its params.yaml: `domains` becomes those specs, `seeds` the held-out seeds 100-104
(never the 0-9 of the committed run), each group keeps the domains they cover; everything else
stays, both protocols included. It runs `dvc repro` there with this Python's environment and
reads the clone's reports/metrics.json: per column and shift, under each protocol (the
headline, params.yaml's first, first), ALGAE, the true-feature ceiling, ALGAE's gap to it,
LM-Feature and LM-Reward; per protocol and shift the means over the columns and how many cells
fall 0.05 or more under the ceiling; and the headline protocol's ALGAE against the ceiling seed
by seed. The scenes were written before any run on them and are not to be changed for how ALGAE
does on them: a scene changed after seeing its score is no longer held out.

Run it from the repository root, inside the venv (algae/ and stages/ as committed). With
--workdir the clone is kept there (and a finished one reused: the scene files are copied again,
so a changed one reruns what depends on it); with --write the findings go to
benchmarks/results/heldout.md. Not a test: a pipeline run of 8 scenes x 5 seeds under two
protocols, about 20 minutes on 2 cores (the results file gives the time its run took).
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import yaml
from scratch_run import ROOT, run_changed, workdir

from algae.domains import load_scenario
from algae.results import CEILING, GAP, SHIFTS, SHORT_OF_CEILING, headline_markdown
from algae.user.benchmark import load_benchmark

SCENES = ROOT / "benchmarks" / "heldout_scenes"
#: where the clone holds the held-out specs: under scenes/, which collect-demos depends on
CLONE_SCENES = Path("scenes") / "heldout"
SEEDS = [100, 101, 102, 103, 104]
RESULT = ROOT / "benchmarks" / "results" / "heldout.md"
#: the methods each column sets beside ALGAE, in the results file's order
COLUMNS = ("ALGAE", CEILING, GAP, "LM-Feature", "LM-Reward")
SHORT = SHORT_OF_CEILING  # a cell this far or farther under the ceiling is counted


def scene_files(folder: Path = SCENES, shipped: Path = ROOT / "params.yaml") -> dict[str, list]:
    """{domain: [spec path in the clone]} of the held-out specs, the domains in the shipped
    params.yaml's order (the report orders Table 1's columns by it). Refuses a spec whose
    Domain/Scenario a shipped spec or another held-out one already has."""
    params = yaml.safe_load(shipped.read_text())
    taken = {
        (spec.domain, spec.scenario)
        for files in params["domains"].values()
        for spec in (load_scenario(ROOT / f) for f in files)
    }
    found: dict[str, list] = {}
    for path in sorted(folder.glob("*.yaml")):
        spec = load_scenario(path)
        if (spec.domain, spec.scenario) in taken:
            sys.exit(f"{path}: {spec.domain}/{spec.scenario} is taken by another scene spec")
        taken.add((spec.domain, spec.scenario))
        found.setdefault(spec.domain, []).append(str(CLONE_SCENES / path.name))
    if not found:
        sys.exit(f"{folder}: no scene specs (*.yaml)")
    order = list(params["domains"])
    return {d: found[d] for d in sorted(found, key=lambda d: order.index(d) if d in order else 99)}


def heldout_params(
    params: dict,
    domains: dict[str, list],
    seeds: list[int] = SEEDS,
    shipped: Path = ROOT / "params.yaml",
) -> None:
    """The params.yaml change, in place: `domains` the held-out specs, `seeds` the held-out
    seeds, each group its domains that have held-out specs (a group left with none is
    dropped, a domain no group names joins the first group); every other field is kept.
    Refuses seeds that the shipped params.yaml runs (those the project is tuned on); a kept
    clone's params.yaml, already changed, is changed again to the same."""
    tuned = set(yaml.safe_load(shipped.read_text())["seeds"]) & set(seeds)
    if tuned:
        sys.exit(f"seeds {sorted(tuned)} are the committed run's own, not held out")
    groups: dict[str, list] = {}
    for name, listed in params["groups"].items():
        kept = [d for d in listed if d in domains]
        if kept:
            groups[name] = kept
    if not groups:
        groups[next(iter(params["groups"]))] = []
    grouped = {d for listed in groups.values() for d in listed}
    next(iter(groups.values())).extend(d for d in domains if d not in grouped)
    params["seeds"] = list(seeds)
    params["domains"] = {d: list(files) for d, files in domains.items()}
    params["groups"] = groups


def heldout_change(clone: Path, domains: dict[str, list]) -> Callable[[dict], None]:
    """What run_changed applies once the clone exists: the held-out specs copied into it
    (replacing any a kept clone holds), then the params.yaml change."""

    def change(params: dict) -> None:
        folder = clone / CLONE_SCENES
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir(parents=True)
        for files in domains.values():
            for path in files:
                shutil.copyfile(SCENES / Path(path).name, clone / path)
        heldout_params(params, domains)

    return change


def preferences(domains: dict[str, list]) -> dict[str, str]:
    """{"Domain/Scenario": its hidden preference beside the distance to the goal}, from the
    specs (a benchmark's results may name it; the learner never reads them)."""
    out = {}
    for files in domains.values():
        for path in files:
            spec = load_benchmark(SCENES / Path(path).name)
            parts = [
                f"`{f.name}` {w:+g}" for f, w in spec.true_reward if f.name != "distance(goal)"
            ]
            out[f"{spec.world.domain}/{spec.world.scenario}"] = ", ".join(parts)
    return out


def _cell(table: dict, method: str, column: str, shift: str) -> str:
    value = table.get(method, {}).get(column, {}).get(shift)
    if value is None:
        return ""
    if method == GAP:
        gap = f"{value['mean']:+.3f}"
        return f"**{gap}**" if value["mean"] <= -SHORT else gap
    return f"{value['mean']:.3f} ({value['se']:.3f})"


def protocol_table(table: dict) -> list[str]:
    """One protocol's Table 1 on the held-out scenes, a row per column and shift."""
    lines = [
        "| column | shift | " + " | ".join(COLUMNS) + " |",
        "|---|---|" + "---|" * len(COLUMNS),
    ]
    for column in table.get("ALGAE", {}):
        for shift in SHIFTS:
            cells = " | ".join(_cell(table, m, column, shift) for m in COLUMNS)
            lines.append(f"| {column} | {shift} | {cells} |")
    return lines


def seed_table(per_seed: dict) -> list[str]:
    """The headline protocol's ALGAE / ceiling per column, shift and seed."""
    seeds = sorted({row["seed"] for by in per_seed.values() for r in by.values() for row in r})
    lines = [
        "| column | shift | " + " | ".join(f"seed {s}" for s in seeds) + " |",
        "|---|---|" + "---|" * len(seeds),
    ]
    for column, by_shift in per_seed.items():
        for shift in SHIFTS:
            got = {row["seed"]: row for row in by_shift.get(shift, [])}
            cells = []
            for seed in seeds:
                row = got.get(seed)
                short = row is not None and row["algae"] - row["ceiling"] <= -SHORT
                text = f"{row['algae']:.2f} / {row['ceiling']:.2f}" if row else ""
                cells.append(f"**{text}**" if short else text)
            lines.append(f"| {column} | {shift} | " + " | ".join(cells) + " |")
    return lines


def report(metrics: dict, domains: dict[str, list], seconds: float, commit: str) -> str:
    """The results file's text, from the clone's metrics.json and the commit it ran."""
    headline = metrics.get("protocol", "headline")
    protocols = {headline: metrics, **metrics.get("other_protocols", {})}
    lines = [
        "# Held-out scenes and seeds",
        "",
        "Written by `benchmarks/heldout.py --write` (issue #30): the pipeline of commit "
        f"{commit} on "
        f"the {sum(map(len, domains.values()))} scene specs of `benchmarks/heldout_scenes/` and "
        f"seeds {', '.join(map(str, SEEDS))}, which nothing in this project was tuned on; every "
        f"other parameter as committed (`dvc repro` there took {seconds:.0f} s). Each cell is "
        "the mean (standard error) across seeds of each seed's mean normalized true reward over "
        f"its test scenes; a gap of -{SHORT:g} or worse to the ceiling is in bold.",
        "",
        "| column | hidden preference (beside the distance to the goal) |",
        "|---|---|",
        *(f"| {column} | {text} |" for column, text in preferences(domains).items()),
        "",
        "## Over the columns",
        "",
        "Per protocol and shift, each method's mean over the held-out columns, the ceiling's, "
        f"ALGAE's mean gap to it and how many columns fall {SHORT:g} or more under it.",
        "",
        headline_markdown(metrics).rstrip("\n"),
    ]
    for k, (name, result) in enumerate(protocols.items()):
        lines += [
            "",
            f"## Protocol `{name}`" + (" (the headline)" if k == 0 else ""),
            "",
            *protocol_table(result["table1"]),
        ]
    lines += [
        "",
        f"## Seed by seed, protocol `{headline}`",
        "",
        "ALGAE / the true-feature ceiling, each seed's mean over the shift's test scenes.",
        "",
        *seed_table(metrics.get("per_seed", {})),
    ]
    return "\n".join(lines) + "\n"


def arguments_ok(argv: list[str]) -> bool:
    """Only --write and --workdir DIR, each at most once."""
    rest = list(argv)
    if "--workdir" in rest:
        at = rest.index("--workdir")
        if at + 1 >= len(rest) or rest[at + 1].startswith("--"):
            return False
        del rest[at : at + 2]
    if "--write" in rest:
        rest.remove("--write")
    return not rest


def main(argv: list[str]) -> None:
    if not arguments_ok(argv):
        sys.exit(__doc__)
    domains = scene_files()
    keep = workdir(argv)
    with tempfile.TemporaryDirectory() as scratch:
        clone = (keep or Path(scratch)) / "algae"
        began = time.perf_counter()
        what = f"the held-out scenes ({CLONE_SCENES}/) and seeds {SEEDS[0]}-{SEEDS[-1]}"
        run_changed(clone, heldout_change(clone, domains), what)
        seconds = time.perf_counter() - began
        metrics = json.loads((clone / "reports" / "metrics.json").read_text())
        commit = subprocess.run(
            ["git", "-C", str(clone), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    text = report(metrics, domains, seconds, commit)
    print(text)
    if "--write" in argv:
        RESULT.write_text(text)


if __name__ == "__main__":
    main(sys.argv[1:])
