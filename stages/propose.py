"""propose: ask the language model for the one feature the current reward is missing."""

from __future__ import annotations

from pathlib import Path

import typer

from algae.artifact_rows import lm_record_row
from algae.artifacts import (
    LM_RECORDS,
    VERDICTS,
    WEIGHTS,
    build_table,
    group_rows,
    read_artifact,
    write_artifact,
)
from algae.lm.factory import make_session
from algae.lm.queries import SKIPPED, Outcome, propose_feature
from algae.params import number
from algae.protocol import contrast_demo, contrast_scene
from stages.shared.reading import (
    demonstrated,
    prefetch_training_features,
    read_asked,
    read_demos,
    read_plans,
    read_rewards,
)
from stages.shared.running import asked_backend, clear_errors, each_run, provenance, report_lm_use
from stages.shared.settings import PARAMS_OPTION, configure_sandbox, load_params, workers_of


@clear_errors
def propose(
    demos_dir: Path = typer.Option(..., "--demos", help="The collect-demos output folder."),
    weights: Path = typer.Option(..., help="This iteration's fit-irl weights (known features)."),
    optimized: Path = typer.Option(..., help="This iteration's optimized trajectories."),
    verdicts: Path | None = typer.Option(
        None, help="This iteration's verdicts; scenarios that passed are not asked again."
    ),
    iteration: int = typer.Option(
        0, min=0, help="ALGAE iteration; picks the contrast demonstration."
    ),
    out: Path = typer.Option(..., help="Output LM records file."),
    prompts: Path = typer.Option(Path("prompts"), help="The prompt templates folder."),
    params_file: Path = PARAMS_OPTION,
) -> None:
    """Show the model one demonstration beside the current best trajectory; get ONE feature.

    The contrast is made in the training scene, or, where the plan passed there but the user
    judged it worse than their own in a scene they were asked in, in the first such scene: a
    person shows the plan where it went wrong. The other scenes' demonstrations count in the
    evidence all the same."""
    params = load_params(params_file, "lm", "irl.l2", "sandbox")
    configure_sandbox(params["sandbox"])
    scenes, demos = read_demos(demos_dir)
    asked = read_asked(demos_dir, scenes)
    learned = read_rewards(weights, WEIGHTS, scenes)
    plans = read_plans(optimized, scenes)
    failed_in = _failed_scenes(verdicts)
    passed = {key for key, failed in failed_in.items() if not failed}
    session = make_session(params["lm"], "propose")
    open_runs = {key: by_id for key, by_id in scenes.items() if key not in passed}
    prefetch_training_features(open_runs, {key: learned[key].features for key in open_runs})

    def ask(run: tuple) -> dict:
        key, _ = run
        if key in passed:
            outcome = Outcome(SKIPPED, "validated: the reward already explains the demonstrations")
        else:
            given = demonstrated(key, scenes, demos, asked)
            failed = failed_in.get(key, {"train"})
            shown = contrast_scene([scene.scene_id in failed for scene, _ in given])
            scene, scene_demos = given[shown]
            reward = learned[key]
            outcome = propose_feature(
                session,
                prompts,
                scene,
                scene_demos,
                contrast_demo(len(scene_demos), key[2], iteration, key[1]),
                plans[key][scene.scene_id],
                reward.features,
                reward.descriptions,
                number(params, "irl.l2", params_file, at_least=0),
                [g for i, g in enumerate(given) if i != shown],
            )
        return lm_record_row(key, iteration, "propose", outcome, session.backend.identity)

    stage, workers = f"propose (iteration {iteration})", workers_of(params_file)
    rows = each_run(session, scenes.items(), ask, stage, workers)
    report_lm_use("propose", session, rows)
    prov = provenance(
        "propose",
        next(iter(scenes))[0],
        params,
        inputs=[weights, optimized],
        backend=asked_backend(session, rows),
    )
    write_artifact(out, LM_RECORDS, build_table(LM_RECORDS, rows), prov)


def _failed_scenes(verdicts: Path | None) -> dict:
    """Per (domain, scenario, seed), the scene_ids whose plan the user judged worse than
    their own demonstrations (empty where every scene passed); {} without verdicts."""
    if verdicts is None:
        return {}
    failed: dict = {}
    for key, rows in group_rows(
        read_artifact(verdicts, VERDICTS), ("domain", "scenario", "seed")
    ).items():
        failed[key] = {r["scene_id"] for r in rows if not r["passed"]}
    return failed
