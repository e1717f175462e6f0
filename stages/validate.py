"""validate: whether each optimized trajectory explains the demonstrations (oracle mode)."""

from __future__ import annotations

from pathlib import Path

import typer

from algae.algorithm import validate_demo_rank
from algae.artifact_rows import key_columns
from algae.artifacts import (
    ORACLE_MODES,
    TRUE_REWARD,
    VALIDATION,
    VALIDATION_MODES,
    VERDICTS,
    WEIGHTS,
    build_table,
    group_rows,
    read_artifact,
    write_artifacts,
)
from algae.errors import AlgaeError
from algae.params import number
from algae.user.oracle import Judge
from stages.shared.reading import prefetch_training_features, read_demos, read_plans, read_rewards
from stages.shared.running import clear_errors, provenance
from stages.shared.settings import PARAMS_OPTION, configure_sandbox, load_params

MODES = VALIDATION_MODES


@clear_errors
def validate(
    demos_dir: Path = typer.Option(..., "--demos", help="The collect-demos output folder."),
    optimized: Path = typer.Option(..., help="The optimize output file."),
    hidden: Path | None = typer.Option(None, help="The HIDDEN true reward (oracle mode only)."),
    weights: Path | None = typer.Option(None, help="This iteration's weights (demo-rank mode)."),
    previous: Path | None = typer.Option(None, help="The previous iteration's verdicts."),
    out: Path = typer.Option(..., help="Output validation file (statistics; oracle side)."),
    verdicts: Path = typer.Option(..., help="Output verdicts file (passed only; for learners)."),
    iteration: int = typer.Option(
        0, min=0, help="ALGAE iteration; picks the contrast demonstration."
    ),
    mode: str = typer.Option(
        ...,
        help="demo-compare | oracle-optimum | oracle | demo-rank (the pipeline's protocols in "
        "params.yaml name theirs; a recording: demo-rank).",
    ),
    params_file: Path = PARAMS_OPTION,
) -> None:
    """Whether the optimized trajectory explains the demonstrations, by --mode:

    demo-compare: the plan's hidden reward falls short of the median demonstration's by at most
    tolerance (the reward scaled to [0, 1] over the set);
    oracle-optimum: ‖φ*(τ_opt) − φ*(τ*)‖ < epsilon, τ* the best of the planner's set under the
    hidden reward, true features scaled to [0, 1] over the set;
    oracle (the paper's): ‖φ*(τ_opt) − φ*(τ_H)‖ < epsilon, τ_H a sampled demonstration;
    demo-rank: every demonstration lies within the top rank_fraction of the set under the
    learned reward (needs no hidden reward). A scenario that passed before stays passed.
    """
    keys = ("validate.epsilon", "validate.rank_fraction", "sandbox")
    params = load_params(params_file, *keys)
    configure_sandbox(params["sandbox"])
    params["validate.mode"] = mode  # the provenance's params hash records the mode that ran
    if mode not in MODES:
        raise AlgaeError(f"validate: --mode is '{mode}', expected one of {MODES}")
    oracle = mode in ORACLE_MODES
    if mode == "demo-compare":
        params.update(load_params(params_file, "validate.tolerance"))
        threshold = number(params, "validate.tolerance", params_file, at_least=0)
    elif oracle:
        threshold = number(params, "validate.epsilon", params_file, at_least=0)
    else:
        threshold = number(params, "validate.rank_fraction", params_file, at_least=0, at_most=1)
    needed = hidden if oracle else weights
    if needed is None:
        flag = "--hidden" if oracle else "--weights"
        raise AlgaeError(f"validate: mode '{mode}' needs {flag}")
    scenes, demos = read_demos(demos_dir)
    plans = read_plans(optimized, scenes)
    done = _passed_before(previous)
    if hidden is not None and oracle:
        truth = read_rewards(hidden, TRUE_REWARD, scenes)
    elif weights is not None:
        learned = read_rewards(weights, WEIGHTS, scenes)
        prefetch_training_features(scenes, {key: r.features for key, r in learned.items()})
    judge = Judge(mode, threshold) if oracle else None
    rows = []
    for key, by_id in scenes.items():
        (states,) = plans[key].values()
        if judge is not None:
            result = judge(by_id["train"], demos[key], states, truth[key].terms, key[2], iteration)
        else:
            reward = learned[key]
            result = validate_demo_rank(
                by_id["train"], demos[key], reward.features, reward.weights, threshold
            )
        passed = result.passed or key in done
        rows.append(
            {
                **key_columns(key),
                "mode": mode,
                "demo_id": result.demo_id,
                "distance": result.distance,
                "epsilon": threshold,
                "passed": passed,
            }
        )
    prov = provenance("validate", next(iter(scenes))[0], params, inputs=[optimized, weights])
    verdict_rows = [{k: r[k] for k in ("domain", "scenario", "seed", "passed")} for r in rows]
    write_artifacts(
        [
            (out, VALIDATION, build_table(VALIDATION, rows), prov),
            (verdicts, VERDICTS, build_table(VERDICTS, verdict_rows), prov),
        ]
    )


def _passed_before(previous: Path | None) -> set:
    if previous is None:
        return set()
    table = read_artifact(previous, VERDICTS)
    return {
        key
        for key, rows in group_rows(table, ("domain", "scenario", "seed")).items()
        if all(r["passed"] for r in rows)
    }
