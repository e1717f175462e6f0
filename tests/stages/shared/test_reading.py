"""Reading a stage's input artifacts: what does not fit names the file, the column and the run."""

import pytest

from algae.artifacts import FEATURES, Provenance, write_artifact
from algae.errors import AlgaeError


def test_plans_must_be_one_per_scenario_with_the_domains_state_length(tmp_path, collected):
    from algae.artifacts import TRAJECTORIES, build_table
    from stages.shared.reading import read_demos, read_plans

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


def test_a_feature_the_scene_does_not_have_names_the_file(tmp_path, collected):
    from algae.artifact_rows import feature_rows
    from algae.artifacts import build_table
    from algae.features.spec import FeatureSpec
    from stages.shared.reading import read_demos, read_rewards

    _, demos, _ = collected
    scenes, _ = read_demos(demos)
    unicorn = FeatureSpec(kind="distance", object="unicorn")
    rows = [row for key in scenes for row in feature_rows(key, [unicorn], ["far"], [-1])]
    path = tmp_path / "f.parquet"
    write_artifact(path, FEATURES, build_table(FEATURES, rows), Provenance("x", "GridRobot", "x"))
    with pytest.raises(AlgaeError, match=rf"{path}: column 'spec' of .*unicorn"):
        read_rewards(path, FEATURES, scenes)


def test_an_authored_term_is_refused_in_every_reward_but_the_hidden_one(tmp_path, collected):
    """A benchmark author's term in a learned reward would be the hidden preference handed
    over: only the true reward collect-demos writes may hold one."""
    from algae.artifact_rows import feature_rows
    from algae.artifacts import TRUE_REWARD, build_table
    from algae.features.spec import AUTHORED, FeatureSpec
    from stages.shared.reading import read_demos, read_rewards

    _, demos, hidden = collected
    scenes, _ = read_demos(demos)
    read_rewards(hidden, TRUE_REWARD, scenes)  # the hidden reward reads (vocabulary terms here)
    term = FeatureSpec(AUTHORED, label="near it", description="near it", code="def feature(s, c):")
    rows = [row for key in scenes for row in feature_rows(key, [term], ["near it"], [-1])]
    path = tmp_path / "f.parquet"
    write_artifact(path, FEATURES, build_table(FEATURES, rows), Provenance("x", "GridRobot", "x"))
    with pytest.raises(AlgaeError, match=rf"{path}: .*near it is of kind authored, which only"):
        read_rewards(path, FEATURES, scenes)
