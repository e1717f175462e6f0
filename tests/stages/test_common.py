"""What the stages share: the provenance's language-model backends, params checks."""

from pathlib import Path
from types import SimpleNamespace

import pyarrow as pa
import pytest

from algae.artifacts import FEATURES, Provenance, read_metadata, write_artifact
from algae.errors import AlgaeError
from stages.common import asked_backend, configure_sandbox, initial_features, provenance

OFFLINE = {"backend": "offline", "prior": "none"}
CLAUDE = {"backend": "anthropic", "model": "claude-sonnet-4-5"}


def features_file(path, backends: tuple[str, ...]):
    table = pa.table(
        {
            "domain": ["D"],
            "scenario": ["S"],
            "seed": [0],
            "feature": ["distance(goal)"],
            "spec": ['{"kind": "distance", "object": "goal"}'],
            "description": ["distance to the goal"],
            "added_in": [-1],
        }
    )
    write_artifact(path, FEATURES, table, Provenance("t", "D", "0", backends))
    return path


def test_provenance_joins_the_inputs_backends_with_the_stages_own(tmp_path):
    import json

    a = features_file(tmp_path / "a.parquet", (json.dumps(OFFLINE, sort_keys=True),))
    b = features_file(tmp_path / "b.parquet", ())
    made = provenance("fit-irl", "D", {}, inputs=[a, b, None])
    assert [json.loads(x) for x in made.lm_backends] == [OFFLINE]
    both = provenance("propose", "D", {}, inputs=[a], backend=CLAUDE)
    assert sorted(json.loads(x)["backend"] for x in both.lm_backends) == ["anthropic", "offline"]
    c = features_file(tmp_path / "c.parquet", both.lm_backends)
    assert read_metadata(c)["lm_backends"] == sorted([CLAUDE, OFFLINE], key=json.dumps)
    assert provenance("collect-demos", "D", {}).lm_backends == ()


def test_a_stage_that_asked_nothing_names_no_backend():
    session = SimpleNamespace(backend=SimpleNamespace(identity=CLAUDE))
    assert asked_backend(session, [{"n_exchanges": 0}, {"n_exchanges": 2}]) == CLAUDE
    assert asked_backend(session, [{"n_exchanges": 0}]) is None
    assert asked_backend(session, []) is None


def test_bad_sandbox_limits_are_named():
    section = {"cpu_seconds": -1, "wall_seconds": 30, "memory_mb": 2048, "isolation": "bwrap"}
    with pytest.raises(AlgaeError, match="field 'cpu_seconds' is -1, expected at least 1"):
        configure_sandbox(section)
    with pytest.raises(AlgaeError, match="needs cpu_seconds, isolation, memory_mb, wall_seconds"):
        configure_sandbox(5)
    with pytest.raises(AlgaeError, match="field 'isolation' is 'docker', expected one of"):
        configure_sandbox({**section, "cpu_seconds": 10, "isolation": "docker"})
    with pytest.raises(AlgaeError, match="field 'memory_mb' is 64, expected at least 256"):
        configure_sandbox({**section, "cpu_seconds": 10, "memory_mb": 64})


def test_plans_must_be_one_per_scenario_with_the_domains_state_length(tmp_path, collected):
    from algae.artifacts import TRAJECTORIES, build_table
    from stages.common import read_demos, read_plans

    _, demos, _ = collected
    scenes, _ = read_demos(demos)
    key = sorted(scenes)[0]
    base = {"domain": key[0], "scenario": key[1], "seed": key[2]}

    def plans(*trajectories):
        rows = [
            {**base, "scene_id": scene_id, "traj_index": i, "t": t, "state": state}
            | {"learned_reward": 0.0}
            for i, (scene_id, states) in enumerate(trajectories)
            for t, state in enumerate(states)
        ]
        path = tmp_path / "o.parquet"
        table = build_table(TRAJECTORIES, rows)
        write_artifact(path, TRAJECTORIES, table, Provenance("optimize", key[0], "x"))
        return path

    mine = {key: scenes[key]}
    with pytest.raises(AlgaeError, match="has 3 numbers per state, expected 2 for a grid"):
        read_plans(plans(("train", [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0]])), mine)
    with pytest.raises(AlgaeError, match=r"has 2 trajectories \(traj_index \[0, 1\]\)"):
        read_plans(plans(("train", [[0.0, 0.0]]), ("goal-0", [[1.0, 0.0]])), mine)
    assert list(read_plans(plans(("train", [[0.0, 0.0], [0.0, 1.0]])), mine)) == [key]


@pytest.mark.parametrize("initial", [None, [], [3], "distance(goal)"])
def test_initial_features_must_list_names(initial):
    with pytest.raises(AlgaeError, match=r"field 'features\.initial' should list feature names"):
        initial_features({"features.initial": initial}, Path("params.yaml"))
    assert initial_features({"features.initial": ["distance(goal)"]}, Path("p"))[0].object == "goal"


def test_a_feature_the_scene_does_not_have_names_the_file(tmp_path, collected):
    from algae.artifact_rows import feature_rows
    from algae.artifacts import FEATURES, build_table
    from algae.features.spec import FeatureSpec
    from stages.common import read_demos, read_rewards

    _, demos, _ = collected
    scenes, _ = read_demos(demos)
    unicorn = FeatureSpec(kind="distance", object="unicorn")
    rows = [row for key in scenes for row in feature_rows(key, [unicorn], ["far"], [-1])]
    path = tmp_path / "f.parquet"
    write_artifact(path, FEATURES, build_table(FEATURES, rows), Provenance("x", "GridRobot", "x"))
    with pytest.raises(AlgaeError, match=rf"{path}: column 'spec' of .*unicorn"):
        read_rewards(path, FEATURES, scenes)


def test_stages_on_two_workers_write_the_tables_of_a_serial_run(tmp_path):
    from algae.artifacts import DEMOS, SCENES, WEIGHTS, read_artifact
    from tests.stages.conftest import collect_demos, run, small_params

    tables = {}
    for workers in (1, 2):
        folder = tmp_path / f"w{workers}"
        folder.mkdir()
        params = small_params(folder, workers=workers)
        demos, hidden = folder / "demos", folder / "hidden" / "true_reward.parquet"
        assert collect_demos(params, demos, hidden).exit_code == 0
        weights = folder / "weights.parquet"
        result = run("fit-irl", "--demos", demos, "--out", weights, "--params", params)
        assert result.exit_code == 0, result.output
        tables[workers] = [
            read_artifact(demos / "scenes.parquet", SCENES),
            read_artifact(demos / "demos.parquet", DEMOS),
            read_artifact(weights, WEIGHTS),
        ]
    for serial, pooled in zip(tables[1], tables[2], strict=True):
        assert pooled.equals(serial)


def test_a_bad_workers_field_is_named(tmp_path):
    from tests.stages.conftest import collect_demos, small_params

    params = small_params(tmp_path, workers="many")
    result = collect_demos(params, tmp_path / "demos", tmp_path / "hidden" / "t.parquet")
    assert result.exit_code == 1
    assert "field 'workers' should be 'auto', 'ray' or a whole number >= 1, got 'many'" in (
        result.output
    )
