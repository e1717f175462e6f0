"""import-demos: a real robot's recorded demonstrations (a Spot's or a JACO's) as the loop's
scenes and demos."""

from __future__ import annotations

from pathlib import Path

import typer

from algae.arm_recording import DOMAIN as ARM_DOMAIN
from algae.arm_recording import read_arm_scene_file, read_arm_trajectories, recorded_arm_scene
from algae.artifact_rows import key_columns, trajectory_rows
from algae.artifacts import DEMOS, SCENES, build_table, write_artifacts
from algae.domains import domain_for
from algae.domains.arm import state_objects
from algae.domains.base import Scene
from algae.domains.jaco_states import WAYPOINTS, state_vectors
from algae.errors import AlgaeError
from algae.params import whole_number
from algae.spot_recording import DOMAIN, read_scene_file, read_trajectories, recorded_scene
from stages.shared.running import clear_errors, provenance
from stages.shared.settings import PARAMS_OPTION, load_params

#: The robots a recording may come from.
ROBOTS = ("spot", "jaco")


@clear_errors
def import_demos(
    trajectories: list[Path] = typer.Option(
        ..., help="Recorded states: CSV or Parquet (see README); once per recorded scene."
    ),
    scene: list[Path] = typer.Option(
        ..., help="The scene file of each --trajectories, in the same order (YAML or JSON)."
    ),
    demos_dir: Path = typer.Option(..., "--demos", help="Output folder: scenes and demos."),
    robot: str = typer.Option(
        "spot", help="spot (body, hand and hand rotation per state) | jaco (7 joint angles)."
    ),
    params_file: Path = PARAMS_OPTION,
) -> None:
    """Check recordings and write them where collect-demos would write its output.

    Each --trajectories file with its --scene file is one recorded scene. Recordings of the
    same scenario (say, three sessions of one task) become its seeds 0, 1, ... in the order
    given, as a benchmark's repeated runs are. No hidden reward comes out: a recording has
    none, so the loop that reads this folder validates with validate.mode demo-rank, and there
    is nothing to evaluate against.
    """
    if robot not in ROBOTS:
        raise AlgaeError(f"import-demos: --robot is '{robot}', expected one of {', '.join(ROBOTS)}")
    if len(trajectories) != len(scene):
        raise AlgaeError(
            f"import-demos: give one --scene per --trajectories (got {len(scene)} scene files "
            f"for {len(trajectories)} trajectory files)"
        )
    params = load_params(params_file, "scenes.sampled_set_size")
    size = whole_number(params, "scenes.sampled_set_size", params_file, at_least=1)
    scene_rows, demo_rows, said = [], [], []
    seeds: dict[str, int] = {}
    for trajectory_file, scene_file in zip(trajectories, scene, strict=True):
        domain, scenario, train, states, how = _recorded(robot, trajectory_file, scene_file, size)
        _require_trajectory_set(train, trajectory_file, scene_file)
        seed = seeds[scenario] = seeds.get(scenario, -1) + 1
        key = (domain, scenario, seed)
        scene_rows.append(
            {
                **key_columns(key),
                "scene_id": "train",
                "split": "train",
                "description": train.to_json(),
            }
        )
        demo_rows += [
            row
            for demo_id, demo in enumerate(states)
            for row in trajectory_rows(key, "train", "demo_id", demo_id, demo)
        ]
        said.append(
            f"import-demos: {len(states)} demonstrations of {scenario} (seed {seed}) in a scene "
            f"of {len(train.objects)} objects{how}"
        )
    prov = provenance("import-demos", domain, params)
    write_artifacts(
        [
            (demos_dir / "scenes.parquet", SCENES, build_table(SCENES, scene_rows), prov),
            (demos_dir / "demos.parquet", DEMOS, build_table(DEMOS, demo_rows), prov),
        ]
    )
    for line in said:
        typer.echo(line, err=True)
    typer.echo(f"import-demos: -> {demos_dir}", err=True)


def _recorded(robot: str, trajectories: Path, scene: Path, size: int):
    """One recording's domain, scenario, training scene, demonstration states and a word on
    how they were resampled."""
    if robot == "spot":
        recording = read_trajectories(trajectories)  # first: its columns say which robot
        recorded = read_scene_file(scene)
        train = recorded_scene(recorded, recording, size, str(trajectories))
        return DOMAIN, recorded.scenario, train, recording.demos, ""
    arm_recording = read_arm_trajectories(trajectories)
    arm_recorded = read_arm_scene_file(scene)
    train = recorded_arm_scene(arm_recorded, arm_recording, size, str(trajectories))
    states = state_vectors(arm_recording.q, *state_objects(train))
    how = f", resampled to {WAYPOINTS} waypoints by {arm_recording.resampled_by}"
    return ARM_DOMAIN, arm_recorded.scenario, train, states, how


def _require_trajectory_set(train: Scene, trajectories: Path, scene: Path) -> None:
    """Sample the recorded scene's trajectory set now (a second or less), so that a scene whose
    set cannot be drawn (start and goal poses so near the table that hardly any path between
    them clears it) is refused here, naming its files, and not stages later in fit-irl."""
    try:
        domain_for(train.kind).trajectory_set(train)
    except AlgaeError as exc:
        raise AlgaeError(
            f"import-demos: {trajectories} with {scene}: the loop cannot sample trajectories "
            f"between this recording's start and goal ({exc}); every stage after this one "
            "needs them"
        ) from None
