"""evaluate: normalized true reward of every method in every test scene (oracle stage)."""

from __future__ import annotations

from pathlib import Path

import typer

from algae.artifact_rows import key_columns, require_keys, scenes_by_key
from algae.artifacts import (
    EVALUATION,
    METHOD_REWARDS,
    SCENES,
    TRUE_REWARD,
    VALIDATION,
    WEIGHTS,
    build_table,
    group_rows,
    read_artifact,
    write_artifact,
)
from algae.errors import AlgaeError
from algae.features.spec import AUTHORED, FeatureSpec
from algae.protocol import chosen_iteration
from algae.refine import Refinement
from algae.user.evaluation import Reward, evaluate_scene, prefetch_code_features
from stages.shared.reading import read_demos, read_rewards
from stages.shared.running import clear_errors, each_unit, provenance
from stages.shared.settings import PARAMS_OPTION, configure_sandbox, load_params, workers_of


@clear_errors
def evaluate(
    demos_dir: Path = typer.Option(..., "--demos", help="The collect-demos output folder."),
    hidden: Path = typer.Option(..., help="The HIDDEN true reward (evaluation scores with it)."),
    test_scenes: Path = typer.Option(..., help="The HIDDEN test scenes."),
    weights: list[Path] = typer.Option(
        ..., help="ALGAE's weights, one file per iteration, in order."
    ),
    validation: list[Path] = typer.Option(
        ..., help="validate's outputs, one file per iteration, in order (as --weights)."
    ),
    baselines: Path = typer.Option(..., help="The baselines' method-rewards file."),
    out: Path = typer.Option(..., help="Output evaluation file."),
    params_file: Path = PARAMS_OPTION,
) -> None:
    """Optimize each learned reward in each training and test scene; score with R*.

    ALGAE is scored after every iteration; column `final` marks what each method hands over:
    every baseline's reward, and ALGAE's at the iteration the validations choose (the last
    where the plan validated, else the one whose plan the user judged closest to their own:
    algae.protocol.chosen_iteration)."""
    params = load_params(params_file, "sandbox", "planning")
    configure_sandbox(params["sandbox"])
    refinement = Refinement.from_params(params["planning"], f"{params_file}: planning")
    scenes, _ = read_demos(demos_dir)
    tests = scenes_by_key(read_artifact(test_scenes, SCENES), str(test_scenes))
    require_keys(scenes, tests, str(test_scenes), "test scenes")
    for key, by_id in scenes.items():
        by_id.update(tests[key])
    truth = read_rewards(hidden, TRUE_REWARD, scenes)
    iterative = {
        key
        for key, rows in group_rows(
            read_artifact(hidden, TRUE_REWARD), ("domain", "scenario", "seed")
        ).items()
        if rows[0]["iterative"]
    }
    authored = {
        key for key, reward in truth.items() if any(s.kind == AUTHORED for s in reward.features)
    }
    per_iteration = [read_rewards(path, WEIGHTS, scenes) for path in weights]
    chosen = _chosen_iterations(validation, weights, scenes)
    table = read_artifact(baselines, METHOD_REWARDS)
    by_method = group_rows(table, ("domain", "scenario", "seed", "method"))
    rewards_of = {}
    for key in scenes:
        rewards = [
            Reward("ALGAE", k, learned[key].features, learned[key].weights)
            for k, learned in enumerate(per_iteration)
        ]
        for method in ("Full-State", "LM-Feature", "LM-Reward"):
            rows = by_method.get((*key, method), [])
            if not rows and method != "LM-Reward":
                raise AlgaeError(f"{baselines}: no {method} reward for {key[1]}/seed {key[2]}")
            if not rows:  # the model gave no usable feature: nothing to optimize, a random pick
                rewards.append(Reward(method, -1, None, None))
                continue
            specs = tuple(_spec(r, baselines) for r in rows)
            rewards.append(Reward(method, -1, specs, _weights(rows)))
        rewards.append(Reward("Random", -1, None, None))
        rewards_of[key] = rewards
    require_keys(scenes, {k[:3] for k in by_method}, str(baselines), "baseline rewards")

    def evaluate_run(run: tuple) -> list[dict]:
        # One run at a time per worker: its sets stay in the domain's cache while every
        # method is scored on them, and only its states are held at once.
        key, by_id = run
        label = f"{key[0]}/{key[1]}/seed {key[2]}"
        prefetch_code_features([(label, rewards_of[key], list(by_id.values()))])
        true = truth[key].terms
        return [
            {
                **key_columns(key),
                **score.__dict__,
                "iterative": key in iterative,
                "authored": key in authored,
                "final": score.method != "ALGAE" or score.iteration == chosen[key],
            }
            for scene in by_id.values()
            if scene.split != "query"
            for score in evaluate_scene(scene, true, rewards_of[key], key[2], refinement)
        ]

    workers = workers_of(params_file)
    per_run = each_unit(scenes.items(), evaluate_run, "evaluate", "run", workers)
    rows = [row for run_rows in per_run for row in run_rows]
    prov = provenance(
        "evaluate", next(iter(scenes))[0], params, inputs=[*weights, *validation, baselines]
    )
    write_artifact(out, EVALUATION, build_table(EVALUATION, rows), prov)


def _chosen_iterations(validation: list[Path], weights: list[Path], scenes) -> dict:
    """Per (domain, scenario, seed), the iteration whose reward ALGAE hands over, from the
    validations of iterations 0..K (one file each, in --weights' order)."""
    if len(validation) != len(weights):
        raise AlgaeError(
            f"evaluate: {len(weights)} --weights files but {len(validation)} --validation "
            "files; give one of each per iteration, in order"
        )
    checks: dict = {key: [] for key in scenes}
    for path in validation:
        grouped = group_rows(read_artifact(path, VALIDATION), ("domain", "scenario", "seed"))
        require_keys(scenes, grouped, str(path), "validation")
        for key in scenes:
            (row,) = grouped[key]  # one per run: read_artifact refuses a repeated key
            checks[key].append((bool(row["passed"]), float(row["distance"])))
    return {key: chosen_iteration(per_iteration) for key, per_iteration in checks.items()}


def _weights(rows):
    import numpy as np

    return np.array([r["weight"] for r in rows], dtype=float)


def _spec(row: dict, where: Path) -> FeatureSpec:
    try:
        spec = FeatureSpec.from_json(row["spec"])
    except (ValueError, AlgaeError) as exc:
        raise AlgaeError(f"{where}: column 'spec' of {row['feature']}: {exc}") from None
    if spec.kind == AUTHORED:  # the hidden reward's own kind: never a baseline's
        raise AlgaeError(
            f"{where}: column 'spec' of {row['feature']}: a baseline's feature is of kind "
            "authored, which only a hidden true reward may hold"
        )
    return spec
