"""Ablations of the loop, measured: the committed run (the defaults) against a scratch clone's
run with one change to params.yaml:

    python benchmarks/queries_ablation.py [--rounds | --paper-validation] [--workdir DIR] [--write]

With neither flag the clone turns queries off (the paper's protocol) and the findings go to
benchmarks/results/queries_ablation.md; with --rounds it asks a second round (round 0 writes
data/<group>/answered-0, round 1 reads it and writes training) and they go to
benchmarks/results/query_rounds.md; with --paper-validation it validates as the paper does (the
headline protocol's `validate: oracle`, the plan against a sampled demonstration) instead of by
the headline's judge, and they go to benchmarks/results/validation_ablation.md. It clones this
checkout's last commit, runs `dvc repro` there with this Python's environment, and sets the two
Table 1s side by side with, for every run that asked, its query (the tied candidates, the
margin) and the features ALGAE added in each run. Run it from the repository root, inside the
venv, while no other pipeline runs in this checkout (it reads this checkout's data/ and
reports/). With --workdir the clone is kept there (and a finished one reused); with --write the
findings replace the results file (the last run's, committed). Not a test: it takes as long as
a pipeline run (about 6 minutes on 2 cores).
"""

from __future__ import annotations

import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pyarrow.parquet as pq
import yaml
from scratch_run import ROOT, added_features, algae_cells, groups, run_changed, workdir

RESULTS = ROOT / "benchmarks" / "results"


def queries(checkout: Path) -> list[dict]:
    """Every round's queries of every group, as the report finds them (params.yaml's rounds;
    a file a removed round left behind is not read)."""
    params = yaml.safe_load((checkout / "params.yaml").read_text())
    return [
        row
        for group in groups(checkout)
        for r in range(len(params["queries"]["rounds"]))
        for row in pq.read_table(checkout / "data" / group / f"queries-{r}.parquet").to_pylist()
    ]


def queries_off(params: dict) -> None:
    params["queries"]["enabled"] = False


def two_rounds(params: dict) -> None:
    params["queries"]["rounds"] = [
        {"r": 0, "demos": "demos", "out": "answered-0"},
        {"r": 1, "demos": "answered-0", "out": "training"},
    ]


def papers_validation(params: dict) -> None:
    params["protocols"][0]["validate"] = "oracle"


@dataclass(frozen=True)
class Comparison:
    change: Callable[[dict], None]
    what: str  # the change, as params.yaml says it
    title: str
    other: str  # the column of the clone's run
    result: str  # the file under benchmarks/results


COMPARISONS = {
    "--paper-validation": Comparison(
        papers_validation,
        "protocols[0].validate: oracle",
        "validation by the user's own best trajectory against the paper's oracle",
        "paper's oracle",
        "validation_ablation.md",
    ),
    "": Comparison(
        queries_off,
        "queries.enabled: false",
        "queries on against the paper's protocol",
        "off",
        "queries_ablation.md",
    ),
    "--rounds": Comparison(
        two_rounds,
        "queries.rounds: two rounds",
        "one round of asking against two",
        "two rounds",
        "query_rounds.md",
    ),
}


def main(argv: list[str]) -> None:
    keep = workdir(argv)
    flags = [flag for flag in COMPARISONS if flag and flag in argv]
    if len(flags) > 1:
        sys.exit(f"one comparison at a time: {' or '.join(flags)}")
    comparison = COMPARISONS[flags[0] if flags else ""]
    with tempfile.TemporaryDirectory() as scratch:
        clone = (keep or Path(scratch)) / "algae"
        run_changed(clone, comparison.change, comparison.what)
        ours, theirs = algae_cells(ROOT), algae_cells(clone)
        features_ours, features_theirs = added_features(ROOT), added_features(clone)
        table_theirs = (clone / "reports" / "table1.md").read_text()
        asked = queries(ROOT) + [q for q in queries(clone) if q["scene_id"] != "query-0"]
    table_ours = (ROOT / "reports" / "table1.md").read_text()
    mean = {
        name: sum(cells.values()) / len(cells)
        for name, cells in (("ours", ours), ("theirs", theirs))
    }
    lines = [
        f"# Ablation: {comparison.title}",
        "",
        "Written by `benchmarks/queries_ablation.py` from two pipeline runs of the same commit.",
        "",
        f"ALGAE's mean over Table 1's cells: committed {mean['ours']:.4f}, "
        f"{comparison.other} {mean['theirs']:.4f}.",
        "",
        f"| cell | committed | {comparison.other} |",
        "|---|---|---|",
        *(f"| {k} | {ours[k]:.2f} | {theirs.get(k, float('nan')):.2f} |" for k in sorted(ours)),
        "",
        "## The runs that asked",
        "",
        f"| run (query scene) | tied candidates (margin, nats) | features added, committed | "
        f"{comparison.other} |",
        "|---|---|---|---|",
    ]
    for q in asked:
        run = f"{q['domain']}/{q['scenario']} seed {q['seed']}"
        added = [
            [f for k, f in sorted(found.items()) if k.startswith(run + " ")]
            for found in (features_ours, features_theirs)
        ]
        lines.append(
            f"| {run} ({q['scene_id']}) | {q['best']} vs {q['rival']} ({q['margin']:.2f}) | "
            f"{', '.join(added[0]) or 'none'} | {', '.join(added[1]) or 'none'} |"
        )
    lines += [
        "",
        "## Table 1, committed",
        "",
        table_ours,
        f"## Table 1, {comparison.other}",
        "",
        table_theirs,
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    if "--write" in argv:
        (RESULTS / comparison.result).write_text(text)


if __name__ == "__main__":
    main(sys.argv[1:])
