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
from algae.protocol import contrast_demo
from stages.shared.reading import (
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
    """Show the model one demonstration beside the current best trajectory; get ONE feature."""
    params = load_params(params_file, "lm", "irl.l2", "sandbox")
    configure_sandbox(params["sandbox"])
    scenes, demos = read_demos(demos_dir)
    asked = read_asked(demos_dir, scenes)
    learned = read_rewards(weights, WEIGHTS, scenes)
    plans = read_plans(optimized, scenes)
    passed = set()
    if verdicts is not None:
        for key, rows in group_rows(
            read_artifact(verdicts, VERDICTS), ("domain", "scenario", "seed")
        ).items():
            if all(r["passed"] for r in rows):
                passed.add(key)
    session = make_session(params["lm"], "propose")
    open_runs = {key: by_id for key, by_id in scenes.items() if key not in passed}
    prefetch_training_features(open_runs, {key: learned[key].features for key in open_runs})

    def ask(run: tuple) -> dict:
        key, by_id = run
        if key in passed:
            outcome = Outcome(SKIPPED, "validated: the reward already explains the demonstrations")
        else:
            (best,) = plans[key].values()
            reward = learned[key]
            outcome = propose_feature(
                session,
                prompts,
                by_id["train"],
                demos[key],
                contrast_demo(len(demos[key]), key[2], iteration, key[1]),
                best,
                reward.features,
                reward.descriptions,
                number(params, "irl.l2", params_file, at_least=0),
                asked[key],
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
