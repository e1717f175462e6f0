from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from algae.artifacts import (
    LM_RECORDS,
    TRAJECTORIES,
    VALIDATION,
    WEIGHTS,
    Provenance,
    build_table,
    params_hash,
    read_artifact,
    read_metadata,
    write_artifact,
    write_artifacts,
    write_text,
)
from algae.errors import AlgaeError

PROV = Provenance(stage="test", domain="GridRobot", params_hash=params_hash({"a": 1}))


def validation_rows(n=2):
    return [
        {
            "domain": "GridRobot",
            "scenario": "Stove",
            "seed": i,
            "mode": "oracle",
            "demo_id": 0,
            "distance": 0.5,
            "epsilon": 0.1,
            "passed": False,
        }
        for i in range(n)
    ]


def test_round_trip_keeps_rows_and_provenance(tmp_path):
    path = tmp_path / "v.parquet"
    write_artifact(path, VALIDATION, build_table(VALIDATION, validation_rows()), PROV)
    table = read_artifact(path, VALIDATION)
    assert table.to_pylist() == validation_rows()
    meta = read_metadata(path)
    assert meta["kind"] == "validation" and meta["stage"] == "test"
    assert meta["params_hash"] == params_hash({"a": 1})
    assert not list(tmp_path.glob(".*tmp*"))


def test_reading_the_wrong_kind_names_both(tmp_path):
    path = tmp_path / "v.parquet"
    write_artifact(path, VALIDATION, build_table(VALIDATION, validation_rows()), PROV)
    with pytest.raises(AlgaeError, match=r"holds a 'validation' artifact, expected 'weights'"):
        read_artifact(path, WEIGHTS)


def test_missing_column_names_file_and_column(tmp_path):
    path = tmp_path / "v.parquet"
    write_artifact(path, VALIDATION, build_table(VALIDATION, validation_rows()), PROV)
    table = pq.read_table(path)
    pq.write_table(table.drop_columns(["distance"]), path)
    with pytest.raises(AlgaeError) as info:
        read_artifact(path, VALIDATION)
    assert str(path) in str(info.value) and "missing column 'distance'" in str(info.value)


def test_wrong_type_names_expected_type(tmp_path):
    path = tmp_path / "v.parquet"
    write_artifact(path, VALIDATION, build_table(VALIDATION, validation_rows()), PROV)
    table = pq.read_table(path)
    i = table.column_names.index("seed")
    pq.write_table(table.set_column(i, "seed", pa.array(["0", "1"])), path)
    with pytest.raises(AlgaeError, match="column 'seed' has type string, expected int64"):
        read_artifact(path, VALIDATION)


def test_truncated_file_is_a_clear_error(tmp_path):
    path = tmp_path / "v.parquet"
    write_artifact(path, VALIDATION, build_table(VALIDATION, validation_rows()), PROV)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(AlgaeError, match="not a readable Parquet file"):
        read_artifact(path, VALIDATION)


def test_foreign_parquet_is_rejected(tmp_path):
    path = tmp_path / "x.parquet"
    pq.write_table(pa.table({"a": [1]}), path)
    with pytest.raises(AlgaeError, match="not an algae artifact"):
        read_artifact(path, VALIDATION)


def test_failed_multi_write_leaves_nothing(tmp_path):
    good = build_table(VALIDATION, validation_rows())
    bad = good.drop_columns(["passed"])
    first, second = tmp_path / "a.parquet", tmp_path / "b.parquet"
    with pytest.raises(AlgaeError, match="missing column 'passed'"):
        write_artifacts([(first, VALIDATION, good, PROV), (second, VALIDATION, bad, PROV)])
    assert list(tmp_path.iterdir()) == []


def test_writing_is_deterministic(tmp_path):
    table = build_table(VALIDATION, validation_rows())
    write_artifact(tmp_path / "a.parquet", VALIDATION, table, PROV)
    write_artifact(tmp_path / "b.parquet", VALIDATION, table, PROV)
    assert (tmp_path / "a.parquet").read_bytes() == (tmp_path / "b.parquet").read_bytes()


