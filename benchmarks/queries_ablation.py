"""Asking for one more demonstration, measured: the committed run (`queries.enabled: true`, the
default) against the paper's protocol (`queries.enabled: false`) in a scratch clone.

It clones this checkout's last commit, turns queries off in the clone's params.yaml, runs
`dvc repro` there with this Python's environment, and sets the two Table 1s side by side with,
for every run that asked, its query (the tied candidates, the margin) and the features ALGAE
added with and without the answer. Run it from the repository root, inside the venv, while no
other pipeline runs in this checkout (it reads this checkout's data/ and reports/):

    python benchmarks/queries_ablation.py [--workdir DIR] [--write]

With --workdir the clone is kept there (and a finished one reused); with --write the findings
replace benchmarks/results/queries_ablation.md (the last run's, committed). Not a test: it takes
as long as a pipeline run (about 8 minutes on 2 cores).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import pyarrow.parquet as pq
import yaml
from scratch_run import ROOT, added_features, algae_cells, groups, run_changed, workdir

RESULT = ROOT / "benchmarks" / "results" / "queries_ablation.md"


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


def main(argv: list[str]) -> None:
    keep = workdir(argv)
    with tempfile.TemporaryDirectory() as scratch:
        clone = (keep or Path(scratch)) / "algae"

        def queries_off(params: dict) -> None:
            params["queries"]["enabled"] = False

        run_changed(clone, queries_off, "queries.enabled: false")
        on, off = algae_cells(ROOT), algae_cells(clone)
        features_on, features_off = added_features(ROOT), added_features(clone)
        table_off = (clone / "reports" / "table1.md").read_text()
    table_on = (ROOT / "reports" / "table1.md").read_text()
    lines = [
        "# Asking for one more demonstration: queries on against the paper's protocol",
        "",
        "Written by `benchmarks/queries_ablation.py` from two pipeline runs of the same commit.",
        "",
        f"ALGAE's mean over Table 1's cells: queries on {sum(on.values()) / len(on):.4f}, "
        f"off {sum(off.values()) / len(off):.4f}.",
        "",
        "| cell | queries on | off |",
        "|---|---|---|",
        *(f"| {k} | {on[k]:.2f} | {off.get(k, float('nan')):.2f} |" for k in sorted(on)),
        "",
        "## The runs that asked",
        "",
        "| run (query scene) | tied candidates (margin, nats) | features added, queries on | off |",
        "|---|---|---|---|",
    ]
    for q in queries(ROOT):
        run = f"{q['domain']}/{q['scenario']} seed {q['seed']}"
        asked = f"{run} ({q['scene_id']})"
        added = [
            [f for k, f in sorted(found.items()) if k.startswith(run + " ")]
            for found in (features_on, features_off)
        ]
        lines.append(
            f"| {asked} | {q['best']} vs {q['rival']} ({q['margin']:.2f}) | "
            f"{', '.join(added[0]) or 'none'} | {', '.join(added[1]) or 'none'} |"
        )
    lines += ["", "## Table 1, queries on", "", table_on, "## Table 1, queries off", "", table_off]
    text = "\n".join(lines) + "\n"
    print(text)
    if "--write" in argv:
        RESULT.write_text(text)


if __name__ == "__main__":
    main(sys.argv[1:])
