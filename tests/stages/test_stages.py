import json

import pyarrow as pa
import pyarrow.parquet as pq
import yaml

from algae.artifacts import DEMOS, SCENES, TRUE_REWARD, WEIGHTS, read_artifact
from tests.stages.conftest import (
    ROOT,
    collect_demos,
    fit_optimize_rank_validate,
    run,
    small_params,
    validate,
)


def test_collect_demos_writes_visible_and_hidden_artifacts(collected):
    _, demos, hidden = collected
    scenes = read_artifact(demos / "scenes.parquet", SCENES).to_pylist()
    assert {r["seed"] for r in scenes} == {0, 1}
    assert sum(r["split"] == "train" for r in scenes) == 2
    for row in scenes:  # the learner-visible scene has no reward in it
        assert "preference" not in row["description"] and "weight" not in row["description"]
    states = read_artifact(demos / "demos.parquet", DEMOS)
    assert set(states.column("demo_id").to_pylist()) == {0, 1, 2}
    assert len(states) == 2 * 3 * 9
    truth = read_artifact(hidden, TRUE_REWARD).to_pylist()
    assert [r["feature"] for r in truth[:2]] == ["distance(goal)", "proximity(stove, r=1.5)"]
    assert not any(r["iterative"] for r in truth)  # one missing feature: a Table 1 scenario


def test_a_term_written_as_code_goes_to_the_hidden_reward_alone(tmp_path):
    """The TV scene's preference is its author's code: collect-demos keeps it in the hidden
    true reward, whole, and nothing the learner reads holds a word or a line of it."""
    params = small_params(
        tmp_path,
        seeds=[0],
        domains={"GridRobot": [str(ROOT / "scenes" / "gridrobot_tv.yaml")]},
        groups={"home": ["GridRobot"]},
    )
    demos, hidden = tmp_path / "demos", tmp_path / "hidden" / "true_reward.parquet"
    result = collect_demos(params, demos, hidden, group="home")
    assert result.exit_code == 0, result.output
    truth = read_artifact(hidden, TRUE_REWARD).to_pylist()
    assert [r["feature"] for r in truth] == ["distance(goal)", "between the sofa and the TV"]
    assert "def feature(states, scene):" in truth[1]["spec"]
    for path in demos.iterdir():
        visible = path.read_bytes()
        for secret in (b"def feature", b"sofa and the TV", b"line of sight", b"authored"):
            assert secret not in visible, (path.name, secret)


def test_same_seed_gives_byte_identical_parquet(tmp_path, collected):
    params, demos, hidden = collected
    again = tmp_path / "again"
    result = collect_demos(params, again / "demos", again / "hidden.parquet")
    assert result.exit_code == 0, result.output
    for name in ("scenes.parquet", "demos.parquet"):
        assert (demos / name).read_bytes() == (again / "demos" / name).read_bytes()
    assert hidden.read_bytes() == (again / "hidden.parquet").read_bytes()
    for out in (tmp_path / "w1.parquet", tmp_path / "w2.parquet"):
        assert run("fit-irl", "--demos", demos, "--out", out, "--params", params).exit_code == 0
    assert (tmp_path / "w1.parquet").read_bytes() == (tmp_path / "w2.parquet").read_bytes()


def test_a_domain_name_runs_that_domain_alone_and_an_unknown_name_is_refused(tmp_path, collected):
    """--group takes a group, or one domain of `domains` by hand: the same scenes and demos."""
    params, demos, _ = collected  # the group 'kitchen' holds GridRobot alone
    alone = tmp_path / "alone"
    result = collect_demos(params, alone / "demos", alone / "hidden.parquet", group="GridRobot")
    assert result.exit_code == 0, result.output
    for name in ("scenes.parquet", "demos.parquet"):
        assert (demos / name).read_bytes() == (alone / "demos" / name).read_bytes()
    result = collect_demos(params, alone / "x", alone / "x.parquet", group="Lavaland")
    assert result.exit_code != 0
    assert "'Lavaland' is neither a key of 'groups' nor a domain of 'domains'" in result.output
    assert "(groups: island, kitchen; domains: GridRobot, Island)" in result.output


def test_other_seed_gives_other_demos(tmp_path, collected):
    _, demos, _ = collected
    (tmp_path / "p").mkdir()
    params = small_params(tmp_path / "p", seeds=[7, 8])
    other = tmp_path / "other"
    assert collect_demos(params, other, tmp_path / "h.parquet").exit_code == 0
    assert (demos / "demos.parquet").read_bytes() != (other / "demos.parquet").read_bytes()


