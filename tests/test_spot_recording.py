"""The reader of recorded Spot demonstrations and perception scene files, on the shipped example
and on deliberately broken copies of it."""

import numpy as np
import pandas as pd
import pytest
import yaml

from algae.domains import domain_for
from algae.errors import AlgaeError
from algae.spot_recording import (
    STATE_COLUMNS,
    read_scene_file,
    read_trajectories,
    recorded_scene,
)
from tests.stages.conftest import ROOT

EXAMPLE = ROOT / "examples" / "spot_kitchen"


@pytest.fixture
def example_csv(tmp_path):
    """A writable copy of the shipped trajectory file, as a DataFrame and its new path."""
    table = pd.read_csv(EXAMPLE / "demos.csv")
    return table, tmp_path / "demos.csv"


def test_the_shipped_example_reads_as_three_five_state_demonstrations():
    recording = read_trajectories(EXAMPLE / "demos.csv")
    demos = recording.demos
    assert demos.shape == (3, 5, 10) and recording.ids == (1, 2, 3)
    assert np.allclose(np.linalg.norm(demos[..., 6:], axis=-1), 1.0)
    raw = pd.read_csv(EXAMPLE / "demos.csv")
    first = raw[(raw.demo_id == raw.demo_id.min()) & (raw.timestep == 0)].iloc[0]
    assert demos[0, 0, 0] == pytest.approx(first.robot_x) and demos[0, 0, 5] == first.hand_z


def test_rows_in_any_order_and_parquet_give_the_same_demonstrations(tmp_path, example_csv):
    table, _ = example_csv
    shuffled = table.sample(frac=1.0, random_state=0)
    shuffled.to_parquet(tmp_path / "demos.parquet")
    assert np.array_equal(
        read_trajectories(tmp_path / "demos.parquet").demos,
        read_trajectories(EXAMPLE / "demos.csv").demos,
    )


def test_a_missing_column_is_named(example_csv):
    table, path = example_csv
    table.drop(columns=["hand_qw"]).to_csv(path, index=False)
    with pytest.raises(AlgaeError, match=r"demos.csv: missing column 'hand_qw'"):
        read_trajectories(path)


def test_a_nan_names_its_column_and_line(example_csv):
    table, path = example_csv
    table.loc[6, "hand_y"] = np.nan
    table.to_csv(path, index=False)
    with pytest.raises(AlgaeError, match=r"demos.csv: column 'hand_y' at line 8 is empty"):
        read_trajectories(path)


@pytest.mark.parametrize(
    ("column", "row", "text", "message"),
    [
        ("robot_x", 2, "n/a", r"column 'robot_x' at line 4 is 'n/a'"),
        ("demo_id", 0, "run_03", r"column 'demo_id' at line 2 is 'run_03'"),
    ],
)
def test_text_in_a_number_column_is_refused(example_csv, column, row, text, message):
    table, path = example_csv
    table[column] = table[column].astype(object)
    table.loc[row, column] = text
    table.to_csv(path, index=False)
    with pytest.raises(AlgaeError, match=message):
        read_trajectories(path)


def test_a_demonstration_of_any_length_is_resampled_to_five_states(example_csv):
    """Without a clock, at equal steps of body and hand's path: the ends stay, the states between
    lie on the recorded path; with a `time` column, at equal steps of time."""
    table, path = example_csv
    second = table.demo_id.unique()[1]
    rows = table[table.demo_id == second].sort_values("timestep")
    drop = rows.index[rows.timestep == 3]
    table.drop(index=drop).to_csv(path, index=False)
    got = read_trajectories(path)
    kept = rows.drop(index=drop)[[*STATE_COLUMNS]].to_numpy()
    demo = got.demos[list(got.ids).index(second)]
    assert demo.shape == (5, 10)
    np.testing.assert_allclose(demo[[0, -1], :6], kept[[0, -1], :6])
    travelled = np.linalg.norm(np.diff(demo[:, :6], axis=0), axis=1)
    np.testing.assert_allclose(travelled, travelled.mean(), rtol=0.35)  # even steps of path
    np.testing.assert_allclose(np.linalg.norm(demo[:, 6:], axis=1), 1.0)
    clocked = table.drop(index=drop).assign(time=lambda t: 2.0 * t.timestep)
    clocked.drop(columns=["timestep"]).to_csv(path, index=False)
    by_time = read_trajectories(path).demos[list(got.ids).index(second)]
    np.testing.assert_allclose(by_time[2, :3], kept[2, :3], atol=1e-9)  # t = 4 s is a row


def test_too_short_a_demonstration_is_named(example_csv):
    table, path = example_csv
    second = table.demo_id.unique()[1]
    table[(table.demo_id != second) | (table.timestep == 0)].to_csv(path, index=False)
    with pytest.raises(AlgaeError, match=rf"demo_id {second} has 1 row\(s\); .* at least 2"):
        read_trajectories(path)


def test_a_repeated_timestep_is_refused(example_csv):
    table, path = example_csv
    table.loc[1, "timestep"] = 0
    table.to_csv(path, index=False)
    with pytest.raises(AlgaeError, match=r"has 'timestep' 0 twice \(line 3\)"):
        read_trajectories(path)


def test_a_quaternion_that_is_not_a_rotation_is_refused(example_csv):
    table, path = example_csv
    table.loc[3, ["hand_qx", "hand_qy", "hand_qz", "hand_qw"]] = [0.0, 0.0, 0.0, 2.0]
    table.to_csv(path, index=False)
    with pytest.raises(AlgaeError, match=r"at line 5: the hand quaternion .* length 2.000"):
        read_trajectories(path)


