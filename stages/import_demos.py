"""import-demos: a real robot's recorded demonstrations as the loop's scenes and demos."""

from __future__ import annotations

from pathlib import Path

import typer

from algae.artifact_rows import key_columns, trajectory_rows
from algae.artifacts import DEMOS, SCENES, build_table, write_artifacts
from algae.spot_recording import DOMAIN, read_scene_file, read_trajectories, recorded_scene
from stages.common import PARAMS_OPTION, clear_errors, load_params, provenance, whole_number

#: A recording is one scene given once; its rows carry seed 0 like a one-seed benchmark run.
SEED = 0


@clear_errors
def import_demos(
    trajectories: Path = typer.Option(..., help="Recorded states: CSV or Parquet (see README)."),
    scene: Path = typer.Option(
        ..., help="The scene file: task and objects with xyz (YAML or JSON)."
    ),
    demos_dir: Path = typer.Option(..., "--demos", help="Output folder: scenes and demos."),
    params_file: Path = PARAMS_OPTION,
) -> None:
    """Check a Spot recording and write it where collect-demos would write its output.

    No hidden reward comes out: a recording has none, so the loop that reads this folder
    validates with validate.mode demo-rank, and there is nothing to evaluate against.
    """
    params = load_params(params_file, "scenes.sampled_set_size")
    recorded = read_scene_file(scene)
    recording = read_trajectories(trajectories)
    size = whole_number(params, "scenes.sampled_set_size", params_file, at_least=1)
    train = recorded_scene(recorded, recording, size, str(trajectories))
    key = (DOMAIN, recorded.scenario, SEED)
    scene_rows = [
        {**key_columns(key), "scene_id": "train", "split": "train", "description": train.to_json()}
    ]
    demo_rows = [
        row
        for demo_id, states in enumerate(recording.demos)
        for row in trajectory_rows(key, "train", "demo_id", demo_id, states)
    ]
    prov = provenance("import-demos", DOMAIN, params)
    write_artifacts(
        [
            (demos_dir / "scenes.parquet", SCENES, build_table(SCENES, scene_rows), prov),
            (demos_dir / "demos.parquet", DEMOS, build_table(DEMOS, demo_rows), prov),
        ]
    )
    typer.echo(
        f"import-demos: {len(recording.demos)} demonstrations of {recorded.scenario} in a scene of "
        f"{len(recorded.objects)} objects -> {demos_dir}",
        err=True,
    )
