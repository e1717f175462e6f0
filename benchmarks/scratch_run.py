"""What the pipeline ablations share: the pipeline run in a scratch clone of this checkout's
last commit with one change to its params.yaml, and readers of what a run produced."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pyarrow.parquet as pq
import yaml

ROOT = Path(__file__).resolve().parents[1]


def groups(checkout: Path) -> list[str]:
    return list(yaml.safe_load((checkout / "params.yaml").read_text())["groups"])


def headline(checkout: Path) -> str:
    """The protocol of the README's Table 1 (params.yaml's first): its outputs are under
    data/<group>/<protocol>/."""
    return str(yaml.safe_load((checkout / "params.yaml").read_text())["protocols"][0]["name"])


def added_features(checkout: Path) -> dict[str, str]:
    """{"Domain/Scenario seed S iteration K": feature name} of every accepted synthesis under
    the headline protocol."""
    out = {}
    for group in groups(checkout):
        folder = checkout / "data" / group / headline(checkout)
        for path in sorted(folder.glob("iter-*/synthesis.parquet")):
            for row in pq.read_table(path).to_pylist():
                if row["status"] == "accepted":
                    where = f"{row['domain']}/{row['scenario']} seed {row['seed']}"
                    out[f"{where} iteration {row['iteration']}"] = row["name"]
    return out


def algae_cells(checkout: Path) -> dict[str, float]:
    """{"Domain/Scenario shift": ALGAE's mean} of Table 1."""
    table = json.loads((checkout / "reports" / "metrics.json").read_text())["table1"]["ALGAE"]
    return {
        f"{column} {shift}": v["mean"]
        for column, cell in table.items()
        for shift, v in cell.items()
    }


def differing(ours: dict, theirs: dict) -> list[str]:
    return sorted(k for k in set(ours) | set(theirs) if ours.get(k) != theirs.get(k))


def run_changed(
    clone: Path, change: Callable[[dict], None], what: str, run_cache: bool = True
) -> None:
    """Clone the last commit to `clone` (a clone there is reused, brought to the last commit:
    `dvc repro` then reruns only what changed), apply `change` to its params.yaml and run
    `dvc repro` there with this Python's environment, whose algae is this checkout's
    (installed editable), so algae/ and stages/ must be as committed. Without `run_cache`
    a changed stage runs even where DVC has its outputs from an earlier run of the same
    inputs (a benchmark that measures what the run does, not only what it makes)."""
    _changed_clone(clone, change)
    print(f"running the pipeline with {what} in a scratch clone ({clone})", file=sys.stderr)
    command = ["dvc", "repro", "--quiet", *([] if run_cache else ["--no-run-cache"])]
    subprocess.run(command, cwd=clone, env=venv_env(), check=True)


def fresh_repro(clone: Path, change: Callable[[dict], None] | None, what: str) -> tuple[float, int]:
    """Seconds of a fresh `dvc repro dvc.yaml` (the root pipeline: the examples have pipelines
    of their own) in a new clone of the last commit with `change` applied to its params.yaml,
    and how many stages its dvc.yaml has (a fresh run runs every one)."""
    _changed_clone(clone, change)
    print(f"timing a fresh run ({what}) in a scratch clone ({clone})", file=sys.stderr)
    began = time.perf_counter()
    subprocess.run(["dvc", "repro", "--quiet", "dvc.yaml"], cwd=clone, env=venv_env(), check=True)
    seconds = time.perf_counter() - began
    from dvc.repo import Repo

    with Repo(str(clone)) as repo:
        root = (clone / "dvc.yaml").resolve()
        return seconds, sum(Path(s.path).resolve() == root for s in repo.index.stages)


def _changed_clone(clone: Path, change: Callable[[dict], None] | None) -> None:
    dirty = subprocess.run(
        ["git", "status", "--porcelain", "algae", "stages"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    ).stdout
    if dirty:
        sys.exit(f"algae/ or stages/ differ from the last commit; commit them first:\n{dirty}")
    if not (clone / ".git").exists():
        subprocess.run(["git", "clone", "--quiet", str(ROOT), str(clone)], check=True)
    else:  # a reused clone is brought to the last commit: its outputs stay, DVC reruns the rest
        subprocess.run(["git", "fetch", "--quiet", str(ROOT), "HEAD"], cwd=clone, check=True)
        subprocess.run(["git", "reset", "--quiet", "--hard", "FETCH_HEAD"], cwd=clone, check=True)
    if change is not None:
        params = yaml.safe_load((clone / "params.yaml").read_text())
        change(params)
        (clone / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))


def venv_env() -> dict[str, str]:
    """This environment with this Python's venv first on PATH (the `algae` and `dvc` it runs)."""
    return {**os.environ, "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}"}


def write_result(result: Path, text: str, block: str, body: str) -> None:
    """Replace the benchmark's results file with `text`, and the README's table between
    `<!-- {block}:begin -->` and `<!-- {block}:end -->` with `body`."""
    result.write_text(text)
    readme = ROOT / "README.md"
    head, rest = readme.read_text().split(f"<!-- {block}:begin -->")
    _, tail = rest.split(f"<!-- {block}:end -->")
    readme.write_text(f"{head}<!-- {block}:begin -->\n{body}<!-- {block}:end -->{tail}")


def workdir(argv: list[str]) -> Path | None:
    return Path(argv[argv.index("--workdir") + 1]).resolve() if "--workdir" in argv else None
