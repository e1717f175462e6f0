"""Aggregation into Table 1 and the iterative curve, and the metrics.json shape tools rely on."""

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from algae.artifact_rows import LearnedReward
from algae.errors import AlgaeError
from algae.features.spec import FeatureSpec
from algae.results import (
    CEILING,
    CELL_KEYS,
    GAP,
    cells_per_seed,
    iterative,
    learned_reward_markdown,
    mean_se,
    per_seed,
    split_tables,
    table1,
    table1_markdown,
    validation_caption,
)

ROOT = Path(__file__).resolve().parents[1]


#: The scenario of rows() with several missing features (its spec says `iterative: true`).
SEVERAL = {("D", "Water+Dinosaur")}


def rows():
    """Two seeds, one plain and one two-feature scenario, two test scenes per shift."""
    out = []
    for seed, bump in ((0, 0.0), (1, 0.2)):
        for scenario in ("Stove", "Water+Dinosaur"):
            for split in ("goal", "object"):
                for scene in range(2):
                    base = {
                        "domain": "D",
                        "scenario": scenario,
                        "seed": seed,
                        "scene_id": f"{split}-{scene}",
                        "split": split,
                        "traj_index": 0,
                    }
                    for k in range(3):
                        out.append(
                            {
                                **base,
                                "method": "ALGAE",
                                "iteration": k,
                                "normalized_reward": min(1.0, 0.4 + 0.3 * k + bump),
                                "final": k == 2,
                            }
                        )
                    for method, value in (("LM-Feature", 0.5), ("Random", 0.3)):
                        out.append(
                            {
                                **base,
                                "method": method,
                                "iteration": -1,
                                "normalized_reward": value + bump,
                                "final": True,
                            }
                        )
    return out


def flagged(rows: list[dict], authored: set[tuple[str, str]]) -> list[dict]:
    """rows() with the spec flags evaluate writes: iterative (SEVERAL) and authored."""
    return [
        {
            **r,
            "iterative": (r["domain"], r["scenario"]) in SEVERAL,
            "authored": (r["domain"], r["scenario"]) in authored,
        }
        for r in rows
    ]


def test_a_scenario_with_an_authored_term_leaves_table1_for_the_table_beside_it():
    moved = [{**r, "scenario": "TV"} for r in rows() if r["scenario"] == "Stove"]
    every = flagged(rows() + moved, {("D", "TV"), ("D", "Water+Dinosaur")})
    table, beyond = split_tables(every)
    assert set(table["ALGAE"]) == {"D/Stove"}
    assert set(beyond["ALGAE"]) == {"D/TV"}  # the iterative one feeds the curves alone
    assert beyond["ALGAE"]["D/TV"] == table["ALGAE"]["D/Stove"]  # the same rows, moved
    alone, none = split_tables(flagged(rows(), set()))
    assert alone == table and none == {}


def test_mean_and_standard_error_across_seeds():
    assert mean_se([1.0]) == {"mean": 1.0, "se": 0.0}
    result = mean_se([0.5, 0.7])
    assert result["mean"] == pytest.approx(0.6) and result["se"] == pytest.approx(0.1)


def test_every_cells_seeds_at_once_are_what_per_seed_gives_cell_by_cell():
    every = rows()
    cells = cells_per_seed(every)
    assert set(cells) == {tuple(r[k] for k in CELL_KEYS) for r in every}
    for key, seeds in cells.items():
        assert seeds == per_seed(every, **dict(zip(CELL_KEYS, key, strict=True)))


def test_table1_uses_algae_final_iteration_and_skips_multi_feature_scenarios():
    table = table1(rows(), (), SEVERAL)
    assert set(table) == {"ALGAE", "LM-Feature", "Random"}
    assert set(table["ALGAE"]) == {"D/Stove"}
    # seeds: min(1, 0.4 + 0.6) = 1.0 and min(1, 1.2) = 1.0
    assert table["ALGAE"]["D/Stove"]["goal"] == {"mean": 1.0, "se": 0.0}
    assert table["Random"]["D/Stove"]["object"] == pytest.approx({"mean": 0.4, "se": 0.1})
    text = table1_markdown(table)
    assert "| **Goal** | ALGAE | 1.00 (0.00) |" in text and "| **Object** |" in text


