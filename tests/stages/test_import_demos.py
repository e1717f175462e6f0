"""import-demos on the shipped Spot and JACO recordings and on broken copies of them, and the
loop's reward-free steps on what it writes."""

import numpy as np
import pandas as pd
import pytest
import yaml

from algae.artifacts import DEMOS, SCENES, VALIDATION, read_artifact
from stages.shared.reading import read_demos
from tests.stages.conftest import ROOT, fit_optimize_rank_validate, run

EXAMPLE = ROOT / "examples" / "spot_kitchen"
ARM_EXAMPLE = ROOT / "examples" / "jaco_candle"


def small_params(tmp_path):
    data = yaml.safe_load((ROOT / "params.yaml").read_text())
    data["scenes"]["sampled_set_size"] = 200
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def import_demos(params, trajectories, scene, out, *robot):
    return run(
        "import-demos",
        *robot,
        "--trajectories",
        trajectories,
        "--scene",
        scene,
        "--demos",
        out,
        "--params",
        params,
    )


def test_the_example_imports_and_the_loop_validates_it_without_a_hidden_reward(tmp_path):
    params, demos = small_params(tmp_path), tmp_path / "demos"
    result = import_demos(params, EXAMPLE / "demos.csv", EXAMPLE / "scene.yaml", demos)
    assert result.exit_code == 0, result.output
    scenes = read_artifact(demos / "scenes.parquet", SCENES).to_pylist()
    assert [(r["domain"], r["scenario"], r["split"]) for r in scenes] == [
        ("Spot", "Kitchen", "train")
    ]
    assert len(read_artifact(demos / "demos.parquet", DEMOS)) == 3 * 5
    _, stacked = read_demos(demos)
    assert stacked[("Spot", "Kitchen", 0)].shape == (3, 5, 10)
    result, out, _ = fit_optimize_rank_validate(tmp_path, demos, params, "--mode", "demo-rank")
    assert result.exit_code == 0, result.output
    (row,) = read_artifact(out, VALIDATION).to_pylist()
    assert row["mode"] == "demo-rank" and 0.0 <= row["distance"] <= 1.0


def broken_copy(tmp_path, how):
    table = pd.read_csv(EXAMPLE / "demos.csv")
    scene = yaml.safe_load((EXAMPLE / "scene.yaml").read_text())
    if how == "missing column":
        table = table.drop(columns=["robot_z"])
    elif how == "nan":
        table.loc[4, "hand_qx"] = float("nan")
    elif how == "repeated timestep":
        table.loc[table.index[-1], "timestep"] = table.loc[table.index[-2], "timestep"]
    elif how == "bad xyz":
        scene["objects"][1]["xyz"] = [0.0, 1.0]
    table.to_csv(tmp_path / "demos.csv", index=False)
    (tmp_path / "scene.yaml").write_text(yaml.safe_dump(scene))
    return tmp_path / "demos.csv", tmp_path / "scene.yaml"


@pytest.mark.parametrize(
    ("how", "message"),
    [
        ("missing column", "demos.csv: missing column 'robot_z'"),
        ("nan", "demos.csv: column 'hand_qx' at line 6 is empty"),
        ("repeated timestep", "has 'timestep' 3 twice"),
        ("bad xyz", "scene.yaml: objects[1] (plant_pot): 'xyz' should be three numbers"),
    ],
)
def test_a_broken_copy_is_refused_clearly_and_writes_nothing(tmp_path, how, message):
    trajectories, scene = broken_copy(tmp_path, how)
    out = tmp_path / "demos"
    result = import_demos(small_params(tmp_path), trajectories, scene, out)
    assert result.exit_code == 1
    assert message in " ".join(result.output.split())
    assert not out.exists()


