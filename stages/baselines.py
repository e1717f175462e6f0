"""baselines: the rewards of Full-State, LM-Feature and LM-Reward (Random needs none)."""

from __future__ import annotations

from pathlib import Path

import typer

from algae.artifact_rows import key_columns, lm_record_row
from algae.artifacts import LM_RECORDS, METHOD_REWARDS, build_table, write_artifacts
from algae.baselines import full_state, lm_feature, lm_reward
from algae.domains import domain_for
from algae.lm.factory import make_session
from algae.params import number
from stages.shared.reading import read_asked, read_demos
from stages.shared.running import asked_backend, clear_errors, each_run, provenance, report_lm_use
from stages.shared.settings import (
    PARAMS_OPTION,
    configure_sandbox,
    initial_features,
    load_params,
    workers_of,
)


@clear_errors
def baselines(
    demos_dir: Path = typer.Option(..., "--demos", help="The collect-demos output folder."),
    out: Path = typer.Option(..., help="Output method-rewards file."),
    records: Path = typer.Option(..., help="Output LM records file."),
    prompts: Path = typer.Option(Path("prompts"), help="The prompt templates folder."),
    params_file: Path = PARAMS_OPTION,
) -> None:
    """Fit or ask for each baseline's reward in every training scene, with ALGAE's backend,
    on the folder's demonstrations, those given where the learner asked included."""
    params = load_params(params_file, "lm", "sandbox", "irl.l2", "features.initial")
    configure_sandbox(params["sandbox"])
    scenes, demos = read_demos(demos_dir)
    asked = read_asked(demos_dir, scenes)
    initial = initial_features(params, params_file)
    l2 = number(params, "irl.l2", params_file, at_least=0)
    session = make_session(params["lm"], "baselines")

    def fit_or_ask(run: tuple) -> dict:
        key, by_id = run
        train = by_id["train"]
        describe = domain_for(train.kind).describe
        return {
            "Full-State": full_state(train, demos[key], l2, asked[key]),
            "LM-Feature": lm_feature(
                session,
                prompts,
                train,
                demos[key],
                initial,
                [describe(s) for s in initial],
                l2,
                asked[key],
            ),
            "LM-Reward": lm_reward(session, prompts, train),
        }

    reward_rows, record_rows = [], []
    per_run = each_run(session, scenes.items(), fit_or_ask, "baselines", workers_of(params_file))
    for key, methods in zip(scenes, per_run, strict=True):
        for method, reward in methods.items():
            for spec, description, weight in zip(
                reward.features, reward.descriptions, reward.weights, strict=True
            ):
                reward_rows.append(
                    {
                        **key_columns(key),
                        "method": method,
                        "feature": spec.name,
                        "spec": spec.to_json(),
                        "description": description,
                        "weight": float(weight),
                    }
                )
            for query, outcome in reward.outcomes:
                record_rows.append(
                    lm_record_row(key, -1, f"{method}:{query}", outcome, session.backend.identity)
                )
    report_lm_use("baselines", session, record_rows)
    prov = provenance(
        "baselines", next(iter(scenes))[0], params, backend=asked_backend(session, record_rows)
    )
    write_artifacts(
        [
            (out, METHOD_REWARDS, build_table(METHOD_REWARDS, reward_rows), prov),
            (records, LM_RECORDS, build_table(LM_RECORDS, record_rows), prov),
        ]
    )
