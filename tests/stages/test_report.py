import pytest

from algae.errors import AlgaeError
from stages.report import _joined_sanity, group_inputs


def test_the_report_reads_each_group_of_params_where_the_pipeline_writes_it(tmp_path):
    for group in ("mine", "theirs"):
        (tmp_path / group / "ours").mkdir(parents=True)
        (tmp_path / group / "ours" / "evaluation.parquet").write_bytes(b"")
    # iterations 0..2; propose 0..1
    found = group_inputs(tmp_path, ["mine"], fits=3, rounds=2, protocol="ours")
    assert found.evaluation == [tmp_path / "mine" / "ours" / "evaluation.parquet"]
    assert [p.relative_to(tmp_path).as_posix() for p in found.records] == [
        "mine/ours/iter-0/proposals.parquet",
        "mine/ours/iter-1/proposals.parquet",
        "mine/ours/iter-0/synthesis.parquet",
        "mine/ours/iter-1/synthesis.parquet",
        "mine/ours/baselines/lm_records.parquet",
    ]
    assert [p.parent.name for p in found.optimized] == ["iter-0", "iter-1", "iter-2"]
    assert found.sanity == [tmp_path / "mine" / "ours" / "sanity.json"]
    assert found.demos == [tmp_path / "mine" / "demos"]  # one folder, whatever the protocol
    assert [p.name for p in found.queries] == ["queries-0.parquet", "queries-1.parquet"]
    with pytest.raises(AlgaeError, match=r"group 'absent' of params\.yaml has not been evaluated"):
        group_inputs(tmp_path, ["mine", "absent"], fits=3, rounds=2, protocol="ours")
    with pytest.raises(AlgaeError, match="under protocol 'paper'"):
        group_inputs(tmp_path, ["mine"], fits=3, rounds=2, protocol="paper")


def test_the_protocols_of_params_are_a_list_of_named_protocols(tmp_path):
    from stages.report import protocol_names

    given = [{"name": "ours", "training": "training"}, {"name": "paper", "training": "demos"}]
    assert protocol_names(given, tmp_path / "p.yaml") == ["ours", "paper"]
    with pytest.raises(AlgaeError, match="field 'protocols' names a protocol twice"):
        protocol_names([given[0], given[0]], tmp_path / "p.yaml")
    with pytest.raises(AlgaeError, match="field 'protocols' should list protocols"):
        protocol_names({"ours": {}}, tmp_path / "p.yaml")


def test_the_groups_sanity_reports_join_into_one(tmp_path):
    one, two = tmp_path / "one.json", tmp_path / "two.json"
    one.write_text('{"GridRobot": {"seeds": [0]}}')
    two.write_text('{"JACO": {"seeds": [0]}}')
    assert set(_joined_sanity([one, two])) == {"GridRobot", "JACO"}
    with pytest.raises(AlgaeError, match="domain 'GridRobot' is in another sanity report"):
        _joined_sanity([one, one])


def test_queries_are_counted_per_column_over_the_runs_evaluated():
    from stages.report import _queries_line, queries_per_column

    rows = [{"domain": "D", "scenario": s, "seed": k} for s in ("A", "B") for k in (0, 1, 2)]
    query = {"domain": "D", "scenario": "A", "seed": 1}
    asked = queries_per_column(rows, [query, query, {**query, "seed": 2}])  # seed 1 asked twice
    assert asked["D/A"] == {"runs": 3, "asked": 2, "queries": 3, "per_run": 1.0}
    assert asked["D/B"]["asked"] == 0 and asked["D/B"]["queries"] == 0
    assert "D/A 3/3, D/B 0/3; 0.50 per run overall" in _queries_line(asked)


def test_figures_drawn_on_workers_are_the_bytes_a_serial_run_draws(tmp_path):
    from functools import partial

    from algae.figures import iterative_figure
    from algae.workers import Workers
    from stages.report import _drawn

    curves = {
        "ALGAE": [{"mean": 0.4, "se": 0.1}, {"mean": 0.9, "se": 0.05}],
        "Random": [{"mean": 0.2, "se": 0.1}, {"mean": 0.3, "se": 0.1}],
    }
    drawings = [
        (tmp_path / f"{name}.png", partial(iterative_figure, name, curves))
        for name in ("one", "two", "three")
    ]
    pooled = _drawn(drawings, Workers(processes=2))
    assert list(pooled) == [path for path, _ in drawings]
    assert all(png.startswith(b"\x89PNG") for png in pooled.values())
    assert pooled == _drawn(drawings, Workers(processes=1))
    assert len(set(pooled.values())) == 3  # each figure its own (the titles differ)