def test_iterative_curve_per_iteration_and_flat_prompting_baselines():
    curves = iterative(rows(), SEVERAL)
    assert set(curves) == {"D/Water+Dinosaur"}
    algae = [p["mean"] for p in curves["D/Water+Dinosaur"]["ALGAE"]]
    assert algae == pytest.approx([0.5, 0.8, 1.0])
    flat = curves["D/Water+Dinosaur"]["LM-Feature"]
    assert len(flat) == 3 and len({p["mean"] for p in flat}) == 1


def test_the_spec_flag_not_the_name_makes_a_scenario_iterative():
    """A '+' in a name used to decide; now only the spec's `iterative: true` does."""
    assert iterative(rows(), set()) == {}
    assert "D/Water+Dinosaur" in table1(rows(), (), set())["ALGAE"]
    assert set(iterative(rows(), {("D", "Stove")})) == {"D/Stove"}


def test_shipped_metrics_have_the_agreed_shape():
    metrics = json.loads((ROOT / "reports" / "metrics.json").read_text())
    assert set(metrics) == {
        "protocol",
        "table1",
        "beyond_vocabulary",
        "per_seed",
        "iterative",
        "other_protocols",
        "run",
        "queries",
        "lm_use",
    }
    protocols = yaml.safe_load((ROOT / "params.yaml").read_text())["protocols"]
    assert metrics["protocol"] == protocols[0]["name"]
    assert set(metrics["other_protocols"]) == {p["name"] for p in protocols[1:]}
    for other in metrics["other_protocols"].values():
        assert set(other) == {"table1", "beyond_vocabulary", "per_seed", "iterative"}
        assert set(other["table1"]) == set(metrics["table1"])
        assert set(other["beyond_vocabulary"]["ALGAE"]) == set(
            metrics["beyond_vocabulary"]["ALGAE"]
        )
    # the scenes whose preference is written as code have a table of their own, not Table 1's
    beyond = set(metrics["beyond_vocabulary"]["ALGAE"])
    assert beyond == {"GridRobot/TV", "JACO/UprightOverLaptop", "Spot/TuckNearPerson"}
    assert not beyond & set(metrics["table1"]["ALGAE"])
    seeds = yaml.safe_load((ROOT / "params.yaml").read_text())["seeds"]
    assert len(seeds) >= 10
    for by_shift in metrics["per_seed"].values():  # every seed of every column, both shifts
        assert set(by_shift) == {"goal", "object"}
        assert all([p["seed"] for p in points] == seeds for points in by_shift.values())
    stages = {(use["stage"], use["iteration"]) for use in metrics["lm_use"]}
    assert {("propose", 0), ("synthesize", 0), ("LM-Feature:lm_feature", -1)} <= stages
    assert all(use["cost_usd"] is None for use in metrics["lm_use"])  # offline: no prices
    rounds = len(yaml.safe_load((ROOT / "params.yaml").read_text())["queries"]["rounds"])
    for asked in metrics["queries"].values():  # at most one query per run and round
        assert set(asked) == {"runs", "asked", "queries", "per_run"}
        assert asked["asked"] <= asked["runs"] and asked["queries"] <= rounds * asked["asked"]
    methods = {"ALGAE", "Full-State", "LM-Feature", "LM-Reward", "Random"}
    assert set(metrics["table1"]) == methods | {CEILING, GAP}
    for method, cells in metrics["table1"].items():
        assert set(cells) == {
            "GridRobot/Stove",
            "Lavaland/Lava",
            "Island/Water",
            "JACO/Laptop",
            "JACO/Table",
            "JACO/Orientation",
            "JACO/Human",
            "Spot/GetWateringCan",
            "Spot/WaterPlant",
            "Spot/ThrowAwayRag",
            # scenes of our own
            "GridRobot/Spill",
            "JACO/Vase",
            "Spot/SleepingCat",
        }
        for cell in cells.values():
            assert set(cell) == {"goal", "object"}
            fields = {"mean"} if method == GAP else {"mean", "se"}
            assert all(set(v) == fields for v in cell.values())
    assert set(metrics["iterative"]) == {
        "Island/Water+Dinosaur",
        "JACO/Laptop+Orientation",
        "JACO/UprightOverLaptop+Human",  # an authored term and a vocabulary one
    }
    for curves in metrics["iterative"].values():
        assert {"ALGAE", "LM-Feature", "LM-Reward"} <= set(curves)
        assert all(isinstance(v, float) for v in curves["ALGAE"])
    assert set(metrics["run"]) == {"lm_backend", "lm_model", "lm_calls", "seeds", "protocol"}