def test_the_scene_file_names_objects_by_their_types():
    scene = read_scene_file(EXAMPLE / "scene.yaml")
    assert scene.scenario == "Kitchen"
    assert [kind for kind, _, _ in scene.objects][:2] == ["watering_can", "plant_pot"]


def write_scene(tmp_path, change):
    data = yaml.safe_load((EXAMPLE / "scene.yaml").read_text())
    change(data)
    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_any_object_is_taken_by_its_name_with_a_colour_given_or_gray(tmp_path):
    path = write_scene(tmp_path, lambda d: d["objects"][2].update(name="Garden Gnome"))
    objects = read_scene_file(path).objects
    assert objects[2][:2] == ("garden_gnome", "gray")
    path = write_scene(tmp_path, lambda d: d["objects"][2].update(name="gnome", color="red"))
    assert read_scene_file(path).objects[2][:2] == ("gnome", "red")
    twice = write_scene(tmp_path, lambda d: d["objects"][3].update(name="apple"))
    with pytest.raises(AlgaeError, match=r"'apple' is listed more than once"):
        read_scene_file(twice)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d["objects"][0].update(xyz=[0.1, 0.2]), r"objects\[0\] \(watering_can\): 'xyz'"),
        (lambda d: d.pop("task"), r"field 'task'"),
        (lambda d: d.update(colour="red"), r"unknown field 'colour'"),
        (lambda d: d.update(objects=[]), r"field 'objects'"),
        (lambda d: d["objects"][0].update(colour="red"), r"objects\[0\]: unknown field 'colour'"),
        (lambda d: d["objects"][0].update(name="3d printer"), r"should start with a letter"),
        (lambda d: d["objects"][1].update(xyz=[True, 0, 0]), r"objects\[1\] \(plant_pot\): 'xyz'"),
        (lambda d: d.update(scenario="my kitchen"), r"letters, digits, '_', '\+' and '-'"),
    ],
)
def test_a_malformed_scene_file_is_refused(tmp_path, change, message):
    with pytest.raises(AlgaeError, match=message):
        read_scene_file(write_scene(tmp_path, change))


def test_the_scene_joins_the_demonstrations_mean_start_and_goal():
    recording = read_trajectories(EXAMPLE / "demos.csv")
    scene = recorded_scene(read_scene_file(EXAMPLE / "scene.yaml"), recording, 50, "demos.csv")
    demos = recording.demos
    assert np.allclose(scene.start, demos[:, 0, :3].mean(0), atol=1e-6)
    assert np.allclose(scene.goal, demos[:, -1, :3].mean(0), atol=1e-6)
    trajectories = domain_for(scene.kind).trajectory_set(scene)
    states = trajectories.states
    # the sampled set, as many drawn around the demonstrations, then the demonstrations
    around = -(-50 // len(demos)) * len(demos)
    assert states.shape == (50 + around + len(demos), 5, 10)
    assert np.allclose(states[:50, 0, :3], scene.start, atol=1e-6)
    # bent around a demonstration, a path starts where it does
    starts = np.repeat(demos[:, 0, :3], around // len(demos), axis=0)
    assert np.allclose(states[50 : 50 + around, 0, :3], starts, atol=1e-6)
    last = len(states) - len(demos)
    assert [trajectories.index_of(d) for d in demos] == [last + i for i in range(len(demos))]
    assert "recorded" not in scene.public_dict()["layout"]  # no feature code reads them


@pytest.mark.parametrize(("columns", "part"), [(slice(0, 2), "body"), (slice(3, 5), "hand")])
def test_demonstrations_from_different_starts_are_refused_by_their_own_id(columns, part):
    recording = read_trajectories(EXAMPLE / "demos.csv")
    recording.demos[1, 0, columns] += 2.0
    with pytest.raises(AlgaeError, match=rf"demo_id 2 starts with its {part} \d.\d\d m"):
        recorded_scene(read_scene_file(EXAMPLE / "scene.yaml"), recording, 50, "demos.csv")


def test_a_boolean_parquet_column_is_not_taken_for_numbers(tmp_path, example_csv):
    table, _ = example_csv
    table["robot_z"] = table["robot_z"] > 0.5
    table.to_parquet(tmp_path / "demos.parquet")
    with pytest.raises(AlgaeError, match=r"column 'robot_z' holds bool values"):
        read_trajectories(tmp_path / "demos.parquet")


def test_a_repeated_header_is_refused(example_csv):
    table, path = example_csv
    table.rename(columns={"time_s": "robot_x"}).to_csv(path, index=False)
    with pytest.raises(AlgaeError, match=r"column 'robot_x' appears more than once"):
        read_trajectories(path)


def test_line_numbers_count_blank_lines(example_csv):
    table, path = example_csv
    lines = table.to_csv(index=False).splitlines()
    path.write_text("\n".join([lines[0], lines[1], "", *lines[2:]]) + "\n")
    with pytest.raises(AlgaeError, match=r"column 'demo_id' at line 3 is empty"):
        read_trajectories(path)


def test_without_a_scenario_field_the_file_name_is_the_label(tmp_path):
    data = yaml.safe_load((EXAMPLE / "scene.yaml").read_text())
    del data["scenario"]
    path = tmp_path / "my kitchen.v2.yaml"
    path.write_text(yaml.safe_dump(data))
    assert read_scene_file(path).scenario == "my_kitchen_v2"
