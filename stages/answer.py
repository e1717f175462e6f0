"""answer: the simulated user answers the learner's queries with one demonstration each."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import typer

from algae.artifact_rows import key_columns, trajectory_rows
from algae.artifacts import (
    DEMOS,
    QUERIES,
    SCENES,
    TRUE_REWARD,
    build_table,
    read_artifact,
    write_artifacts,
)
from algae.domains.base import Scene
from algae.errors import AlgaeError
from algae.params import number
from algae.protocol import run_stream
from algae.user.demonstrators import demonstrator_of
from algae.user.oracle import answer_query
from stages.shared.reading import read_asked, read_demos, read_rewards
from stages.shared.running import clear_errors, provenance
from stages.shared.settings import PARAMS_OPTION, load_params


@clear_errors
def answer(
    demos_dir: Path = typer.Option(..., "--demos", help="The collect-demos output folder."),
    queries: Path = typer.Option(..., help="The ask stage's queries."),
    hidden: Path = typer.Option(..., help="The HIDDEN true reward (the user demonstrates by it)."),
    out: Path = typer.Option(..., help="Output folder: the demos folder with the answers added."),
    params_file: Path = PARAMS_OPTION,
) -> None:
    """Copy the demos folder to --out with, for each query, its scene (split 'query') and one
    Boltzmann-rational demonstration in it, drawn as collect-demos draws them. An oracle stage:
    it reads the hidden reward. A real user answers with import-demos instead."""
    params = load_params(params_file, "demos.rationality", "demos.demonstrator")
    rationality = number(params, "demos.rationality", params_file, at_least=0)
    demonstrator = demonstrator_of(params, params_file)
    scenes_table = read_artifact(demos_dir / "scenes.parquet", SCENES)
    demos_table = read_artifact(demos_dir / "demos.parquet", DEMOS)
    scenes, _ = read_demos(demos_dir)  # checks the folder as every stage does
    asked_before = read_asked(demos_dir, scenes)
    truth = read_rewards(hidden, TRUE_REWARD, scenes)
    scene_rows, demo_rows = scenes_table.to_pylist(), demos_table.to_pylist()
    for row in read_artifact(queries, QUERIES).to_pylist():
        key = (row["domain"], row["scenario"], row["seed"])
        if key not in scenes:
            raise AlgaeError(f"{queries}: a query for {key[1]}/seed {key[2]}, not in {demos_dir}")
        scene = Scene.from_json(row["description"], f"{queries}: scene {row['scene_id']}")
        if scene.scene_id in scenes[key]:
            raise AlgaeError(
                f"{queries}: {key[1]}/seed {key[2]} asks in scene '{scene.scene_id}', which "
                f"{demos_dir} already holds (answer each round's queries once, on the folder "
                "its ask read)"
            )
        true = truth[key].terms
        stream = answer_stream(key, len(asked_before[key]))
        (states,) = answer_query(scene, true, rationality, stream, demonstrator)
        scene_rows.append(
            {
                **key_columns(key),
                "scene_id": scene.scene_id,
                "split": scene.split,
                "description": scene.to_json(),
            }
        )
        demo_rows += trajectory_rows(key, scene.scene_id, "demo_id", 0, states)
    prov = provenance("answer", next(iter(scenes))[0], params)
    write_artifacts(
        [
            (out / "scenes.parquet", SCENES, build_table(SCENES, scene_rows), prov),
            (out / "demos.parquet", DEMOS, build_table(DEMOS, demo_rows), prov),
        ]
    )


def answer_stream(key: tuple[str, str, int], round_: int) -> np.random.Generator:
    """The simulated user's stream for answering in one round of asking, apart from the one
    its demonstrations used."""
    domain, scenario, seed = key
    return run_stream(seed, domain, scenario, 3, round_)
