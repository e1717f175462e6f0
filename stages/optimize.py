"""optimize: the best trajectory in each training scene under the learned reward."""

from __future__ import annotations

from pathlib import Path

import typer

from algae.algorithm import optimize as plan
from algae.artifact_rows import trajectory_rows
from algae.artifacts import TRAJECTORIES, WEIGHTS, build_table, write_artifact
from algae.refine import Refinement
from stages.shared.reading import prefetch_training_features, read_demos, read_rewards
from stages.shared.running import clear_errors, each_unit, provenance
from stages.shared.settings import PARAMS_OPTION, configure_sandbox, load_params, workers_of


@clear_errors
def optimize(
    demos_dir: Path = typer.Option(..., "--demos", help="The collect-demos output folder."),
    weights: Path = typer.Option(..., help="The fit-irl weights file."),
    out: Path = typer.Option(..., help="Output trajectories file."),
    params_file: Path = PARAMS_OPTION,
) -> None:
    """τ = argmax_τ θᵀφ(τ) over each training scene's trajectory set (a sampled set without
    the demonstrations), refined beyond it when planning.refine is on (traj_index -1 for a plan
    that left the set)."""
    params = load_params(params_file, "sandbox", "planning")
    configure_sandbox(params["sandbox"])
    refinement = Refinement.from_params(params["planning"], f"{params_file}: planning")
    scenes, demos = read_demos(demos_dir)
    learned = read_rewards(weights, WEIGHTS, scenes)
    prefetch_training_features(scenes, {key: r.features for key, r in learned.items()})

    def plan_run(run: tuple) -> list[dict]:
        key, by_id = run
        reward = learned[key]
        best = plan(by_id["train"], reward.features, reward.weights, refinement, demos[key])
        return trajectory_rows(
            key, "train", "traj_index", best.index, best.states, learned_reward=best.learned_reward
        )

    per_run = each_unit(scenes.items(), plan_run, "optimize", "run", workers_of(params_file))
    rows = [row for run_rows in per_run for row in run_rows]
    prov = provenance("optimize", next(iter(scenes))[0], params, inputs=[weights])
    write_artifact(out, TRAJECTORIES, build_table(TRAJECTORIES, rows), prov)
