"""One scene over more seeds than the pipeline's three, to tell a column's gap to the ceiling
that one unlucky seed makes from one the scene makes:

    python benchmarks/more_seeds.py SCENE_FILE [--seeds N] [--workdir DIR] [--write]

It clones this checkout's last commit, keeps in params.yaml only the scene file's domain with
that one scene and seeds 0..N-1 (6 unless --seeds says), runs `dvc repro` there with this
Python's environment, and writes per seed ALGAE's mean normalized reward over each shift's test
scenes after every iteration, the query it asked, the features it added, and beside them the
true-feature ceiling (`sanity`, from the same demonstrations) and the baselines. Seeds 0-2 are
the committed run's own (a run's random streams depend on its seed, domain and scenario only),
so the first three rows match its Table 1. Run it from the repository root, inside the venv;
with --workdir the clone is kept there (and a finished one reused), with --write the findings
go to benchmarks/results/more_seeds_<Domain>_<Scenario>.md. Not a test: one JACO scene over 6
seeds takes about 2 minutes on 2 cores.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import pyarrow.parquet as pq
import yaml
from scratch_run import ROOT, added_features, headline, run_changed, workdir, write_result

from algae.results import per_seed

RESULTS = ROOT / "benchmarks" / "results"


def only_scene(scene_file: str, seeds: int, domain: str):
    """The params.yaml change: one group of the scene's domain, the one scene, N seeds."""

    def change(params: dict) -> None:
        params["seeds"] = list(range(seeds))
        params["groups"] = {"all": [domain]}
        params["domains"] = {domain: [scene_file]}

    return change


def per_seed_means(clone: Path, scenario: str) -> dict[tuple[str, str, int], dict[int, float]]:
    """{(method, shift, seed): {iteration: mean normalized reward over the shift's test
    scenes}}, by the report's own per-seed mean; the baselines have one iteration, -1."""
    rows = [
        r
        for r in pq.read_table(
            clone / "data" / "all" / headline(clone) / "evaluation.parquet"
        ).to_pylist()
        if r["scenario"] == scenario and r["split"] != "train"
    ]
    out: dict[tuple[str, str, int], dict[int, float]] = {}
    for method, shift, iteration in sorted(
        {(r["method"], r["split"], r["iteration"]) for r in rows}
    ):
        by_seed = per_seed(rows, method=method, split=shift, iteration=iteration)
        for seed, mean in by_seed.items():
            out.setdefault((method, shift, seed), {})[iteration] = mean
    return out


def report(scene_file: str, seeds: int, clone: Path) -> tuple[str, str]:
    """The results file's text, and the README's sentence on it."""
    spec = yaml.safe_load((ROOT / scene_file).read_text())
    domain, scenario = spec["domain"], spec["scenario"]
    means = per_seed_means(clone, scenario)
    sanity = json.loads((clone / "reports" / "sanity.json").read_text())
    ceiling = sanity[domain]["under_shifts"][scenario]
    asked = pq.read_table(clone / "data" / "all" / "queries-0.parquet").to_pylist()
    queries = {q["seed"]: q for q in asked}
    added = added_features(clone)
    shifts = ("goal", "object")
    iterations = sorted({k for (m, _, _), by in means.items() if m == "ALGAE" for k in by})
    last = iterations[-1]
    lines = [
        f"# {domain}/{scenario} over {seeds} seeds",
        "",
        f"Written by `benchmarks/more_seeds.py {scene_file} --seeds {seeds}`: the pipeline of "
        "one commit with only this scene. ALGAE's mean normalized true reward over each shift's "
        "test scenes, per seed, after each iteration (the last is Table 1's).",
        "",
        "| seed | shift | " + " | ".join(f"iteration {k}" for k in iterations) + " |",
        "|---|---|" + "---|" * len(iterations),
    ]
    for seed in range(seeds):
        for shift in shifts:
            by = means.get(("ALGAE", shift, seed), {})
            cells = " | ".join(f"{by[k]:.3f}" if k in by else "" for k in iterations)
            lines.append(f"| {seed} | {shift} | {cells} |")
    gaps = []
    lines += [
        "",
        "| shift | ALGAE (mean over seeds) | ceiling (true features) | gap | "
        "Full-State | LM-Feature | LM-Reward | Random |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for shift in shifts:
        algae = [means[("ALGAE", shift, s)][last] for s in range(seeds)]
        mean = sum(algae) / len(algae)
        baselines = []
        for method in ("Full-State", "LM-Feature", "LM-Reward", "Random"):
            values = [means[(method, shift, s)][-1] for s in range(seeds)]
            baselines.append(f"{sum(values) / len(values):.3f}")
        gaps.append(f"{shift.capitalize()} {mean:.3f} against {ceiling[shift]['mean']:.3f}")
        lines.append(
            f"| {shift} | {mean:.3f} | {ceiling[shift]['mean']:.3f} | "
            f"{mean - ceiling[shift]['mean']:+.3f} | " + " | ".join(baselines) + " |"
        )
    lines += [
        "",
        "| seed | asked (best vs rival, margin; information) | features added |",
        "|---|---|---|",
    ]
    for seed in range(seeds):
        q = queries.get(seed)
        asked = (
            f"{q['best']} vs {q['rival']} ({q['margin']:.2f}; {q['information']:.2f} nats)"
            if q
            else "no"
        )
        run = f"{domain}/{scenario} seed {seed} "
        features = [f for k, f in sorted(added.items()) if k.startswith(run)]
        lines.append(f"| {seed} | {asked} | {', '.join(features) or 'none'} |")
    by_seed = "; ".join(
        f"{shift}: " + ", ".join(f"{means[('ALGAE', shift, s)][last]:.2f}" for s in range(seeds))
        for shift in shifts
    )
    sentence = (
        f"over {seeds} seeds ALGAE's {domain}/{scenario} reaches {', '.join(gaps)} (the "
        f"true-feature ceiling); per seed 0-{seeds - 1}, {by_seed}.\n"
    )
    return "\n".join(lines) + "\n", sentence


def main(argv: list[str]) -> None:
    if not argv or argv[0].startswith("--"):
        sys.exit(__doc__)
    scene_file = argv[0]
    seeds = int(argv[argv.index("--seeds") + 1]) if "--seeds" in argv else 6
    spec = yaml.safe_load((ROOT / scene_file).read_text())
    keep = workdir(argv)
    with tempfile.TemporaryDirectory() as scratch:
        clone = (keep or Path(scratch)) / "algae"
        change = only_scene(scene_file, seeds, spec["domain"])
        run_changed(clone, change, f"only {scene_file}, seeds 0-{seeds - 1}")
        text, sentence = report(scene_file, seeds, clone)
    print(text)
    if "--write" in argv:
        name = f"more_seeds_{spec['domain']}_{spec['scenario']}.md".replace("+", "_")
        write_result(RESULTS / name, text, "more-seeds", sentence)


if __name__ == "__main__":
    main(sys.argv[1:])
