"""A fresh run of every shipped domain: one group (as shipped) against a group per domain family.

#19's target is a fresh `dvc repro` of every shipped domain in at most 5 minutes on 2 cores. A
stage pays Python's and DVC's start-up whatever it holds (about 2 s a stage, as this measured),
and `dvc.yaml` has
one stage per step and group, so how params.yaml groups the domains sets how many stages a run
pays for. This clones the last commit twice into a scratch folder and times `dvc repro
dvc.yaml` (the root pipeline; the examples have pipelines of their own) from nothing in each:
once with params.yaml as committed, once with the groups `nav2d` (GridRobot, Lavaland, Island),
`jaco` and `spot`; then checks that both wrote the committed reports byte for byte. It prints
the table, the ratio within the run and the 5-minute target, and with --write replaces
benchmarks/results/groups.md and the README's table between `groups:begin` and `groups:end`.
Run it from the repository root inside the venv while nothing else runs on the machine:

    python benchmarks/groups.py [--write]

Not a test: it takes about twelve minutes on 2 cores.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from scratch_run import ROOT, fresh_repro, write_result

RESULT = ROOT / "benchmarks" / "results" / "groups.md"
TARGET_SECONDS = 300.0
FAMILIES = {"nav2d": ["GridRobot", "Lavaland", "Island"], "jaco": ["JACO"], "spot": ["Spot"]}


def by_family(params: dict) -> None:
    shipped = [d for domains in params["groups"].values() for d in domains]
    if sorted(shipped) != sorted(d for ds in FAMILIES.values() for d in ds):
        sys.exit(f"params.yaml's groups hold {shipped}, not the domains this benchmark splits")
    params["groups"] = FAMILIES


def differing_reports(clone: Path) -> list[str]:
    """The files under reports/ that differ from this checkout's (the committed ones, when the
    checkout's tree is clean, as it must be to benchmark its last commit)."""
    ours = {p.relative_to(ROOT / "reports") for p in (ROOT / "reports").rglob("*") if p.is_file()}
    theirs = {
        p.relative_to(clone / "reports") for p in (clone / "reports").rglob("*") if p.is_file()
    }
    return sorted(
        str(p)
        for p in ours | theirs
        if not (ROOT / "reports" / p).is_file()
        or not (clone / "reports" / p).is_file()
        or (ROOT / "reports" / p).read_bytes() != (clone / "reports" / p).read_bytes()
    )


def table(shipped: float, families: float, stages: tuple[int, int]) -> str:
    return (
        "| groups | stages | fresh `dvc repro` (s) | against the target of 300 s |\n"
        "|---|---|---|---|\n"
        f"| one, `all` (shipped) | {stages[0]} | {shipped:.0f} | {shipped / TARGET_SECONDS:.2f} |\n"
        f"| `nav2d`, `jaco`, `spot` | {stages[1]} | {families:.0f} | "
        f"{families / TARGET_SECONDS:.2f} |\n\n"
        f"One group takes {shipped / families:.2f} of the time of three, the reports byte for "
        "byte the same.\n"
    )


def main(argv: list[str]) -> None:
    with tempfile.TemporaryDirectory() as scratch:
        runs = {}
        for name, change in (("shipped", None), ("families", by_family)):
            clone = Path(scratch) / name
            runs[name] = fresh_repro(clone, change, name)
            print(f"groups: {name}: {runs[name][0]:.0f} s, {runs[name][1]} stages", file=sys.stderr)
            problems = differing_reports(clone)
            if problems:
                sys.exit(f"the {name} run's reports differ from the committed ones: {problems}")
    (shipped, shipped_stages), (families, family_stages) = runs["shipped"], runs["families"]
    body = table(shipped, families, (shipped_stages, family_stages))
    text = (
        "# A fresh run of every shipped domain: how the groups split it\n\n"
        "Written by `benchmarks/groups.py`: each row a fresh `dvc repro dvc.yaml` (the root "
        "pipeline, the report included) in a new clone of the last commit, on this machine.\n\n"
        + body
    )
    print(text)
    if "--write" in argv:
        write_result(RESULT, text, "groups", body)


if __name__ == "__main__":
    main(sys.argv[1:])
