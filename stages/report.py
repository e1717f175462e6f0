"""report: Table 1, metrics.json and the figures, from the pipeline's artifacts alone."""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import typer

from algae.artifacts import (
    EVALUATION,
    LM_RECORDS,
    QUERIES,
    json_text,
    read_artifact,
    write_files,
)
from algae.domains import read_mapping
from algae.errors import AlgaeError
from algae.html_page import Figure, html_report
from algae.protocol import contrast_demo
from algae.results import (
    BEYOND_CAPTION,
    BEYOND_TITLE,
    CEILING,
    TABLE1_CAPTION,
    added_features,
    attempts_that_failed,
    final_iteration,
    handover_caption,
    iterative,
    lm_use,
    proposal_bases,
    seed_by_seed,
    split_tables,
    summary,
    table1_markdown,
    with_ceiling,
)
from algae.workers import Workers
from stages.shared.reading import read_demos, read_plans, record_paths
from stages.shared.running import clear_errors, each_unit
from stages.shared.settings import PARAMS_OPTION, load_params, workers_of


@clear_errors
def report(
    data: Path | None = typer.Option(
        None,
        help="The pipeline's data folder: read every group of params.yaml's `groups` from it "
        "(evaluation, LM records, demos, optimized plans and sanity.json per group).",
    ),
    evaluation: list[Path] = typer.Option([], help="evaluate outputs (one per group)."),
    lm_records: list[Path] = typer.Option([], help="Every LM records file of the run."),
    demos_dir: list[Path] = typer.Option([], "--demos", help="collect-demos folders (figures)."),
    optimized: list[Path] = typer.Option(
        [], help="Optimized trajectories per iteration and group."
    ),
    out: Path = typer.Option(Path("reports"), help="Output folder."),
    sanity: list[Path] = typer.Option(
        [], help="sanity outputs: add the true-feature ceiling and ALGAE's gap to Table 1."
    ),
    queries: list[Path] = typer.Option([], help="ask outputs: the queries per run, per column."),
    params_file: Path = PARAMS_OPTION,
) -> None:
    """Write table1.md, metrics.json (every number), summary.json (the few that DVC compares
    across experiments), iterative.csv, figures/*.png and index.html (all of them on one page
    that opens offline) under --out, and the groups' sanity reports joined in sanity.json."""
    keys = ("lm", "seeds", "domains", "groups", "loop.fits", "queries.rounds", "protocols")
    params = load_params(params_file, *keys)
    protocols = protocol_names(params["protocols"], params_file)
    inputs = {protocols[0]: ProtocolInputs(evaluation, lm_records, optimized, sanity)}
    if data is not None:
        rounds, fits = len(params["queries.rounds"]), len(params["loop.fits"])
        groups = list(params["groups"])
        for name in protocols:
            found = group_inputs(data, groups, fits, rounds, name)
            given = inputs.get(name, ProtocolInputs([], [], [], []))
            inputs[name] = ProtocolInputs(
                [*given.evaluation, *found.evaluation],
                [*given.records, *found.records],
                [*given.optimized, *found.optimized],
                [*given.sanity, *found.sanity],
            )
        demos_dir, queries = [*demos_dir, *found.demos], [*queries, *found.queries]
    if not inputs[protocols[0]].evaluation:
        raise AlgaeError("report: give --data (the pipeline's data folder) or --evaluation files")
    made = {
        name: _protocol_results(given, list(params["domains"]))
        for name, given in inputs.items()
        if given.evaluation
    }
    headline = made[protocols[0]]
    rows, records, table, curves = headline.rows, headline.records, headline.table, headline.curves
    asked = queries_per_column(
        rows, [r for p in queries for r in read_artifact(p, QUERIES).to_pylist()]
    )
    every_record = [r for result in made.values() for r in result.records]
    described = {d["name"]: d for d in params["protocols"]}
    identity = json.loads(records[0]["backend"]) if records else {}
    backend = identity.get("backend", params["lm"]["backend"])
    prices = (params["lm"].get(backend) or {}).get("prices") if backend != "offline" else None
    run_facts = {
        "lm_backend": backend,
        "lm_model": identity.get("model") or identity.get("prior", ""),
        "lm_calls": sum(r["n_exchanges"] for r in every_record),
        "seeds": len(params["seeds"]),
        "protocol": _protocol_title(protocols[0], described.get(protocols[0], {})),
    }
    use = lm_use(every_record, prices)
    others = {name: result for name, result in made.items() if name != protocols[0]}
    metrics = {
        "protocol": protocols[0],
        **headline.metrics(),
        "other_protocols": {name: result.metrics() for name, result in others.items()},
        "queries": asked,
        "run": run_facts,
        "lm_use": use,
    }
    # every output is made before any is written, so that a bad input replaces none of them
    outputs: dict[Path, str | bytes] = {
        out / "metrics.json": json_text(metrics),
        out / "summary.json": json_text(
            {
                **summary(table, curves),
                "other_protocols": {n: summary(r.table, r.curves) for n, r in others.items()},
            }
        ),
        out / "table1.md": _table_page(
            {name: (described.get(name, {}), result) for name, result in made.items()}, asked
        ),
        out / "iterative.csv": _iterative_csv(curves),
    }
    if headline.ceilings:
        outputs[out / "sanity.json"] = json_text(headline.ceilings)
    # matplotlib loads here, not at import: it would add ~0.5 s to every other command's start
    from algae.figures import iterative_figure

    figures = []
    drawings: list[tuple[Path, Callable[[], object]]] = []
    for column, by_method in curves.items():
        name = column.replace("/", "_").replace("+", "_")
        draw = partial(iterative_figure, column, by_method)
        drawings.append((out / "figures" / f"iterative_{name}.png", draw))
        figures.append(Figure(f"figures/iterative_{name}.png", column))
    optimized_headline = inputs[protocols[0]].optimized
    figures += _training_figures(demos_dir, optimized_headline, rows, out / "figures", drawings)
    outputs.update(_drawn(drawings, workers_of(params_file)))
    page = html_report(
        table,
        curves,
        run_facts,
        added_features(records),
        figures,
        final_iteration(rows),
        proposal_bases(records),
        use,
        attempts_that_failed(records),
        headline.per_seed,
        {
            _protocol_title(name, described.get(name, {})): (result.table, result.per_seed)
            for name, result in others.items()
        },
        headline.beyond,
    )
    outputs[out / "index.html"] = page
    write_files(outputs)