def test_a_write_that_fails_midway_leaves_no_temporary_file(tmp_path, monkeypatch):
    def broken_write(self, data):
        with open(self, "wb") as half:
            half.write(data[:10])
        raise OSError("disk full")

    monkeypatch.setattr(Path, "write_bytes", broken_write)
    with pytest.raises(OSError, match="disk full"):
        write_artifact(
            tmp_path / "v.parquet", VALIDATION, build_table(VALIDATION, validation_rows()), PROV
        )
    assert list(tmp_path.iterdir()) == []


def test_a_number_that_is_not_finite_names_the_column_and_the_row(tmp_path):
    rows = validation_rows(3)
    rows[2]["distance"] = float("nan")
    with pytest.raises(AlgaeError, match=r"column 'distance' .* not finite .* row 2 .*seed=2"):
        write_artifact(tmp_path / "v.parquet", VALIDATION, build_table(VALIDATION, rows), PROV)
    path = tmp_path / "w.parquet"  # written bypassing the writer's checks
    rows = validation_rows()
    rows[0]["distance"] = float("inf")
    table = build_table(VALIDATION, rows)
    meta = {b"algae": Provenance("test", "GridRobot", "x").as_json(VALIDATION)}
    pq.write_table(table.replace_schema_metadata(meta), path)
    with pytest.raises(AlgaeError, match=rf"{path}: column 'distance' .* not finite"):
        read_artifact(path, VALIDATION)


def test_a_state_that_is_not_finite_is_refused(tmp_path):
    row = {"domain": "GridRobot", "scenario": "Stove", "seed": 0, "scene_id": "train"}
    rows = [
        {**row, "traj_index": 0, "t": t, "state": [0.0, float(t)], "learned_reward": 1.0}
        for t in range(3)
    ]
    rows[1]["state"] = [0.0, float("nan")]
    with pytest.raises(AlgaeError, match=r"column 'state' .* not finite .* row 1"):
        write_artifact(tmp_path / "o.parquet", TRAJECTORIES, build_table(TRAJECTORIES, rows), PROV)


def test_nan_where_it_means_none_is_kept(tmp_path):
    assert [c.name for c in LM_RECORDS.columns if c.allow_nan] == ["confidence"]
    row = {c.name: "" for c in LM_RECORDS.columns if c.type == pa.string()}
    row |= {"domain": "GridRobot", "scenario": "Stove", "seed": 0, "iteration": 0}
    row |= {"status": "skipped", "confidence": float("nan")}
    row |= {"input_tokens": 0, "output_tokens": 0, "n_exchanges": 0}
    path = tmp_path / "lm.parquet"
    write_artifact(path, LM_RECORDS, build_table(LM_RECORDS, [row]), PROV)
    (back,) = read_artifact(path, LM_RECORDS).to_pylist()
    assert back["confidence"] != back["confidence"]  # NaN, kept


def test_a_repeated_row_key_is_refused(tmp_path):
    rows = validation_rows(2)
    rows[1]["seed"] = 0
    with pytest.raises(AlgaeError, match=r"appear more than once, e.g. .*'seed': 0"):
        write_artifact(tmp_path / "v.parquet", VALIDATION, build_table(VALIDATION, rows), PROV)


def test_a_folder_in_the_way_replaces_no_output(tmp_path):
    first, second = tmp_path / "a.parquet", tmp_path / "b.parquet"
    write_artifact(first, VALIDATION, build_table(VALIDATION, validation_rows(1)), PROV)
    before = first.read_bytes()
    second.mkdir()
    table = build_table(VALIDATION, validation_rows(2))
    with pytest.raises(AlgaeError, match=rf"{second}: is a folder"):
        write_artifacts([(first, VALIDATION, table, PROV), (second, VALIDATION, table, PROV)])
    assert first.read_bytes() == before
    assert not list(tmp_path.glob(".*tmp*"))


def test_a_value_outside_a_columns_fixed_set_is_refused(tmp_path):
    rows = validation_rows(1)
    rows[0]["mode"] = "Oracle"
    with pytest.raises(AlgaeError, match=r"column 'mode' holds \['Oracle'\], expected one of"):
        write_artifact(tmp_path / "v.parquet", VALIDATION, build_table(VALIDATION, rows), PROV)


def test_a_file_where_the_output_folder_should_be_is_named(tmp_path):
    (tmp_path / "reports").write_text("not a folder")
    with pytest.raises(AlgaeError, match="reports: is a file, where a folder for outputs"):
        write_text(tmp_path / "reports" / "table1.md", "# Table 1")