def test_columns_follow_the_domains_order_then_the_evaluation_order():
    renamed = [{**r, "domain": "Zeta"} for r in rows()] + [{**r, "domain": "Alpha"} for r in rows()]
    several = {(d, "Water+Dinosaur") for d in ("Zeta", "Alpha")}
    table = table1(renamed, (), several)
    assert list(table["ALGAE"]) == ["Zeta/Stove", "Alpha/Stove"]
    assert table1_markdown(table).index("Zeta/Stove") < table1_markdown(table).index("Alpha")
    # params.yaml's order of domains comes first
    ordered = table1(renamed, ["Alpha", "Zeta"], several)
    assert list(ordered["ALGAE"]) == ["Alpha/Stove", "Zeta/Stove"]


def test_the_learned_reward_page_says_what_each_validation_statistic_is():
    reward = LearnedReward(
        (FeatureSpec("distance", "goal"),), ("to the goal",), np.array([-1.5]), -3.0, True
    )
    check = {"mode": "oracle", "distance": 0.05, "epsilon": 0.1, "passed": True}
    page = learned_reward_markdown("Kitchen", 3, [reward], [check])
    assert "oracle: the distance in true-feature space" in page
    assert "| 0 | to the goal (`distance(goal)`, -1.5) | -3.00 | 0.050 | 0.100 | yes |" in page
    assert validation_caption(check) == "oracle distance 0.050"
    assert validation_caption({**check, "mode": "demo-rank"}) == "worst demo in top 5.0%"
    with pytest.raises(AlgaeError, match="validation mode 'vibes'"):
        learned_reward_markdown("Kitchen", 3, [reward], [{**check, "mode": "vibes"}])
    with pytest.raises(AlgaeError, match="1 weights files but 2 validation files"):
        learned_reward_markdown("Kitchen", 3, [reward], [check, check])


def test_the_ceiling_row_comes_from_sanity_and_the_gap_is_algae_minus_it():
    from algae.results import with_ceiling

    table = {"ALGAE": {"D/S": {"goal": {"mean": 0.9, "se": 0.01}}}}
    sanity = {"D": {"under_shifts": {"S": {"goal": {"mean": 0.95, "se": 0.0}}, "T": {}}}}
    out = with_ceiling(table, sanity)
    assert out[CEILING] == {"D/S": {"goal": {"mean": 0.95, "se": 0.0}}}  # T has no column
    assert out[GAP]["D/S"]["goal"]["mean"] == pytest.approx(-0.05)
    assert "-0.05" in table1_markdown(out)


def test_the_summary_holds_a_few_numbers_per_shift_and_curve():
    from algae.results import summary, with_ceiling

    sanity = {"D": {"under_shifts": {"S": {"goal": {"mean": 1.0, "se": 0.0}}}}}
    table = with_ceiling(table1(rows(), (), SEVERAL), sanity)
    got = summary(table, iterative(rows(), SEVERAL))
    assert set(got) <= {"algae_mean", "gap_to_ceiling", "iterative_last"}
    assert set(got["algae_mean"]) <= {"goal", "object"}
    assert got["iterative_last"]["D/Water+Dinosaur"] == pytest.approx(1.0)


def _record(query, iteration, status, exchanges, seed=0):
    import json

    return {
        "domain": "GridRobot",
        "scenario": "Stove",
        "seed": seed,
        "query": query,
        "iteration": iteration,
        "status": status,
        "reason": "" if status == "accepted" else "no usable code: it calls open",
        "exchanges": json.dumps(exchanges),
    }


def test_lm_use_sums_tokens_per_stage_and_prices_them():
    from algae.results import lm_use

    usage = {"input_tokens": 1000, "output_tokens": 100, "cache_read_input_tokens": 4000}
    records = [
        _record("propose", 0, "accepted", [{"usage": usage}]),
        _record(
            "propose",
            0,
            "accepted",
            [{"usage": usage, "parse_error": "no JSON"}, {"usage": usage}],
            seed=1,
        ),
        _record("synthesize", 0, "skipped", []),
    ]
    prices = {"input": 3.0, "output": 15.0, "cache_read": 0.3}
    propose, synthesize = lm_use(records, prices)
    assert propose["runs"] == 2 and propose["exchanges"] == 3 and propose["unusable"] == 1
    assert (propose["input"], propose["output"], propose["cache_read"]) == (3000, 300, 12000)
    assert propose["cost_usd"] == round((3000 * 3.0 + 300 * 15.0 + 12000 * 0.3) / 1e6, 4)
    assert synthesize["exchanges"] == 0 and synthesize["cost_usd"] == 0.0
    assert propose["cache_saved_usd"] == round(12000 * (3.0 - 0.3) / 1e6, 4)
    assert lm_use(records, None)[0]["cost_usd"] is None
    assert lm_use(records, None)[0]["cache_saved_usd"] is None


