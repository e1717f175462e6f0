"""summarize on an imported recording: what was learned, with no hidden reward to score it."""

from tests.stages.conftest import fit_optimize_rank_validate, run
from tests.stages.test_import_demos import EXAMPLE, import_demos, small_params


def test_the_summary_lists_each_iterations_features_and_verdict(tmp_path):
    params, demos = small_params(tmp_path), tmp_path / "demos"
    assert import_demos(params, EXAMPLE / "demos.csv", EXAMPLE / "scene.yaml", demos).exit_code == 0
    result, validation, _ = fit_optimize_rank_validate(
        tmp_path, demos, params, "--mode", "demo-rank"
    )
    assert result.exit_code == 0, result.output
    weights, plan, out = tmp_path / "w.parquet", tmp_path / "o.parquet", tmp_path / "summary"
    args = ("summarize", "--demos", demos, "--weights", weights, "--validation", validation)
    result = run(*args, "--optimized", plan, "--out", out)
    assert result.exit_code == 0, result.output
    page = (out / "learned_reward_Spot_Kitchen_seed0.md").read_text()
    assert "What ALGAE learned from Kitchen (3 demonstrations)" in page
    assert "demo-rank: the largest fraction of the trajectory set" in page
    assert "| 0 | distance from the robot to the goal (`distance(goal)`, -" in page
    assert (out / "train_Spot_Kitchen_seed0.png").stat().st_size > 1000
    twice = run(*args, "--weights", weights, "--optimized", plan, "--out", tmp_path / "x")
    assert twice.exit_code == 1
    assert "one --weights, --validation and --optimized per iteration" in twice.output
    assert not (tmp_path / "x").exists()
