from algae.artifacts import DEMOS, QUERIES, SCENES, read_artifact
from tests.stages.conftest import ask_and_answer, collect_demos, run, small_params


def test_each_run_that_asks_gets_one_scene_and_one_demonstration_the_loop_learns_from(tmp_path):
    params, demos, queries_file, training = ask_and_answer(tmp_path)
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
    params, _, first_queries, answered = ask_and_answer(
        tmp_path
    )  # margin 1e9: every run stays tied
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
    _, demos, queries_file, training = ask_and_answer(tmp_path, enabled=False)
    assert read_artifact(queries_file, QUERIES).num_rows == 0
    for name, kind in (("scenes.parquet", SCENES), ("demos.parquet", DEMOS)):
        assert read_artifact(training / name, kind).equals(read_artifact(demos / name, kind))


def test_a_real_user_is_told_where_to_demonstrate_and_shown_the_scene(tmp_path):
    _, _, queries_file, _ = ask_and_answer(tmp_path)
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


def test_the_plan_is_made_and_judged_in_every_scene_the_user_demonstrated_in(tmp_path):
    """A user who demonstrated in the scene they were asked in can judge the plan there too:
    optimize plans there, validate judges each scene against its own demonstrations, and
    where the plan passed in the training scene but not in the asked one, propose shows the
    model the asked scene's demonstration beside the plan made there."""
    import json

    from algae.artifacts import (
        LM_RECORDS,
        VALIDATION,
        VERDICTS,
        WEIGHTS,
        Provenance,
        build_table,
        write_artifact,
    )
    from algae.lm.prompts import propose_prompt
    from stages.shared.reading import read_asked, read_demos, read_plans, read_rewards
    from tests.stages.conftest import ROOT, validate

    params, _, _, training = ask_and_answer(tmp_path)
    weights, plan, check = (tmp_path / n for n in ("w.parquet", "o.parquet", "v.parquet"))
    assert run("fit-irl", "--demos", training, "--out", weights, "--params", params).exit_code == 0
    result = run("optimize", "--demos", training, "--weights", weights, "--out", plan)
    assert result.exit_code == 0, result.output
    scenes, _ = read_demos(training)
    plans = read_plans(plan, scenes)
    assert {key: sorted(p) for key, p in plans.items()} == {
        key: ["query-0", "train"] for key in scenes
    }
    result = validate(params, training, plan, tmp_path / "hidden" / "true_reward.parquet", check)
    verdicts = check.with_name(f"verdicts_{check.name}")
    assert result.exit_code == 0, result.output
    rows = read_artifact(check, VALIDATION).to_pylist()
    assert sorted((r["seed"], r["scene_id"]) for r in rows) == [
        (0, "query-0"), (0, "train"), (1, "query-0"), (1, "train")
    ]  # fmt: skip
    assert [r["scene_id"] for r in read_artifact(verdicts, VERDICTS).to_pylist()] == [
        r["scene_id"] for r in rows
    ]

    # The user passed the training scene's plan and refused the asked scene's.
    judged = [{**r, "passed": r["scene_id"] == "train"} for r in rows]
    prov = Provenance("validate", "GridRobot", "x")
    write_artifact(verdicts, VERDICTS, build_table(VERDICTS, judged), prov)
    out = tmp_path / "proposals.parquet"
    result = run("propose", "--demos", training, "--weights", weights, "--optimized", plan,
                 "--verdicts", verdicts, "--out", out, "--prompts", ROOT / "prompts",
                 "--params", params)  # fmt: skip
    assert result.exit_code == 0, result.output
    learned = read_rewards(weights, WEIGHTS, scenes)
    asked = read_asked(training, scenes)
    for record in read_artifact(out, LM_RECORDS).to_pylist():
        key = (record["domain"], record["scenario"], record["seed"])
        (query_scene, query_demos), *_ = asked[key]
        shown = propose_prompt(ROOT / "prompts", query_scene, query_demos[0],
                               plans[key]["query-0"], learned[key].features,
                               learned[key].descriptions)  # fmt: skip
        first = json.loads(record["exchanges"])[0]["messages"][0]
        assert first["content"] == shown.user
