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


def validate(params: Path, demos: Path, plan: Path, hidden: Path, out: Path):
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
    )