def protocol_names(protocols: object, params_file: Path) -> list[str]:
    """params.yaml `protocols`: a list of {name, training, validate}; the first is the
    headline (Table 1 of the README), the others are reported beside it."""
    if (
        not isinstance(protocols, list)
        or not protocols
        or not all(isinstance(p, dict) and isinstance(p.get("name"), str) for p in protocols)
    ):
        raise AlgaeError(
            f"{params_file}: field 'protocols' should list protocols such as "
            "{name: ours, training: training, validate: demo-compare}, got "
            f"{protocols!r}"
        )
    names = [p["name"] for p in protocols]
    if len(set(names)) != len(names):
        raise AlgaeError(f"{params_file}: field 'protocols' names a protocol twice: {names}")
    return names


@dataclass(frozen=True)
class ProtocolInputs:
    """What the report reads of one protocol: its evaluation, language-model records, plans
    per iteration and sanity reports (every group's)."""

    evaluation: list[Path]
    records: list[Path]
    optimized: list[Path]
    sanity: list[Path]


@dataclass(frozen=True)
class ProtocolResults:
    """One protocol's Table 1 (with the ceiling where sanity reports were given), curves and
    seed-by-seed view, and the rows and records they come from."""

    rows: list[dict]
    records: list[dict]
    table: dict
    curves: dict
    per_seed: dict
    ceilings: dict
    #: Table 1's layout for the scenarios whose preference holds a term written as code
    beyond: dict

    def metrics(self) -> dict:
        return {
            "table1": self.table,
            "beyond_vocabulary": self.beyond,
            "per_seed": self.per_seed,
            "iterative": {
                column: {method: [p["mean"] for p in points] for method, points in curves.items()}
                for column, curves in self.curves.items()
            },
        }


