from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from stages.cli import app

ROOT = Path(__file__).resolve().parents[2]


def small_params(tmp_path: Path, **overrides) -> Path:
    data = yaml.safe_load((ROOT / "params.yaml").read_text())
    data["seeds"] = [0, 1]
    data["domains"] = {
        "GridRobot": [str(ROOT / "scenes" / "gridrobot_stove.yaml")],
        "Island": [
            str(ROOT / "scenes" / "island_water.yaml"),
            str(ROOT / "scenes" / "island_water_dinosaur.yaml"),
        ],
    }
    data["groups"] = {"kitchen": ["GridRobot"], "island": ["Island"]}
    data.update(overrides)
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def run(*args: str):
    result = CliRunner().invoke(app, [str(a) for a in args])
    return result


@pytest.fixture
def collected(tmp_path):
    """collect-demos for GridRobot into tmp_path; returns (params, demos dir, hidden file)."""
    params = small_params(tmp_path)
    demos, hidden = tmp_path / "demos", tmp_path / "hidden" / "true_reward.parquet"
    result = collect_demos(params, demos, hidden)
    assert result.exit_code == 0, result.output
    return params, demos, hidden


def collect_demos(params: Path, demos: Path, hidden: Path, group: str = "kitchen"):
    return run(
        "collect-demos",
        "--group",
        group,
        "--demos",
        demos,
        "--hidden",
        hidden,
        "--test-scenes",
        hidden.with_name(f"test_scenes_{hidden.stem}.parquet"),
        "--params",
        params,
    )


def validate(params: Path, demos: Path, plan: Path, hidden: Path, out: Path, *more: str):
    """validate with the headline protocol's judge unless `more` names a --mode."""
    if "--mode" not in more:
        headline = yaml.safe_load(Path(params).read_text())["protocols"][0]["validate"]
        more = ("--mode", headline, *more)
    return run(
        "validate",
        "--demos",
        demos,
        "--optimized",
        plan,
        "--hidden",
        hidden,
        "--out",
        out,
        "--verdicts",
        out.with_name(f"verdicts_{out.name}"),
        "--params",
        params,
        *more,
    )


def fit_optimize_rank_validate(tmp_path: Path, demos: Path, params: Path, *validate_args):
    """fit-irl, optimize, then validate with the learned weights (demo-rank when the params or
    validate_args say so); returns (validate's result, validation file, verdicts file)."""
    weights, plan = tmp_path / "w.parquet", tmp_path / "o.parquet"
    assert run("fit-irl", "--demos", demos, "--out", weights, "--params", params).exit_code == 0
    steps = ("optimize", "--demos", demos, "--weights", weights, "--out", plan)
    assert run(*steps, "--params", params).exit_code == 0
    out, verdicts = tmp_path / "v.parquet", tmp_path / "verdicts.parquet"
    result = run(
        "validate",
        *validate_args,
        "--demos",
        demos,
        "--optimized",
        plan,
        "--weights",
        weights,
        "--out",
        out,
        "--verdicts",
        verdicts,
        "--params",
        params,
    )
    return result, out, verdicts
