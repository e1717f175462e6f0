from algae.artifacts import DEMOS, QUERIES, SCENES, read_artifact
from tests.stages.conftest import collect_demos, run, small_params


def _asked(tmp_path, **queries):
    params = small_params(
        tmp_path,
        queries={
            "enabled": True,
            "margin": 1e9,
            "standard_errors": 2.0,
            "min_information": 0.0,  # any scene that tells the contenders apart at all
            "candidate_scenes": 4,
            **queries,
        },
    )
    demos, hidden = tmp_path / "demos", tmp_path / "hidden" / "true_reward.parquet"
    assert collect_demos(params, demos, hidden).exit_code == 0
    queries_file, training = tmp_path / "queries.parquet", tmp_path / "training"
    result = run("ask", "--demos", demos, "--out", queries_file, "--params", params)
    assert result.exit_code == 0, result.output
    steps = ("answer", "--demos", demos, "--queries", queries_file, "--hidden", hidden)
    result = run(*steps, "--out", training, "--params", params)
    assert result.exit_code == 0, result.output
    return params, demos, queries_file, training


def test_each_run_that_asks_gets_one_scene_and_one_demonstration_the_loop_learns_from(tmp_path):
    params, demos, queries_file, training = _asked(tmp_path)
    asked = read_artifact(queries_file, QUERIES).to_pylist()
    assert {(r["scenario"], r["seed"]) for r in asked} == {("Stove", 0), ("Stove", 1)}
    scenes = read_artifact(training / "scenes.parquet", SCENES).to_pylist()
    assert sorted((r["seed"], r["split"]) for r in scenes) == [
        (0, "query"),
        (0, "train"),
        (1, "query"),
        (1, "train"),
    ]
    rows = read_artifact(training / "demos.parquet", DEMOS).to_pylist()
    before = read_artifact(demos / "demos.parquet", DEMOS).to_pylist()
    added = [r for r in rows if r["scene_id"] == "query-0"]
    assert len(rows) == len(before) + len(added) and {r["demo_id"] for r in added} == {0}
    weights = tmp_path / "weights.parquet"
    result = run("fit-irl", "--demos", training, "--out", weights, "--params", params)
    assert result.exit_code == 0, result.output


def test_a_second_round_asks_again_where_the_answers_still_tie_and_adds_to_them(tmp_path):
    params, _, first_queries, answered = _asked(tmp_path)  # margin 1e9: every run stays tied
    queries_file, training = tmp_path / "queries-1.parquet", tmp_path / "training-1"
    result = run("ask", "--demos", answered, "--out", queries_file, "--params", params)
    assert result.exit_code == 0, result.output
    first = read_artifact(first_queries, QUERIES).to_pylist()
    second = read_artifact(queries_file, QUERIES).to_pylist()
    assert {r["scene_id"] for r in second} == {"query-1"}
    assert {r["seed"] for r in second} == {r["seed"] for r in first}
    assert [r["description"] for r in second] != [r["description"] for r in first]
    hidden = tmp_path / "hidden" / "true_reward.parquet"
    steps = ("answer", "--demos", answered, "--queries", queries_file, "--hidden", hidden)
    result = run(*steps, "--out", training, "--params", params)
    assert result.exit_code == 0, result.output
    scenes = read_artifact(training / "scenes.parquet", SCENES).to_pylist()
    in_seed_0 = sorted(r["scene_id"] for r in scenes if r["seed"] == 0)
    assert in_seed_0 == ["query-0", "query-1", "train"]
    twice = ("answer", "--demos", answered, "--queries", first_queries, "--hidden", hidden)
    again = run(*twice, "--out", tmp_path / "again", "--params", params)
    assert again.exit_code == 1
    assert "asks in scene 'query-0', which" in again.output and "already holds" in again.output
    weights = tmp_path / "weights.parquet"
    result = run("fit-irl", "--demos", training, "--out", weights, "--params", params)
    assert result.exit_code == 0, result.output


def test_with_queries_off_the_training_data_are_the_demonstrations(tmp_path):
    _, demos, queries_file, training = _asked(tmp_path, enabled=False)
    assert read_artifact(queries_file, QUERIES).num_rows == 0
    for name, kind in (("scenes.parquet", SCENES), ("demos.parquet", DEMOS)):
        assert read_artifact(training / name, kind).equals(read_artifact(demos / name, kind))


def test_a_real_user_is_told_where_to_demonstrate_and_shown_the_scene(tmp_path):
    _, _, queries_file, _ = _asked(tmp_path)
    figures = tmp_path / "figures"
    result = run("show-queries", "--queries", queries_file, "--out", figures)
    assert result.exit_code == 0, result.output
    assert "GridRobot/Stove seed 0: please demonstrate once in scene query-0" in result.output
    assert "stove (red) at (" in result.output and "start: (" in result.output
    assert sorted(p.name for p in figures.glob("*.png")) == [
        "query_GridRobot_Stove_seed0.png",
        "query_GridRobot_Stove_seed1.png",
    ]


def test_a_queries_switch_that_is_not_true_or_false_is_named(tmp_path):
    params = small_params(
        tmp_path,
        queries={
            "enabled": "false",
            "margin": 2.3,
            "standard_errors": 2.0,
            "min_information": 0.01,
            "candidate_scenes": 4,
        },
    )
    demos, hidden = tmp_path / "demos", tmp_path / "hidden" / "true_reward.parquet"
    assert collect_demos(params, demos, hidden).exit_code == 0
    result = run("ask", "--demos", demos, "--out", tmp_path / "q.parquet", "--params", params)
    assert result.exit_code == 1
    assert "field 'queries.enabled' should be true or false, got 'false'" in result.output
