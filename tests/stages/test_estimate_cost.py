"""estimate-cost: a network run's questions, tokens and price, from an offline run's records."""

import json

import pyarrow as pa
import yaml

from algae.artifacts import LM_RECORDS, Provenance, build_table, params_hash, write_artifact
from tests.stages.conftest import run, small_params


def records_file(path, query, users):
    rows = []
    for seed, user in enumerate(users):
        row = {c.name: "" for c in LM_RECORDS.columns if c.type == pa.string()}
        first = {"system": "s" * 40, "messages": [{"role": "user", "content": user}], "answer": "a"}
        row |= {"domain": "GridRobot", "scenario": "Stove", "seed": seed, "iteration": 0}
        row |= {"query": query, "status": "accepted", "confidence": 0.5}
        row |= {"exchanges": json.dumps([first]), "input_tokens": 0, "output_tokens": 0}
        row |= {"n_exchanges": 1}
        rows.append(row)
    prov = Provenance(stage="test", domain="GridRobot", params_hash=params_hash({}))
    path.parent.mkdir(parents=True, exist_ok=True)
    write_artifact(path, LM_RECORDS, build_table(LM_RECORDS, rows), prov)


def test_estimate_cost_prices_each_first_question_once(tmp_path):
    params = small_params(tmp_path)
    data = tmp_path / "data"
    # the same question under both protocols: the cache answers the second
    for protocol in ("ours", "paper"):
        records_file(
            data / "kitchen" / protocol / "iter-0" / "proposals.parquet",
            "propose",
            ["u" * 400, "v" * 800],
        )
    out = tmp_path / "estimate.json"
    result = run("estimate-cost", "--data", data, "--params", params, "--out", out)
    assert result.exit_code == 0, result.output
    assert "propose" in result.output and "claude" in result.output
    propose, summed = json.loads(out.read_text())["queries"]
    assert propose["questions"] == 2 and summed["query"] == "all"
    assert propose["input"] > (40 + 400 + 40 + 800) / 4  # and the answer tool's definition
    assert propose["cost_usd"] > 0 and propose["cost_at_most_usd"] > propose["cost_usd"]


def test_estimate_cost_says_what_it_is_missing(tmp_path):
    params = small_params(tmp_path)
    empty = run("estimate-cost", "--data", tmp_path / "nothing", "--params", params)
    assert empty.exit_code != 0 and "no language-model records" in empty.output
    assert "make pipeline" in empty.output
    wrong = run("estimate-cost", "--backend", "offline", "--params", params)
    assert wrong.exit_code != 0 and "expected one of" in wrong.output


def test_estimate_cost_needs_the_backends_prices(tmp_path):
    params = small_params(tmp_path)
    data = yaml.safe_load(params.read_text())
    del data["lm"]["openai"]["prices"]
    params.write_text(yaml.safe_dump(data))
    result = run("estimate-cost", "--backend", "openai", "--params", params)
    assert result.exit_code != 0 and "lm.openai: field 'prices' is missing" in result.output
