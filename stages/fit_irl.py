"""fit-irl: MaxEnt IRL weights for the current feature set, per scenario and seed."""

from __future__ import annotations

from pathlib import Path

import typer

from algae.algorithm import fit
from algae.artifact_rows import reward_rows
from algae.artifacts import FEATURES, WEIGHTS, build_table, write_artifact
from algae.domains import domain_for
from algae.params import number
from stages.shared.reading import prefetch_training_features, read_asked, read_demos, read_rewards
from stages.shared.running import clear_errors, each_unit, provenance
from stages.shared.settings import (
    PARAMS_OPTION,
    configure_sandbox,
    initial_features,
    load_params,
    workers_of,
)


@clear_errors
def fit_irl(
    demos_dir: Path = typer.Option(..., "--demos", help="The collect-demos output folder."),
    out: Path = typer.Option(..., help="Output weights file."),
    features: Path | None = typer.Option(
        None, help="A features file (from synthesize); default: features.initial in params."
    ),
    params_file: Path = PARAMS_OPTION,
) -> None:
    """Fit θ = argmax Σ log p(τ_demo | θ) over the training scene's trajectory set (and, where
    the learner asked for a demonstration in another scene, over that scene's set too)."""
    params = load_params(params_file, "irl.l2", "features.initial", "sandbox")
    configure_sandbox(params["sandbox"])
    scenes, demos = read_demos(demos_dir)
    asked = read_asked(demos_dir, scenes)
    if features is None:
        initial = tuple(initial_features(params, params_file))
        feature_sets = {key: initial for key in scenes}
    else:
        learned = read_rewards(features, FEATURES, scenes)
        feature_sets = {key: learned[key].features for key in scenes}
    prefetch_training_features(scenes, feature_sets)
    l2 = number(params, "irl.l2", params_file, at_least=0)

    def fit_run(run: tuple) -> list[dict]:
        key, by_id = run
        train, specs = by_id["train"], feature_sets[key]
        describe = domain_for(train.kind).describe
        result = fit(train, demos[key], specs, l2, asked[key])
        return reward_rows(
            key,
            specs,
            result.weights,
            description=tuple(describe(s) for s in specs),
            log_likelihood=result.log_likelihood,
            converged=result.converged,
        )

    per_run = each_unit(scenes.items(), fit_run, "fit-irl", "run", workers_of(params_file))
    rows = [row for run_rows in per_run for row in run_rows]
    prov = provenance("fit-irl", _domain_of(scenes), params, inputs=[features])
    write_artifact(out, WEIGHTS, build_table(WEIGHTS, rows), prov)


def _domain_of(scenes) -> str:
    return next(iter(scenes))[0]
