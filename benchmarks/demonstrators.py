"""Table 1 under a demonstrator that is not the learner's model: the committed run (the
default `demos.demonstrator: set`, a Boltzmann draw from the learner's own trajectory set)
against a scratch clone's run with `demos.demonstrator: planner` (algae/user/demonstrators.py),
each with its own true-feature ceiling, from its own demonstrations:

    python benchmarks/demonstrators.py [--workdir DIR] [--write]

It clones this checkout's last commit, runs `dvc repro` there with this Python's environment
and sets the two runs' means over Table 1's columns, and every column, side by side. Run it from
the repository root, inside the venv, while no other pipeline runs in this checkout (it reads
this checkout's reports/). With --workdir the clone is kept there (and a finished one reused);
with --write the findings replace benchmarks/results/demonstrators.md and the README's block
between `<!-- demonstrators:begin -->` and `<!-- demonstrators:end -->`. Not a test: it takes
as long as a pipeline run (about 25 minutes on 2 cores).
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from scratch_run import ROOT, run_changed, workdir, write_result

from algae.results import CEILING, headline_markdown

RESULT = ROOT / "benchmarks" / "results" / "demonstrators.md"


def planner(params: dict) -> None:
    params["demos"]["demonstrator"] = "planner"


def cells(metrics: dict, method: str) -> dict[str, float]:
    """{"Domain/Scenario shift": the method's mean} of the headline's Table 1."""
    return {
        f"{column} {shift}": v["mean"]
        for column, cell in metrics["table1"].get(method, {}).items()
        for shift, v in cell.items()
    }


def main(argv: list[str]) -> None:
    keep = workdir(argv)
    with tempfile.TemporaryDirectory() as scratch:
        clone = (keep or Path(scratch)) / "algae"
        run_changed(clone, planner, "demos.demonstrator: planner")
        theirs = json.loads((clone / "reports" / "metrics.json").read_text())
        table_theirs = (clone / "reports" / "table1.md").read_text()
    ours = json.loads((ROOT / "reports" / "metrics.json").read_text())
    summary = (
        "Demonstrations drawn from the learner's own set (`set`, the committed run):\n\n"
        + headline_markdown(ours)
        + "\nDemonstrations of a user who plans with an optimizer of their own (`planner`):\n\n"
        + headline_markdown(theirs)
    )
    rows = {
        name: (cells(m, "ALGAE"), cells(m, CEILING))
        for name, m in (("set", ours), ("planner", theirs))
    }
    lines = [
        "# Table 1 under two demonstrators",
        "",
        "Written by `benchmarks/demonstrators.py` from two pipeline runs of the same commit, "
        "one per `demos.demonstrator`; each row is fitted on its own run's demonstrations, and "
        "each ceiling is IRL on the true features from those.",
        "",
        summary,
        "## Every column, headline protocol",
        "",
        "| cell | ALGAE, set | ceiling, set | ALGAE, planner | ceiling, planner |",
        "|---|---|---|---|---|",
    ]
    for cell in sorted(rows["set"][0]):
        values = [rows[n][i].get(cell, float("nan")) for n in ("set", "planner") for i in (0, 1)]
        lines.append(f"| {cell} | " + " | ".join(f"{v:.3f}" for v in values) + " |")
    lines += ["", "## Table 1, planner", "", table_theirs]
    text = "\n".join(lines) + "\n"
    print(text)
    if "--write" in argv:
        write_result(RESULT, text, "demonstrators", summary)


if __name__ == "__main__":
    main(sys.argv[1:])
