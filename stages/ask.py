"""ask: where the evidence cannot decide between two features, choose a scene to ask in."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import typer

from algae.artifact_rows import key_columns
from algae.artifacts import QUERIES, build_table, write_artifact
from algae.asking import choose_query_scene, find_tie
from algae.features.candidates import Training
from algae.params import flag, number, whole_number
from algae.protocol import run_stream
from stages.shared.reading import read_asked, read_demos
from stages.shared.running import clear_errors, each_unit, provenance
from stages.shared.settings import PARAMS_OPTION, initial_features, load_params, workers_of


@clear_errors
def ask(
    demos_dir: Path = typer.Option(..., "--demos", help="The collect-demos output folder."),
    out: Path = typer.Option(..., help="Output queries file (one row per run that asks)."),
    params_file: Path = PARAMS_OPTION,
) -> None:
    """Per scenario and seed: rank the candidate features by held-out evidence with the
    initial features known, over the demonstrations and any answers to earlier rounds of
    asking (a --demos folder that answer wrote); where the best leads the best of another
    family by less than `queries.margin` nats or less than `queries.standard_errors` standard
    errors of that lead over the held-out demonstrations, pick the scene (of
    `queries.candidate_scenes` the domain draws) where a demonstration tells most about which
    of the close candidates is right, if it tells more than `queries.min_information` nats.
    A learning stage: it reads no hidden reward."""
    keys = (
        "queries.enabled",
        "queries.margin",
        "queries.standard_errors",
        "queries.min_information",
        "queries.candidate_scenes",
        "irl.l2",
    )
    params = load_params(params_file, *keys, "features.initial")
    scenes, demos = read_demos(demos_dir)
    asked = read_asked(demos_dir, scenes)
    known = initial_features(params, params_file)
    margin = number(params, "queries.margin", params_file, at_least=0)
    standard_errors = number(params, "queries.standard_errors", params_file, at_least=0)
    min_information = number(params, "queries.min_information", params_file, at_least=0)
    draws = whole_number(params, "queries.candidate_scenes", params_file, at_least=1)
    l2 = number(params, "irl.l2", params_file, at_least=0)

    def query_of(run: tuple) -> dict | None:
        """The run's query row, or None where it has no tie or no scene tells it apart."""
        key, by_id = run
        training = Training.of([(by_id["train"], demos[key]), *asked[key]])
        tie = find_tie(training, known, l2, margin, standard_errors)
        if tie is None:
            return None
        round_ = len(asked[key])  # the scenes asked in before: this round's number
        rng, scene_id = query_stream(key, round_), f"query-{round_}"
        chosen = choose_query_scene(training, known, tie, l2, rng, draws, scene_id, min_information)
        if chosen is None:
            return None
        return {
            **key_columns(key),
            "scene_id": chosen.scene.scene_id,
            "description": chosen.scene.to_json(),
            "best": tie.best.spec.name,
            "rival": tie.rival.spec.name,
            "margin": round(tie.margin, 6),
            "standard_error": round(tie.standard_error, 6),
            "contenders": json.dumps([c.spec.name for c in tie.contenders]),
            "information": round(chosen.information, 6),
            "plans": json.dumps(list(chosen.plans)),
        }

    rows = []
    if flag(params, "queries.enabled", params_file):
        workers = workers_of(params_file)
        queries = each_unit(scenes.items(), query_of, "ask", "run", workers)
        rows = [row for row in queries if row is not None]
    typer.echo(f"ask: {len(rows)} of {len(scenes)} runs ask for one more demonstration", err=True)
    prov = provenance("ask", next(iter(scenes))[0], params)
    write_artifact(out, QUERIES, build_table(QUERIES, rows), prov)


def query_stream(key: tuple[str, str, int], round_: int) -> np.random.Generator:
    """The random stream that draws a run's candidate query scenes in one round of asking,
    apart from every other."""
    domain, scenario, seed = key
    return run_stream(seed, domain, scenario, 2, round_)
