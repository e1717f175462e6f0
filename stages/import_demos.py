"""import-demos: a real robot's recorded demonstrations (a Spot's or a JACO's) as the loop's
scenes and demos."""

from __future__ import annotations

from pathlib import Path

import typer

from algae.arm_recording import DOMAIN as ARM_DOMAIN
from algae.arm_recording import read_arm_scene_file, read_arm_trajectories, recorded_arm_scene
from algae.artifact_rows import key_columns, trajectory_rows
from algae.artifacts import DEMOS, SCENES, build_table, write_artifacts
from algae.domains.arm import state_objects
from algae.domains.jaco_states import WAYPOINTS, state_vectors
from algae.errors import AlgaeError
from algae.params import whole_number
from algae.spot_recording import DOMAIN, read_scene_file, read_trajectories, recorded_scene
from stages.shared.running import clear_errors, provenance
from stages.shared.settings import PARAMS_OPTION, load_params

#: A recording is one scene given once; its rows carry seed 0 like a one-seed benchmark run.
SEED = 0


#: The robots a recording may come from.
ROBOTS = ("spot", "jaco")


@clear_errors
def import_demos(
    trajectories: Path = typer.Option(..., help="Recorded states: CSV or Parquet (see README)."),
    scene: Path = typer.Option(
        ..., help="The scene file: task and objects with xyz (YAML or JSON)."
    ),
    demos_dir: Path = typer.Option(..., "--demos", help="Output folder: scenes and demos."),
    robot: str = typer.Option(
        "spot", help="spot (body, hand and hand rotation per state) | jaco (7 joint angles)."
    ),
    params_file: Path = PARAMS_OPTION,
) -> None:
    """Check a recording and write it where collect-demos would write its output.

    No hidden reward comes out: a recording has none, so the loop that reads this folder
    validates with validate.mode demo-rank, and there is nothing to evaluate against.
    """
    if robot not in ROBOTS:
        raise AlgaeError(f"import-demos: --robot is '{robot}', expected one of {', '.join(ROBOTS)}")
    params = load_params(params_file, "scenes.sampled_set_size")
    size = whole_number(params, "scenes.sampled_set_size", params_file, at_least=1)
    if robot == "spot":
        recording = read_trajectories(trajectories)  # first: its columns say which robot
        recorded = read_scene_file(scene)
        train = recorded_scene(recorded, recording, size, str(trajectories))
        domain, scenario, states = DOMAIN, recorded.scenario, recording.demos
        how = ""
    else:
        arm_recording = read_arm_trajectories(trajectories)
        arm_recorded = read_arm_scene_file(scene)
        train = recorded_arm_scene(arm_recorded, arm_recording, size, str(trajectories))
        domain, scenario = ARM_DOMAIN, arm_recorded.scenario
        states = state_vectors(arm_recording.q, *state_objects(train))
        how = f", resampled to {WAYPOINTS} waypoints by {arm_recording.resampled_by}"
    key = (domain, scenario, SEED)
    scene_rows = [
        {**key_columns(key), "scene_id": "train", "split": "train", "description": train.to_json()}
    ]
    demo_rows = [
        row
        for demo_id, demo in enumerate(states)
        for row in trajectory_rows(key, "train", "demo_id", demo_id, demo)
    ]
    prov = provenance("import-demos", domain, params)
    write_artifacts(
        [
            (demos_dir / "scenes.parquet", SCENES, build_table(SCENES, scene_rows), prov),
            (demos_dir / "demos.parquet", DEMOS, build_table(DEMOS, demo_rows), prov),
        ]
    )
    typer.echo(
        f"import-demos: {len(states)} demonstrations of {scenario} in a scene of "
        f"{len(train.objects)} objects{how} -> {demos_dir}",
        err=True,
    )