def test_lm_use_counts_a_question_asked_again_once():
    """The response cache answers a question a run asked before (the second protocol asks
    many of the first's, by the same key): it reaches no backend and costs nothing, so its
    tokens count once, where it was first asked, and the repeat is counted apart."""
    from algae.results import lm_use

    usage = {"input_tokens": 1000, "output_tokens": 100}
    asked = {"key": "q1", "usage": usage}
    records = [
        _record("LM-Feature:synthesize", -1, "accepted", [asked, {"key": "q2", "usage": usage}]),
        _record("LM-Feature:synthesize", -1, "accepted", [asked], seed=1),
        _record("propose", 0, "accepted", [asked, {"usage": usage}]),
    ]
    baseline, propose = lm_use(records, {"input": 3.0, "output": 15.0})
    assert (baseline["exchanges"], baseline["repeats"]) == (3, 1)
    assert (baseline["input"], baseline["output"]) == (2000, 200)
    assert (propose["exchanges"], propose["repeats"], propose["input"]) == (2, 1, 1000)
    assert baseline["cost_usd"] == round((2000 * 3.0 + 200 * 15.0) / 1e6, 4)


def test_priced_bills_a_cache_price_params_do_not_give_as_input():
    from algae.results import lm_use, priced

    tokens = {"input": 1000, "output": 100, "cache_write": 2000, "cache_read": 4000}
    assert priced(tokens, {"input": 3.0, "output": 15.0}) == (7000 * 3.0 + 100 * 15.0) / 1e6
    assert (
        priced(tokens, {"input": 3.0, "output": 15.0, "cache_write": 3.75})
        == (5000 * 3.0 + 2000 * 3.75 + 100 * 15.0) / 1e6
    )
    usage = {"input_tokens": 1000, "cache_read_input_tokens": 4000}
    (use,) = lm_use([_record("propose", 0, "accepted", [{"usage": usage}])], {"input": 3.0})
    assert use["cost_usd"] == round(5000 * 3.0 / 1e6, 4)  # reads billed as input, not free


def test_cache_saving_charges_writes_that_were_not_read():
    from algae.results import cache_saving

    prices = {"input": 3.0, "cache_write": 3.75, "cache_read": 0.3}
    assert cache_saving({"cache_write": 1000}, prices) == -750.0  # written, never read
    # one read of what was written pays for the write: 2.7 saved against 0.75 spent per token
    assert cache_saving({"cache_write": 1000, "cache_read": 1000}, prices) == 1950.0
    # a provider with no write premium (OpenAI caches by itself): reads only save
    assert cache_saving({"cache_read": 1000}, {"input": 2.5, "cache_read": 1.25}) == 1250.0


def test_attempts_that_failed_lists_each_attempts_problem():
    from algae.results import attempts_that_failed

    records = [
        _record("synthesize", 1, "accepted", [{"rejection": "calls open"}, {}]),
        _record("synthesize", 1, "failed", [{"parse_error": "no block"}]),
        _record("propose", 1, "accepted", [{}]),
    ]
    reasked, failed = attempts_that_failed(records)
    assert reasked["attempts"] == ["calls open", "used"] and reasked["status"] == "accepted"
    assert failed["attempts"] == ["no block"] and failed["column"] == "GridRobot/Stove"


def test_attempts_that_failed_come_in_column_seed_and_iteration_order():
    """The order the records files are read in (how params.yaml groups the domains) does not
    change the table."""
    from algae.results import attempts_that_failed

    records = [
        {**_record("propose", 2, "failed", [{"parse_error": "x"}]), "seed": 1},
        _record("propose", 1, "failed", [{"parse_error": "y"}]),
        {**_record("propose", 1, "failed", [{"parse_error": "z"}]), "domain": "Island"},
    ]
    order = [(a["column"], a["seed"], a["iteration"]) for a in attempts_that_failed(records)]
    assert order == sorted(order) and len(order) == 3


