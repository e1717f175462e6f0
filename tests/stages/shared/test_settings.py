"""What a stage reads from params.yaml: each field checked, with the file and field named."""

from pathlib import Path

import pytest

from algae.errors import AlgaeError
from stages.shared.settings import configure_sandbox, initial_features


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
    with pytest.raises(AlgaeError, match="field 'cache' is 3, expected a folder"):
        configure_sandbox({**section, "cpu_seconds": 10, "cache": 3})


def test_the_sandbox_cache_names_the_store_of_the_stage(tmp_path):
    from algae.features.values import run_code_with, runner_in_charge
    from algae.store import ArrayStore

    section = {"cpu_seconds": 10, "wall_seconds": 30, "memory_mb": 2048, "isolation": "bwrap"}
    with run_code_with(runner_in_charge()):  # what the stage puts in charge ends with the test
        configure_sandbox({**section, "cache": str(tmp_path)})
        assert runner_in_charge().store == ArrayStore(tmp_path)
        configure_sandbox({**section, "cache": ""})  # empty: counts kept in the process only
        assert runner_in_charge().store is None


@pytest.mark.parametrize("initial", [None, [], [3], "distance(goal)"])
def test_initial_features_must_list_names(initial):
    with pytest.raises(AlgaeError, match=r"field 'features\.initial' should list feature names"):
        initial_features({"features.initial": initial}, Path("params.yaml"))
    assert initial_features({"features.initial": ["distance(goal)"]}, Path("p"))[0].object == "goal"


def test_a_bad_workers_field_is_named(tmp_path):
    from tests.stages.conftest import collect_demos, small_params

    params = small_params(tmp_path, workers="many")
    result = collect_demos(params, tmp_path / "demos", tmp_path / "hidden" / "t.parquet")
    assert result.exit_code == 1
    assert "field 'workers' should be 'auto', 'ray' or a whole number >= 1, got 'many'" in (
        result.output
    )