def _protocol_results(given: ProtocolInputs, domain_order: list[str]) -> ProtocolResults:
    rows = [r for path in given.evaluation for r in read_artifact(path, EVALUATION).to_pylist()]
    records = [r for path in given.records for r in read_artifact(path, LM_RECORDS).to_pylist()]
    several_missing = {(r["domain"], r["scenario"]) for r in rows if r["iterative"]}
    table, beyond = split_tables(rows, domain_order)
    ceilings = _joined_sanity(given.sanity)
    per_seed = seed_by_seed(rows, ceilings, table.get("ALGAE", {}).keys())
    if ceilings:
        table = with_ceiling(table, ceilings)
        beyond = with_ceiling(beyond, ceilings) if beyond else beyond
    return ProtocolResults(
        rows, records, table, iterative(rows, several_missing), per_seed, ceilings, beyond
    )


@dataclass(frozen=True)
class GroupInputs:
    """What the report reads of each group, where the pipeline (dvc.yaml) writes it."""

    evaluation: list[Path]
    records: list[Path]
    demos: list[Path]
    optimized: list[Path]
    sanity: list[Path]
    queries: list[Path]


def group_inputs(
    data: Path, groups: list[str], fits: int, rounds: int, protocol: str
) -> GroupInputs:
    """The report's inputs for every group under one protocol (data/<group>/<protocol>/):
    ALGAE's iterations 0..fits-1 (propose and synthesize run in all but the last), and the
    group's demonstrations and the queries of its rounds of asking; a group whose files are
    missing is named."""
    found = GroupInputs([], [], [], [], [], [])
    for group in groups:
        folder = data / group / protocol
        if not (folder / "evaluation.parquet").exists():
            raise AlgaeError(
                f"report: {folder / 'evaluation.parquet'} not found: group '{group}' of "
                f"params.yaml has not been evaluated under protocol '{protocol}' (run the "
                "pipeline: dvc repro)"
            )
        found.evaluation.append(folder / "evaluation.parquet")
        found.records.extend(record_paths(folder, fits))
        found.demos.append(data / group / "demos")
        found.optimized.extend(folder / f"iter-{k}" / "optimized.parquet" for k in range(fits))
        found.sanity.append(folder / "sanity.json")
        found.queries.extend(data / group / f"queries-{r}.parquet" for r in range(rounds))
    return found


def _joined_sanity(paths: list[Path]) -> dict:
    """The groups' sanity reports as one ({domain: ...}; a domain belongs to one group)."""
    joined: dict = {}
    for path in paths:
        for domain, entry in read_mapping(path, "sanity report").items():
            if domain in joined:
                raise AlgaeError(f"{path}: domain '{domain}' is in another sanity report too")
            joined[domain] = entry
    return joined


def queries_per_column(rows: list[dict], queries: list[dict]) -> dict:
    """{"Domain/Scenario": {"runs": seeds evaluated, "asked": runs that asked for at least one
    more demonstration, "queries": demonstrations asked for, "per_run": queries / runs}} for
    every column of the evaluation."""
    runs: dict[str, set] = {}
    for r in rows:
        runs.setdefault(f"{r['domain']}/{r['scenario']}", set()).add(r["seed"])
    asked: dict[str, list] = {}
    for q in queries:
        asked.setdefault(f"{q['domain']}/{q['scenario']}", []).append(q["seed"])
    return {
        column: {
            "runs": len(seeds),
            "asked": len(set(asked.get(column, ()))),
            "queries": len(asked.get(column, ())),
            "per_run": round(len(asked.get(column, ())) / len(seeds), 4),
        }
        for column, seeds in runs.items()
    }


def _protocol_title(name: str, protocol: dict) -> str:
    """A protocol in words: the demonstrations every row is fitted on and the judge."""
    training = protocol.get("training", "")
    data = (
        "the demonstrations given in the training scene"
        if training == "demos"
        else f"the `{training}` folder's demonstrations (those asked for included)"
    )
    judge = protocol.get("validate", "")
    return f"protocol `{name}`: every row fitted on {data}; validation `{judge}`"


