"""synthesize: get the proposed feature's code, check it, and extend the feature set."""

from __future__ import annotations

from pathlib import Path

import typer

from algae.algorithm import already_known
from algae.artifact_rows import feature_rows, lm_record_row
from algae.artifacts import (
    FEATURES,
    LM_RECORDS,
    WEIGHTS,
    build_table,
    group_rows,
    read_artifact,
    write_artifacts,
)
from algae.errors import AlgaeError
from algae.lm.factory import make_session
from algae.lm.queries import ACCEPTED, SKIPPED, Outcome, synthesize_feature
from stages.shared.reading import read_demos, read_rewards
from stages.shared.running import asked_backend, clear_errors, each_run, provenance, report_lm_use
from stages.shared.settings import PARAMS_OPTION, configure_sandbox, load_params, workers_of


@clear_errors
def synthesize(
    demos_dir: Path = typer.Option(..., "--demos", help="The collect-demos output folder."),
    proposals: Path = typer.Option(..., help="This iteration's propose records."),
    weights: Path = typer.Option(..., help="This iteration's weights (the known features)."),
    features_in: Path | None = typer.Option(
        None, "--features-in", help="This iteration's features file (keeps when each was added)."
    ),
    features_out: Path = typer.Option(..., "--features-out", help="Output: the next feature set."),
    out: Path = typer.Option(..., help="Output LM records file."),
    iteration: int = typer.Option(0, min=0, help="ALGAE iteration."),
    prompts: Path = typer.Option(Path("prompts"), help="The prompt templates folder."),
    params_file: Path = PARAMS_OPTION,
) -> None:
    """Ask for `feature(states, scene)`, run the static checks and the sandbox, record why."""
    params = load_params(params_file, "lm", "sandbox")
    configure_sandbox(params["sandbox"])
    scenes, _ = read_demos(demos_dir)
    learned = read_rewards(weights, WEIGHTS, scenes)
    proposed = group_rows(read_artifact(proposals, LM_RECORDS), ("domain", "scenario", "seed"))
    added_in = {}
    if features_in is not None:
        table = read_artifact(features_in, FEATURES)
        for key, rows in group_rows(table, ("domain", "scenario", "seed")).items():
            added_in[key] = {r["feature"]: r["added_in"] for r in rows}
    session = make_session(params["lm"], "synthesize")
    for key in scenes:
        if key not in proposed:
            raise AlgaeError(f"{proposals}: no proposal for {key[1]}/seed {key[2]}")
        if len(proposed[key]) != 1:
            raise AlgaeError(
                f"{proposals}: {len(proposed[key])} proposals for {key[1]}/seed {key[2]}, "
                "expected one"
            )

    def ask(run: tuple) -> Outcome:
        key, by_id = run
        (proposal,) = proposed[key]
        if proposal["status"] != ACCEPTED:
            return Outcome(SKIPPED, f"no proposal to write code for ({proposal['status']})")
        return synthesize_feature(
            session, prompts, by_id["train"], proposal["name"], proposal["description"]
        )

    stage, workers = f"synthesize (iteration {iteration})", workers_of(params_file)
    outcomes = each_run(session, scenes.items(), ask, stage, workers)
    records, features = [], []
    for key, outcome in zip(scenes, outcomes, strict=True):
        reward = learned[key]
        specs, descriptions = list(reward.features), list(reward.descriptions)
        outcome = already_known(outcome, specs)
        records.append(
            lm_record_row(key, iteration, "synthesize", outcome, session.backend.identity)
        )
        added = _added_in(specs, added_in, key, features_in, weights)
        if outcome.feature is not None:
            specs.append(outcome.feature)
            descriptions.append(outcome.description)
            added.append(iteration)
        features += feature_rows(key, specs, descriptions, added)
    report_lm_use("synthesize", session, records)
    prov = provenance(
        "synthesize",
        next(iter(scenes))[0],
        params,
        inputs=[proposals, weights, features_in],
        backend=asked_backend(session, records),
    )
    write_artifacts(
        [
            (features_out, FEATURES, build_table(FEATURES, features), prov),
            (out, LM_RECORDS, build_table(LM_RECORDS, records), prov),
        ]
    )


def _added_in(specs, added_in: dict, key, features_in: Path | None, weights: Path) -> list[int]:
    """When each known feature was added, from --features-in (-1, the initial set, without
    it); the two inputs must hold the same features, i.e. come from the same iteration."""
    if features_in is None:
        return [-1] * len(specs)
    by_name = added_in.get(key)
    if by_name is None:
        raise AlgaeError(f"{features_in}: no features for {key[1]}/seed {key[2]}")
    missing = [spec.name for spec in specs if spec.name not in by_name]
    if missing or len(by_name) != len(specs):
        raise AlgaeError(
            f"{features_in}: the features of {key[1]}/seed {key[2]} ({', '.join(sorted(by_name))})"
            f" are not those of {weights} ({', '.join(s.name for s in specs)}); give both from "
            "the same iteration"
        )
    return [by_name[spec.name] for spec in specs]
