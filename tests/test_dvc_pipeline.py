"""The pipeline's structure: who may read the hidden true reward, and that DVC can load it."""

from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
LEARNING_STAGES = ("fit-irl", "optimize", "propose", "synthesize")
# The hidden reward lives in data/<Domain>/hidden/; the scene specs hold it too (their
# 'preference' section), so a learning stage may read neither.


def resolved_stages(root: Path):
    """(name, cmd, deps) of every stage, with foreach/matrix expanded by DVC itself."""
    from dvc.repo import Repo

    with Repo(str(root)) as repo:
        return [
            (stage.name, stage.cmd, [str(d.def_path) for d in stage.deps])
            for stage in repo.index.stages
        ]


def barrier_violations(stages) -> list[str]:
    found = []
    for name, cmd, deps in stages:
        if name.split("@")[0] not in LEARNING_STAGES:
            continue
        for dep in deps:
            if "/hidden/" in f"/{dep}/" or dep.rstrip("/") == "scenes" or dep.startswith("scenes/"):
                found.append(f"{name} depends on {dep}")
        for token in (cmd if isinstance(cmd, str) else " ".join(cmd)).split():
            if "/hidden/" in token or token.startswith("scenes/"):
                found.append(f"{name} passes {token}")
    return found


def test_learning_stages_never_read_the_hidden_reward():
    stages = resolved_stages(ROOT)
    names = {name.split("@")[0] for name, _, _ in stages}
    assert {"collect-demos", "fit-irl", "optimize", "validate", "sanity"} <= names
    assert barrier_violations(stages) == []


@pytest.mark.parametrize(
    ("dep", "cmd"),
    [
        ("data/GridRobot/hidden/true_reward.parquet", "algae fit-irl"),
        ("scenes/gridrobot_stove.yaml", "algae fit-irl"),
        (
            "data/GridRobot/demos",
            "algae fit-irl --features data/GridRobot/hidden/true_reward.parquet",
        ),
    ],
)
def test_the_barrier_check_catches_a_leak(tmp_path, dep, cmd):
    """The check above must fail on a pipeline where fit-irl can see the true reward."""
    pipeline = {"stages": {"fit-irl": {"cmd": cmd, "deps": [dep]}}}
    (tmp_path / "dvc.yaml").write_text(yaml.safe_dump(pipeline))
    (tmp_path / ".dvc").mkdir()
    (tmp_path / ".dvc" / "config").write_text("[core]\n    no_scm = true\n")
    assert barrier_violations(resolved_stages(tmp_path)) != []


def test_dvc_config_turns_off_analytics_and_update_checks():
    config = (ROOT / ".dvc" / "config").read_text()
    assert "analytics = false" in config and "check_update = false" in config