def _table_page(made: dict[str, tuple[dict, ProtocolResults]], asked: dict) -> str:
    """Table 1 under each protocol, the headline (params.yaml's first) first."""
    parts = ["# Table 1: normalized true reward under test-time shifts\n"]
    for k, (name, (protocol, result)) in enumerate(made.items()):
        last = final_iteration(result.rows)
        ceiling = (
            f" {CEILING}: IRL on the hidden true features from the same demonstrations "
            "(`reports/sanity.json` for the headline), the most any feature learner can reach "
            "with them; the last row is ALGAE's mean minus it."
            if CEILING in result.table
            else ""
        )
        title = _protocol_title(name, protocol)
        heading = "The headline" if k == 0 else "Beside it"
        parts.append(
            f"## {heading}: {title}\n\n{TABLE1_CAPTION} {handover_caption(last)}{ceiling} "
            "Produced by `algae report` from the evaluation.\n\n"
            + (table1_markdown(result.table) if result.table else "")
        )
        if k == 0:
            parts.append(_queries_line(asked))
        if result.beyond:
            parts.append(
                f"### {BEYOND_TITLE}, {title}\n\n{BEYOND_CAPTION}\n\n"
                + table1_markdown(result.beyond)
            )
    return "\n".join(parts)


def _queries_line(asked: dict) -> str:
    """How many more demonstrations each column asked for (params.yaml: queries)."""
    if not asked:
        return ""
    cells = ", ".join(f"{c} {a['queries']}/{a['runs']}" for c, a in asked.items())
    total = sum(a["queries"] for a in asked.values()) / sum(a["runs"] for a in asked.values())
    return (
        "\nDemonstrations asked for where the evidence tied (at most one per round of "
        f"`queries.rounds` in params.yaml), per column over its runs: {cells}; {total:.2f} per "
        "run overall.\n"
    )


def _iterative_csv(curves: dict) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["scenario", "method", "iteration", "mean", "se"])
    for column, by_method in curves.items():
        for method, points in by_method.items():
            for k, p in enumerate(points):
                writer.writerow([column, method, k, p["mean"], p["se"]])
    return buffer.getvalue()


def _training_figures(
    demos_dirs, optimized, rows, folder: Path, drawings: list[tuple[Path, Callable[[], object]]]
) -> list[Figure]:
    """The demonstration beside each iteration's plan per training scene, added to `drawings`
    (where each goes, and how to draw it); returns their entries for the HTML page."""
    from algae.figures import training_scene_figure

    read = [read_demos(demos_dir) for demos_dir in demos_dirs]
    every_scene = {key: by_id for scenes, _ in read for key, by_id in scenes.items()}
    plans_by_iteration = [read_plans(p, every_scene, complete=False) for p in optimized]
    score = {
        (r["domain"], r["scenario"], r["seed"], r["iteration"]): r["normalized_reward"]
        for r in rows
        if r["method"] == "ALGAE" and r["split"] == "train"
    }
    made = []
    for scenes, demos in read:
        for key, by_id in scenes.items():
            iterations = [p[key] for p in plans_by_iteration if key in p]
            plans = [next(iter(plan.values())) for plan in iterations]
            scores = [score.get((*key, k), float("nan")) for k in range(len(plans))]
            demo = demos[key][contrast_demo(len(demos[key]), key[2], 0, key[1])]
            captions = [f"reward {score:.2f}" for score in scores]
            name = f"train_{key[0]}_{key[1].replace('+', '_')}_seed{key[2]}.png"
            draw = partial(training_scene_figure, by_id["train"], demo, plans, captions)
            drawings.append((folder / name, draw))
            made.append(Figure(f"{folder.name}/{name}", f"{key[0]}/{key[1]}", key[2]))
    return made


def _drawn(
    drawings: list[tuple[Path, Callable[[], object]]], workers: Workers
) -> dict[Path, bytes]:
    """Every figure drawn and encoded as PNG, on `workers` processes (matplotlib and PyBullet's
    renderer take most of the report's time; each figure is drawn alone, so the bytes are a
    serial run's)."""
    from algae.figures import png_bytes

    pngs = each_unit(
        [draw for _, draw in drawings], lambda draw: png_bytes(draw()), "report", "figure", workers
    )
    return {path: png for (path, _), png in zip(drawings, pngs, strict=True)}