def test_an_unknown_validation_mode_names_the_option(tmp_path):
    params, demos = small_params(tmp_path), tmp_path / "demos"
    import_demos(params, EXAMPLE / "demos.csv", EXAMPLE / "scene.yaml", demos)
    result = run(
        "validate",
        "--mode",
        "gut-feeling",
        "--demos",
        demos,
        "--optimized",
        tmp_path / "plan.parquet",
        "--out",
        tmp_path / "v.parquet",
        "--verdicts",
        tmp_path / "verdicts.parquet",
        "--params",
        params,
    )
    assert result.exit_code == 1
    assert "--mode is 'gut-feeling'" in result.output


def test_the_arm_recording_imports_and_the_loop_validates_it(tmp_path):
    """12 demonstrations of 41 waypoints in, 21 waypoints of the paper's 97 numbers out, and
    the reward-free loop runs on them; the Spot's columns are not what a JACO file has."""
    params, demos = small_params(tmp_path), tmp_path / "demos"
    given = (ARM_EXAMPLE / "demos.csv", ARM_EXAMPLE / "scene.yaml", demos)
    result = import_demos(params, *given, "--robot", "jaco")
    assert result.exit_code == 0, result.output
    assert "resampled to 21 waypoints by time" in result.output
    _, stacked = read_demos(demos)
    assert stacked[("JACO", "Candle", 0)].shape == (12, 21, 97)
    result, out, _ = fit_optimize_rank_validate(tmp_path, demos, params, "--mode", "demo-rank")
    assert result.exit_code == 0, result.output
    (row,) = read_artifact(out, VALIDATION).to_pylist()
    assert row["mode"] == "demo-rank"
    wrong = import_demos(params, *given[:2], tmp_path / "spot", "--robot", "spot")
    assert wrong.exit_code == 1 and "give --robot jaco" in " ".join(wrong.output.split())
    assert not (tmp_path / "spot").exists()
    unknown = import_demos(params, *given[:2], tmp_path / "x", "--robot", "ur5")
    assert unknown.exit_code == 1 and "--robot is 'ur5'" in unknown.output


PEOPLE = ROOT / "examples" / "jaco_people"


def import_pairs(params, demos, *pairs):
    """import-demos of each (trajectory file, scene file), in order."""
    given = [
        item
        for trajectories, scene in pairs
        for item in ("--trajectories", trajectories, "--scene", scene)
    ]
    return run("import-demos", "--robot", "jaco", *given, "--demos", demos, "--params", params)


def import_sessions(params, demos, *sessions):
    """import-demos of examples/jaco_people/<folder>/session-<i>.csv for each (folder, i)."""
    pairs = [(PEOPLE / f / f"session-{i}.csv", PEOPLE / f / "scene.yaml") for f, i in sessions]
    return import_pairs(params, demos, *pairs)


def test_sessions_of_one_scenario_become_its_seeds_in_the_order_given(tmp_path):
    params = small_params(tmp_path)
    together = tmp_path / "together"
    result = import_sessions(params, together, ("laptop", 2), ("table", 0), ("laptop", 0))
    assert result.exit_code == 0, result.output
    said = " ".join(result.output.split())
    assert "3 demonstrations of Laptop (seed 0)" in said
    assert "3 demonstrations of Table (seed 0)" in said
    assert "3 demonstrations of Laptop (seed 1)" in said
    scenes, stacked = read_demos(together)
    assert sorted(stacked) == [("JACO", "Laptop", 0), ("JACO", "Laptop", 1), ("JACO", "Table", 0)]
    objects = {key: by_id["train"].objects for key, by_id in scenes.items()}
    assert objects[("JACO", "Laptop", 0)] == objects[("JACO", "Laptop", 1)]
    assert objects[("JACO", "Laptop", 0)] != objects[("JACO", "Table", 0)]
    # each seed holds its own session's demonstrations, as that session imported alone does
    for seed, session in enumerate((2, 0)):
        alone = tmp_path / f"alone-{session}"
        assert import_sessions(params, alone, ("laptop", session)).exit_code == 0
        _, by_itself = read_demos(alone)
        assert list(by_itself) == [("JACO", "Laptop", 0)]
        np.testing.assert_array_equal(
            stacked[("JACO", "Laptop", seed)], by_itself[("JACO", "Laptop", 0)]
        )
    assert not np.array_equal(stacked[("JACO", "Laptop", 0)], stacked[("JACO", "Laptop", 1)])