def test_fit_optimize_validate_chain(tmp_path, collected):
    params, demos, hidden = collected
    weights, plan, check = (tmp_path / n for n in ("w.parquet", "o.parquet", "v.parquet"))
    assert run("fit-irl", "--demos", demos, "--out", weights, "--params", params).exit_code == 0
    learned = read_artifact(weights, WEIGHTS).to_pylist()
    assert [r["feature"] for r in learned] == ["distance(goal)", "distance(goal)"]
    assert all(r["converged"] for r in learned)
    assert run("optimize", "--demos", demos, "--weights", weights, "--out", plan).exit_code == 0
    # distance to goal alone walks over the stove: no oracle mode may accept it.
    for mode in ("demo-compare", "oracle-optimum", "oracle"):
        result = validate(params, demos, plan, hidden, check, "--mode", mode)
        assert result.exit_code == 0, result.output
        rows = pq.read_table(check).to_pylist()
        assert {r["mode"] for r in rows} == {mode}
        assert not any(r["passed"] for r in rows)
        assert {r["demo_id"] == -1 for r in rows} == {mode != "oracle"}


def test_fit_irl_with_true_features_reaches_the_best_trajectory(tmp_path, collected):
    params, demos, hidden = collected
    out = tmp_path / "sanity.json"
    tests = hidden.with_name(f"test_scenes_{hidden.stem}.parquet")
    args = ("sanity", "--demos", demos, "--hidden", hidden, "--test-scenes", tests)
    result = run(*args, "--out", out, "--params", params)
    assert result.exit_code == 0, result.output
    report = json.loads(out.read_text())
    assert report["GridRobot"]["seeds"] == [0, 1]
    assert report["GridRobot"]["min_normalized_reward"] >= 0.99
    ceiling = report["GridRobot"]["under_shifts"]["Stove"]
    assert set(ceiling) == {"goal", "object"} and 0.0 <= ceiling["goal"]["mean"] <= 1.0
    assert set(ceiling["goal"]) == {"mean", "se"}
    missing = run("sanity", "--demos", demos, "--hidden", hidden, "--out", out)
    assert missing.exit_code != 0


def test_validate_passes_when_the_plan_is_a_demonstration(tmp_path, collected):
    """Feed a demonstration back as the 'optimized' trajectory: distance 0 must pass."""
    params, demos, hidden = collected
    table = pq.read_table(demos / "demos.parquet")
    from algae.artifacts import TRAJECTORIES, Provenance, build_table, write_artifact
    from algae.protocol import contrast_demo

    rows = []
    for seed in (0, 1):
        pick = contrast_demo(3, seed, 0, "Stove")
        for r in table.to_pylist():
            if r["seed"] == seed and r["demo_id"] == pick:
                rows.append(
                    {
                        **{
                            k: r[k]
                            for k in ("domain", "scenario", "seed", "scene_id", "t", "state")
                        },
                        "traj_index": 0,
                        "learned_reward": 0.0,
                    }
                )
    plan = tmp_path / "plan.parquet"
    write_artifact(
        plan, TRAJECTORIES, build_table(TRAJECTORIES, rows), Provenance("test", "GridRobot", "x")
    )
    out = tmp_path / "v.parquet"
    assert validate(params, demos, plan, hidden, out).exit_code == 0
    assert all(r["passed"] and r["distance"] == 0.0 for r in pq.read_table(out).to_pylist())


# Bad input: a clear message that names the file, a non-zero exit and nothing left behind.


def test_truncated_parquet_is_refused(tmp_path, collected):
    params, demos, _ = collected
    path = demos / "demos.parquet"
    path.write_bytes(path.read_bytes()[:100])
    out = tmp_path / "w.parquet"
    result = run("fit-irl", "--demos", demos, "--out", out, "--params", params)
    assert result.exit_code == 1
    assert str(path) in result.output and "not a readable Parquet file" in result.output
    assert not out.exists() and not list(tmp_path.glob(".w.parquet*"))


def test_missing_column_is_refused(tmp_path, collected):
    params, demos, _ = collected
    path = demos / "demos.parquet"
    pq.write_table(pq.read_table(path).drop_columns(["state"]), path)
    out = tmp_path / "w.parquet"
    result = run("fit-irl", "--demos", demos, "--out", out, "--params", params)
    assert result.exit_code == 1
    assert str(path) in result.output and "missing column 'state'" in result.output
    assert not out.exists()


def test_the_planner_demonstrator_walks_its_own_way_and_an_unknown_one_is_refused(
    tmp_path, collected
):
    """demos.demonstrator: planner draws other demonstrations in the same scenes; a name that
    is no demonstrator is refused before anything is written."""
    _, drawn, _ = collected
    data = yaml.safe_load(small_params(tmp_path).read_text())
    data["demos"]["demonstrator"] = "planner"
    planner = tmp_path / "planner.yaml"
    planner.write_text(yaml.safe_dump(data))
    demos, hidden = tmp_path / "planned", tmp_path / "hidden" / "planned.parquet"
    result = collect_demos(planner, demos, hidden)
    assert result.exit_code == 0, result.output
    scenes = read_artifact(demos / "scenes.parquet", SCENES)
    assert scenes.equals(read_artifact(drawn / "scenes.parquet", SCENES))  # the same scenes
    states = read_artifact(demos / "demos.parquet", DEMOS).column("state").to_pylist()
    assert states != read_artifact(drawn / "demos.parquet", DEMOS).column("state").to_pylist()
    data["demos"]["demonstrator"] = "me"
    planner.write_text(yaml.safe_dump(data))
    out = tmp_path / "never"
    result = collect_demos(planner, out, tmp_path / "never.parquet")
    assert result.exit_code == 1
    assert "field 'demos.demonstrator' is 'me', expected one of set, planner" in " ".join(
        result.output.split()
    )
    assert not out.exists()


