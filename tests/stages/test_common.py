"""What the stages share: the provenance's language-model backends."""

from types import SimpleNamespace

import pyarrow as pa

from algae.artifacts import FEATURES, Provenance, read_metadata, write_artifact
from stages.common import asked_backend, provenance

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