def test_recordings_of_different_scenarios_each_start_at_seed_0(tmp_path):
    params, demos = small_params(tmp_path), tmp_path / "demos"
    given = ("--trajectories", ARM_EXAMPLE / "demos.csv", "--scene", ARM_EXAMPLE / "scene.yaml")
    result = run(
        "import-demos",
        "--robot",
        "jaco",
        *given,
        "--trajectories",
        PEOPLE / "person" / "session-1.csv",
        "--scene",
        PEOPLE / "person" / "scene.yaml",
        "--demos",
        demos,
        "--params",
        params,
    )
    assert result.exit_code == 0, result.output
    _, stacked = read_demos(demos)
    assert {key: value.shape for key, value in stacked.items()} == {
        ("JACO", "Candle", 0): (12, 21, 97),
        ("JACO", "Person", 0): (3, 21, 97),
    }


def test_one_scene_file_too_few_is_refused_and_writes_nothing(tmp_path):
    out = tmp_path / "demos"
    result = run(
        "import-demos",
        "--robot",
        "jaco",
        "--trajectories",
        PEOPLE / "laptop" / "session-0.csv",
        "--trajectories",
        PEOPLE / "laptop" / "session-1.csv",
        "--scene",
        PEOPLE / "laptop" / "scene.yaml",
        "--demos",
        out,
        "--params",
        small_params(tmp_path),
    )
    assert result.exit_code == 1
    assert (
        "give one --scene per --trajectories (got 1 scene files for 2 trajectory files)"
        in " ".join(result.output.split())
    )
    assert not out.exists()


def test_a_broken_later_recording_refuses_the_whole_import(tmp_path):
    """The first session is fine and the second lacks a joint: nothing is written, and the
    message names the broken file."""
    broken = tmp_path / "session-1.csv"
    pd.read_csv(PEOPLE / "laptop" / "session-1.csv").drop(columns=["joint_4"]).to_csv(
        broken, index=False
    )
    out = tmp_path / "demos"
    scene = PEOPLE / "laptop" / "scene.yaml"
    first = PEOPLE / "laptop" / "session-0.csv"
    result = import_pairs(small_params(tmp_path), out, (first, scene), (broken, scene))
    assert result.exit_code == 1
    said = " ".join(result.output.split())
    assert "session-1.csv" in said and "joint_4" in said
    assert not out.exists()


def test_a_recording_whose_trajectories_cannot_be_sampled_is_refused_at_import(
    tmp_path, monkeypatch
):
    """Where no sampled path between the recording's start and goal clears the table (here
    every one is made to touch it), the import is refused, naming the recording's files and
    why, and writes nothing: fit-irl is not where a user should learn it."""
    import algae.domains.arm as arm

    monkeypatch.setattr(
        arm, "frames_clear_of_table", lambda positions, count, top: np.zeros(count, bool)
    )
    scene = tmp_path / "scene.yaml"  # a scene of its own: no set of it is kept from other tests
    scene.write_text((PEOPLE / "laptop" / "scene.yaml").read_text().replace("-0.05", "-0.051"))
    out = tmp_path / "demos"
    first = PEOPLE / "laptop" / "session-0.csv"
    result = import_pairs(small_params(tmp_path), out, (first, scene))
    assert result.exit_code == 1
    said = " ".join(result.output.split())
    assert f"{first} with {scene}: the loop cannot sample trajectories" in said
    assert "only 0 of 200 sampled trajectories stay above the table" in said
    assert not out.exists()
