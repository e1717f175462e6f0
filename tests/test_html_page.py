"""The offline HTML report: Table 1, the curves, ALGAE's added features and the figures."""

import json
import re

from algae.html_page import Figure, html_report
from algae.results import added_features, iterative, proposal_bases, table1
from tests.test_results import SEVERAL, rows

RUN = {"lm_backend": "offline", "lm_model": "smollm2", "lm_calls": 7, "seeds": 2}


def record(seed: int, iteration: int, status: str, name: str, query="synthesize") -> dict:
    return {
        "domain": "D",
        "scenario": "Stove",
        "seed": seed,
        "iteration": iteration,
        "query": query,
        "status": status,
        "name": name,
    }


def page(figures=(), added=None) -> str:
    evaluation = rows()
    return html_report(
        table1(evaluation, (), SEVERAL),
        iterative(evaluation, SEVERAL),
        RUN,
        added or {},
        figures,
        2,
    )


def test_the_page_carries_table1_the_curves_and_the_run():
    html = page()
    assert html.startswith("<!DOCTYPE html>") and html.rstrip().endswith("</html>")
    # Table 1 holds each method's cell as the Markdown table does: ALGAE at its final iteration
    goal = shift_table(html, "Goal")
    assert goal["D/Stove"]["ALGAE"] == "1.00 (0.00)"
    assert "<h3>D/Water+Dinosaur</h3>" in html and "<th>after 2</th>" in html
    assert "<td>offline</td>" in html and "<td>7</td>" in html


def test_the_page_opens_offline_and_escapes_what_it_shows():
    html = page(
        [
            Figure("figures/train_D_Stove_seed0.png", "D/Stove", 0),
            Figure("figures/train_D_Stove#2.png", "D/Stove", 1),
        ],
        {"D/<Stove>": {0: [(0, "proximity(stove, r=1.5) & <b>")]}},
    )
    assert "<script" not in html and "http://" not in html and "https://" not in html
    assert '<img src="figures/train_D_Stove_seed0.png"' in html
    assert '<img src="figures/train_D_Stove%232.png"' in html  # a '#' would cut the link
    assert "1: proximity(stove, r=1.5) &amp; &lt;b&gt;</td>" in html
    assert "D/&lt;Stove&gt;" in html


def test_added_features_are_algae_accepted_code_in_iteration_order():
    records = [
        record(0, 1, "accepted", "on(water)"),
        record(0, 0, "accepted", "distance(stove)"),
        record(1, 0, "failed", "broken"),
        record(1, 0, "accepted", "ignored", query="propose"),
    ]
    assert added_features(records) == {"D/Stove": {0: [(0, "distance(stove)"), (1, "on(water)")]}}
    html = page(added=added_features(records))
    assert "1: distance(stove)<br>2: on(water)" in html
    assert "broken" not in html and "ignored" not in html


def test_an_added_feature_shows_the_evidence_of_its_runners_up():
    basis = {
        "contrast": "...",
        "ranked": [
            {"name": "tilt(x)", "evidence": 3.91, "log_prior": -1.0, "posterior": 0.4},
            {"name": "on(water)", "evidence": 3.43, "log_prior": -0.5, "posterior": 0.6},
        ],
    }
    proposal = {
        **record(0, 0, "accepted", "on(water)", query="propose"),
        "exchanges": json.dumps([{"answer": "bad", "basis": {}}, {"answer": "ok", "basis": basis}]),
    }
    skipped = {**record(1, 0, "skipped", "", query="propose"), "exchanges": "[]"}
    bases = proposal_bases([proposal, skipped])
    assert bases == {("D/Stove", 0, 0): basis}  # the accepted answer is the last exchange
    added = added_features([record(0, 0, "accepted", "on(water)")])
    html = html_report(table1(rows(), (), SEVERAL), {}, RUN, added, [], 2, bases)
    assert "1: on(water) <span" in html and "(on(water) 3.43 / 0.60, tilt(x) 3.91 / 0.40)" in html


def shift_table(html: str, shift: str) -> dict[str, dict[str, str]]:
    """One shift's Table 1 from the page: {scenario: {method: cell}}."""
    start = html.index(f"<h3>{shift} shift</h3>")
    table = html[start : html.index("</table>", start)]
    methods = re.findall(r"<th>([^<]*)</th>", table)[1:]
    out = {}
    for scenario, cells in re.findall(r"<tr><td class=name>([^<]*)</td>(.*?)</tr>", table):
        out[scenario] = dict(zip(methods, re.findall(r"<td>([^<]*)</td>", cells), strict=True))
    return out


def test_table1_has_a_row_per_scenario_and_a_column_per_method_so_it_fits_the_page():
    html = page()
    for shift in ("Goal", "Object"):
        table = shift_table(html, shift)
        assert sorted(table) == ["D/Stove"]  # the iterative scenario is not in Table 1
        assert next(iter(table["D/Stove"])) == "ALGAE"
    assert "<th>D/Stove</th>" not in html  # no column per scenario: it would outgrow the page
    assert ".wide { overflow-x: auto" in html  # and were it still too wide, it scrolls alone


def test_the_seed_by_seed_table_marks_the_seeds_short_of_the_ceiling():
    view = {
        "D/Stove": {
            "goal": [
                {"seed": 0, "algae": 0.99, "ceiling": 1.0},
                {"seed": 1, "algae": 0.90, "ceiling": 1.0},
            ]
        }
    }
    evaluation = rows()
    html = html_report(table1(evaluation, (), SEVERAL), {}, RUN, {}, [], 2, per_seed=view)
    assert "ALGAE against the ceiling, seed by seed" in html
    assert "<td>0.99 / 1.00</td>" in html and "<td><b>0.90 / 1.00</b></td>" in html
    assert "seed by seed" not in page()  # no sanity report, no such table