def test_unknown_object_type_in_spec_is_refused(tmp_path):
    data = yaml.safe_load((ROOT / "scenes" / "gridrobot_stove.yaml").read_text())
    data["legend"]["X"] = "toaster"
    spec = tmp_path / "bad.yaml"
    spec.write_text(yaml.safe_dump(data))
    params = small_params(tmp_path, domains={"GridRobot": [str(spec)]})
    demos, hidden = tmp_path / "demos", tmp_path / "hidden.parquet"
    result = collect_demos(params, demos, hidden)
    assert result.exit_code == 1
    assert str(spec) in result.output and "unknown object type 'toaster'" in result.output
    assert not demos.exists() and not hidden.exists()


def test_missing_param_names_the_field(tmp_path, collected):
    _, demos, _ = collected
    data = yaml.safe_load((ROOT / "params.yaml").read_text())
    del data["irl"]
    params = tmp_path / "p.yaml"
    params.write_text(yaml.safe_dump(data))
    result = run("fit-irl", "--demos", demos, "--out", tmp_path / "w.parquet", "--params", params)
    assert result.exit_code == 1 and "missing field 'irl.l2'" in result.output


def test_every_step_has_help():
    for command in ("collect-demos", "fit-irl", "optimize", "validate", "sanity"):
        result = run(command, "--help")
        assert result.exit_code == 0 and "--demos" in result.output
    listing = run("--help").output
    assert all(c in listing for c in ("collect-demos", "fit-irl", "optimize", "validate"))


def test_states_of_the_wrong_length_are_refused(tmp_path, collected):
    params, demos, _ = collected
    path = demos / "demos.parquet"
    table = pq.read_table(path)
    rows = table.to_pylist()
    rows[4]["state"] = [1.0, 2.0, 3.0]
    pq.write_table(pa.Table.from_pylist(rows, schema=table.schema), path)
    result = run("fit-irl", "--demos", demos, "--out", tmp_path / "w.parquet", "--params", params)
    assert result.exit_code == 1
    assert str(path) in result.output and "mixes lengths [2, 3]" in result.output


def test_demo_rank_validation_needs_no_hidden_reward_and_verdicts_carry_only_passed(
    tmp_path, collected
):
    params, demos, _ = collected
    rank_params = params
    result, out, verdicts = fit_optimize_rank_validate(
        tmp_path, demos, rank_params, "--mode", "demo-rank"
    )
    assert result.exit_code == 0, result.output
    rows = pq.read_table(out).to_pylist()
    assert {r["mode"] for r in rows} == {"demo-rank"}
    assert all(0.0 <= r["distance"] <= 1.0 and r["epsilon"] == 0.02 for r in rows)
    assert pq.read_table(verdicts).column_names == ["domain", "scenario", "seed", "passed"]
    missing = run(
        "validate",
        "--mode",
        "demo-rank",
        "--demos",
        demos,
        "--optimized",
        tmp_path / "o.parquet",
        "--out",
        out,
        "--verdicts",
        verdicts,
        "--params",
        rank_params,
    )
    assert missing.exit_code == 1 and "needs --weights" in missing.output


def test_a_parameter_that_is_not_a_number_names_its_field(tmp_path, collected):
    params, demos, hidden = collected
    data = yaml.safe_load(params.read_text())
    data["validate"]["tolerance"] = "small"
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(data))
    weights, plan = tmp_path / "w.parquet", tmp_path / "o.parquet"
    assert run("fit-irl", "--demos", demos, "--out", weights, "--params", params).exit_code == 0
    assert run("optimize", "--demos", demos, "--weights", weights, "--out", plan).exit_code == 0
    result = validate(bad, demos, plan, hidden, tmp_path / "v.parquet")
    assert result.exit_code == 1
    assert "field 'validate.tolerance' should be a finite number, got 'small'" in result.output


def test_the_spec_flag_for_several_missing_features_reaches_the_hidden_reward(tmp_path):
    params = small_params(tmp_path, seeds=[0])
    demos, hidden = tmp_path / "demos", tmp_path / "hidden" / "true_reward.parquet"
    assert collect_demos(params, demos, hidden, group="island").exit_code == 0
    flags = {
        (r["scenario"], r["iterative"]) for r in read_artifact(hidden, TRUE_REWARD).to_pylist()
    }
    assert flags == {("Water", False), ("Water+Dinosaur", True)}
