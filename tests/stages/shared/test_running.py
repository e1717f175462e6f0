"""How a stage runs: the provenance's language-model backends, the run pool."""

from types import SimpleNamespace

import pyarrow as pa

from algae.artifacts import FEATURES, Provenance, read_metadata, write_artifact
from stages.shared.running import asked_backend, provenance

OFFLINE = {"backend": "offline", "prior": "none"}


CLAUDE = {"backend": "anthropic", "model": "claude-sonnet-4-5"}


def features_file(path, backends: tuple[str, ...]):
    table = pa.table(
        {
            "domain": ["D"],
            "scenario": ["S"],
            "seed": [0],
            "feature": ["distance(goal)"],
            "spec": ['{"kind": "distance", "object": "goal"}'],
            "description": ["distance to the goal"],
            "added_in": [-1],
        }
    )
    write_artifact(path, FEATURES, table, Provenance("t", "D", "0", backends))
    return path


def test_provenance_joins_the_inputs_backends_with_the_stages_own(tmp_path):
    import json

    a = features_file(tmp_path / "a.parquet", (json.dumps(OFFLINE, sort_keys=True),))
    b = features_file(tmp_path / "b.parquet", ())
    made = provenance("fit-irl", "D", {}, inputs=[a, b, None])
    assert [json.loads(x) for x in made.lm_backends] == [OFFLINE]
    both = provenance("propose", "D", {}, inputs=[a], backend=CLAUDE)
    assert sorted(json.loads(x)["backend"] for x in both.lm_backends) == ["anthropic", "offline"]
    c = features_file(tmp_path / "c.parquet", both.lm_backends)
    assert read_metadata(c)["lm_backends"] == sorted([CLAUDE, OFFLINE], key=json.dumps)
    assert provenance("collect-demos", "D", {}).lm_backends == ()


def test_a_stage_that_asked_nothing_names_no_backend():
    session = SimpleNamespace(backend=SimpleNamespace(identity=CLAUDE))
    assert asked_backend(session, [{"n_exchanges": 0}, {"n_exchanges": 2}]) == CLAUDE
    assert asked_backend(session, [{"n_exchanges": 0}]) is None
    assert asked_backend(session, []) is None


def test_stages_on_two_workers_write_the_tables_of_a_serial_run(tmp_path):
    from algae.artifacts import DEMOS, SCENES, WEIGHTS, read_artifact
    from tests.stages.conftest import collect_demos, run, small_params

    tables = {}
    for workers in (1, 2):
        folder = tmp_path / f"w{workers}"
        folder.mkdir()
        params = small_params(folder, workers=workers)
        demos, hidden = folder / "demos", folder / "hidden" / "true_reward.parquet"
        assert collect_demos(params, demos, hidden).exit_code == 0
        weights = folder / "weights.parquet"
        result = run("fit-irl", "--demos", demos, "--out", weights, "--params", params)
        assert result.exit_code == 0, result.output
        tables[workers] = [
            read_artifact(demos / "scenes.parquet", SCENES),
            read_artifact(demos / "demos.parquet", DEMOS),
            read_artifact(weights, WEIGHTS),
        ]
    for serial, pooled in zip(tables[1], tables[2], strict=True):
        assert pooled.equals(serial)
