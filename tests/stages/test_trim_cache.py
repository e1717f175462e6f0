"""trim-cache: the store of synthesized features' counts stays within its size."""

import numpy as np
import yaml

from algae.store import ArrayStore
from tests.stages.conftest import run, small_params


def test_trim_cache_keeps_the_store_within_its_size(tmp_path):
    store = ArrayStore(tmp_path / "cache")
    for key in ("aa1", "bb2", "cc3"):
        store.put(key, np.zeros(1 << 16))  # 512 KiB each
    params = small_params(tmp_path)
    data = yaml.safe_load(params.read_text())
    data["sandbox"] = {**data["sandbox"], "cache": str(tmp_path / "cache"), "cache_mb": 1}
    params.write_text(yaml.safe_dump(data))
    result = run("trim-cache", "--params", params)
    assert result.exit_code == 0, result.output
    assert len(list((tmp_path / "cache").glob("*/*.npy"))) == 1
    assert run("trim-cache", "--params", params, "--max-mb", 0).exit_code == 0
    assert not list((tmp_path / "cache").glob("*/*.npy"))
    del data["sandbox"]["cache_mb"]
    params.write_text(yaml.safe_dump(data))
    missing = run("trim-cache", "--params", params)
    assert missing.exit_code != 0 and "sandbox.cache_mb" in missing.output


def test_trim_cache_names_a_cache_field_that_is_not_a_folder(tmp_path):
    params = small_params(tmp_path)
    data = yaml.safe_load(params.read_text())
    data["sandbox"] = {**data["sandbox"], "cache": 7, "cache_mb": 1}
    params.write_text(yaml.safe_dump(data))
    result = run("trim-cache", "--params", params)
    assert result.exit_code != 0
    assert "field 'cache' is 7, expected a folder" in result.output
