"""validate: whether each optimized trajectory explains the demonstrations (oracle mode)."""

from __future__ import annotations

from pathlib import Path

import typer

from algae.artifacts import (
    TRAJECTORIES,
    TRUE_REWARD,
    VALIDATION,
    build_table,
    read_artifact,
    write_artifact,
)
from algae.errors import AlgaeError
from algae.pipeline import validate_oracle
from algae.records import key_columns, require_keys, trajectories_by_key
from stages.common import (
    PARAMS_OPTION,
    clear_errors,
    load_params,
    provenance,
    read_demos,
    read_rewards,
)

MODES = ("oracle",)


@clear_errors
def validate(
    demos_dir: Path = typer.Option(..., "--demos", help="The collect-demos output folder."),
    optimized: Path = typer.Option(..., help="The optimize output file."),
    hidden: Path = typer.Option(..., help="The HIDDEN true reward (oracle mode reads it)."),
    out: Path = typer.Option(..., help="Output validation file."),
    iteration: int = typer.Option(0, help="ALGAE iteration; picks the contrast demonstration."),
    params_file: Path = PARAMS_OPTION,
) -> None:
    """Oracle: ‖φ*(τ_opt) − φ*(τ_H)‖ < ε with true features scaled to [0, 1] over the set."""
    params = load_params(params_file, "validate.mode", "validate.epsilon")
    mode, epsilon = params["validate.mode"], float(params["validate.epsilon"])
    if mode not in MODES:
        raise AlgaeError(f"{params_file}: validate.mode is '{mode}', expected one of {MODES}")
    scenes, demos = read_demos(demos_dir)
    plans = trajectories_by_key(read_artifact(optimized, TRAJECTORIES), str(optimized))
    require_keys(scenes, plans, str(optimized), "optimized trajectory")
    truth = read_rewards(hidden, TRUE_REWARD, scenes)
    rows = []
    for key, by_id in scenes.items():
        (states,) = plans[key].values()
        result = validate_oracle(
            by_id["train"], demos[key], states, truth[key].features, epsilon, key[2], iteration
        )
        rows.append(
            {
                **key_columns(key),
                "mode": mode,
                "demo_id": result.demo_id,
                "distance": result.distance,
                "epsilon": epsilon,
                "passed": result.passed,
            }
        )
    prov = provenance("validate", next(iter(scenes))[0], params)
    write_artifact(out, VALIDATION, build_table(VALIDATION, rows), prov)