def test_the_seed_by_seed_view_pairs_algae_with_the_ceiling_of_the_same_seed():
    from algae.results import seed_by_seed

    sanity = {
        "D": {
            "per_seed_under_shifts": {
                "Stove": {"goal": {"0": 1.0, "1": 0.9}, "object": {"0": 1.0}},
                "Water+Dinosaur": {"goal": {"0": 1.0}},
            }
        }
    }
    view = seed_by_seed(rows(), sanity, ["D/Stove"])
    assert set(view) == {"D/Stove"}  # only Table 1's columns
    # ALGAE's final iteration (k = 2): 0.4 + 0.6 (capped at 1) and, seed 1, 1.0 as well
    assert view["D/Stove"]["goal"] == [
        {"seed": 0, "algae": 1.0, "ceiling": 1.0},
        {"seed": 1, "algae": 1.0, "ceiling": 0.9},
    ]
    assert view["D/Stove"]["object"] == [{"seed": 0, "algae": 1.0, "ceiling": 1.0}]


def test_the_person_like_judges_statistic_is_said_in_words():
    check = {"mode": "demo-compare", "distance": -0.01, "epsilon": 0.02, "passed": True}
    assert validation_caption(check) == "short of the demos by -0.010"
    reward = LearnedReward(
        (FeatureSpec("distance", "goal"),), ("to the goal",), np.array([-1.5]), -3.0, True
    )
    page = learned_reward_markdown("Kitchen", 3, [reward], [check])
    assert "demo-compare: how far the optimized trajectory's hidden reward falls short" in page


def test_the_readme_quotes_the_committed_results():
    """The README's results come from reports/metrics.json (scripts/readme-results writes
    them): typed-in numbers would drift from what the pipeline wrote."""
    from algae.results import headline_markdown

    metrics = json.loads((ROOT / "reports" / "metrics.json").read_text())
    readme = (ROOT / "README.md").read_text()
    block = readme.split("<!-- results:begin -->\n")[1].split("<!-- results:end -->")[0]
    assert block == headline_markdown(metrics)


def test_the_results_block_gives_every_protocol_each_shift_and_the_gap():
    from algae.results import headline_markdown

    table = {
        "ALGAE": {"D/S": {"goal": {"mean": 0.9, "se": 0.0}, "object": {"mean": 1.0, "se": 0.0}}},
        CEILING: {"D/S": {"goal": {"mean": 1.0, "se": 0.0}, "object": {"mean": 1.0, "se": 0.0}}},
        GAP: {"D/S": {"goal": {"mean": -0.1}, "object": {"mean": 0.0}}},
        "Random": {"D/S": {"goal": {"mean": 0.5, "se": 0.0}}},
    }
    text = headline_markdown(
        {"protocol": "ours", "table1": table, "other_protocols": {"paper": {"table1": table}}}
    )
    assert "| `ours` | goal | 0.900 | 1.000 | -0.100 | 1 of 1 |" in text
    assert "| `paper` | object | 1.000 | 1.000 | +0.000 | 0 of 1 |" in text
    assert text.count("\n") == 2 + 4


def test_table1_shows_what_each_run_hands_over_not_its_last_iteration():
    """A run whose last feature made its plan worse hands over an earlier reward (evaluate's
    `final`): Table 1 scores that one, the curves still every iteration."""
    marked = [
        {**r, "final": r["method"] != "ALGAE" or r["iteration"] == (1 if r["seed"] == 0 else 2)}
        for r in flagged(rows(), set())
    ]
    table = table1(marked, (), SEVERAL)
    last = table1(flagged(rows(), set()), (), SEVERAL)
    seeds = {r["seed"] for r in marked}
    for shift in ("goal", "object"):
        per_seed = {
            seed: np.mean(
                [
                    r["normalized_reward"]
                    for r in marked
                    if r["final"] and r["method"] == "ALGAE" and r["seed"] == seed
                    and r["scenario"] == "Stove" and r["split"] == shift
                ]
            )
            for seed in seeds
        }  # fmt: skip
        assert table["ALGAE"]["D/Stove"][shift] == mean_se(list(per_seed.values()))
        assert table["ALGAE"]["D/Stove"][shift]["mean"] < last["ALGAE"]["D/Stove"][shift]["mean"]
        assert table["LM-Feature"] == last["LM-Feature"]
