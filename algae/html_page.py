"""The HTML report: Table 1, the iterative curves, what ALGAE added and every figure on one page.

`dvc plots show` writes its own page, but that page loads its scripts from the internet and
shows only the plots; this one opens offline (no scripts, no remote styles, figures by path
relative to the page) and carries the whole run, as reports/index.html beside the figures.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from html import escape
from urllib.parse import quote

from algae.results import (
    BEYOND_CAPTION,
    BEYOND_TITLE,
    SHORT_OF_CEILING,
    TABLE1_CAPTION,
    handover_caption,
    table1_by_shift,
)

_STYLE = """
body { font-family: sans-serif; margin: 2em; max-width: 90em; color: #222; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: right; }
th:first-child, td:first-child, td.name { text-align: left; }
tr.block td { border-top: 2px solid #444; }
figure { display: inline-block; margin: 0.5em; vertical-align: top; }
figure img { max-width: 36em; }
figcaption { font-size: 0.85em; color: #555; }
.wide { overflow-x: auto; max-width: 100%; }
"""


@dataclass(frozen=True)
class Figure:
    """A figure file relative to the page, and the Table 1 column and seed it belongs to."""

    path: str
    column: str
    seed: int | None = None


def html_report(
    table: dict,
    curves: dict,
    run: dict,
    added: dict[str, dict[int, list[tuple[int, str]]]],
    figures: Sequence[Figure],
    final_iteration: int,
    bases: dict[tuple[str, int, int], dict] | None = None,
    lm_use: Sequence[dict] = (),
    attempts: Sequence[dict] = (),
    per_seed: dict | None = None,
    other_protocols: dict[str, tuple[dict, dict]] | None = None,
    beyond: dict | None = None,
) -> str:
    """The page, from what `report` computes anyway (metrics' table and curves, run facts),
    with each added feature's runners-up where the backend said what it based them on."""
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8"><title>ALGAE run report</title>',
        f"<style>{_STYLE}</style></head><body>",
        "<h1>ALGAE run report</h1>",
        _run_facts(run, final_iteration),
        "<h2>Table 1: normalized true reward under test-time shifts</h2>",
        f"<p>{escape(TABLE1_CAPTION)} {escape(handover_caption(final_iteration))}</p>",
        _table1(table),
    ]
    if beyond:
        parts.append(f"<h2>{escape(BEYOND_TITLE)}</h2>")
        parts.append(f"<p>{escape(BEYOND_CAPTION)}</p>" + _table1(beyond))
    if per_seed:
        parts.append("<h2>ALGAE against the ceiling, seed by seed</h2>")
        parts.append(
            "<p>Each cell: ALGAE's mean over the seed's test scenes / the true-feature "
            f"ceiling's, from the same demonstrations; a gap of {SHORT_OF_CEILING:g} or more is "
            "in bold.</p>"
        )
        parts.append(_per_seed(per_seed))
    for title, (other_table, other_seeds) in (other_protocols or {}).items():
        parts.append(f"<h2>Table 1 under the {escape(title)}</h2>")
        parts.append(_table1(other_table))
        if other_seeds:
            parts.append(f"<h3>Seed by seed, {escape(title)}</h3>" + _per_seed(other_seeds))
    if curves:
        parts.append("<h2>Several missing features: normalized reward per iteration</h2>")
        for column, by_method in curves.items():
            parts.append(f"<h3>{escape(column)}</h3>" + _curve_table(by_method))
            parts += [_figure(f) for f in figures if f.column == column and f.seed is None]
    parts.append("<h2>What ALGAE added, per scenario and seed</h2>")
    parts.append(_added(added, bases or {}))
    parts.append("<h2>Language-model use per stage</h2>")
    parts.append(_lm_use(lm_use))
    parts.append("<h2>Queries that were re-asked or got no usable answer</h2>")
    parts.append(_attempts(attempts))
    parts.append("<h2>Training scenes: the demonstration beside the plan at each iteration</h2>")
    for column in dict.fromkeys(f.column for f in figures if f.seed is not None):
        parts.append(f"<h3>{escape(column)}</h3>")
        parts += [_figure(f) for f in figures if f.column == column and f.seed is not None]
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def _run_facts(run: dict, final_iteration: int) -> str:
    facts = [
        ("language-model backend", run.get("lm_backend", "")),
        ("model or prior", run.get("lm_model", "")),
        ("language-model exchanges (cached or not)", run.get("lm_calls", "")),
        ("seeds", run.get("seeds", "")),
        ("Table 1's protocol", run.get("protocol", "")),
        ("ALGAE iterations", final_iteration),
    ]
    rows = "".join(f"<tr><td>{escape(k)}</td><td>{escape(str(v))}</td></tr>" for k, v in facts)
    return f"<table>{rows}</table>"


def _table1(table: dict) -> str:
    """Table 1 as one table per shift, a row per scenario and a column per method
    (results.table1_by_shift), so that it fits the page however many scenarios it holds."""
    parts = []
    for shift, methods, rows in table1_by_shift(table):
        head = "<tr><th>Scenario</th>" + "".join(f"<th>{escape(m)}</th>" for m in methods)
        body = "".join(
            f"<tr><td class=name>{escape(column)}</td>"
            + "".join(f"<td>{escape(c)}</td>" for c in cells)
            + "</tr>"
            for column, cells in rows
        )
        parts.append(
            f"<h3>{escape(shift)} shift</h3><div class=wide><table>{head}</tr>{body}</table></div>"
        )
    return "".join(parts)


def _per_seed(per_seed: dict) -> str:
    """Table 1's columns as rows (one per shift), seeds as columns: whether a column's gap is
    one seed's or all of them."""
    seeds = sorted(
        {p["seed"] for by_shift in per_seed.values() for ps in by_shift.values() for p in ps}
    )
    head = "<tr><th>Scenario</th><th>Shift</th>" + "".join(f"<th>{s}</th>" for s in seeds)
    body = []
    for column, by_shift in per_seed.items():
        for shift, points in by_shift.items():
            by_seed = {p["seed"]: p for p in points}
            cells = []
            for seed in seeds:
                p = by_seed.get(seed)
                if p is None:
                    cells.append("<td></td>")
                    continue
                text = f"{p['algae']:.2f} / {p['ceiling']:.2f}"
                short = p["ceiling"] - p["algae"] >= SHORT_OF_CEILING
                cells.append(f"<td>{'<b>' + text + '</b>' if short else text}</td>")
            body.append(
                f"<tr><td>{escape(column)}</td><td class=name>{escape(shift)}</td>"
                + "".join(cells)
                + "</tr>"
            )
    return f"<div class=wide><table>{head}</tr>{''.join(body)}</table></div>"


def _curve_table(by_method: dict) -> str:
    n = max(len(points) for points in by_method.values())
    head = "<tr><th>Method</th>" + "".join(f"<th>after {k}</th>" for k in range(n)) + "</tr>"
    body = "".join(
        f"<tr><td>{escape(method)}</td>"
        + "".join(f"<td>{p['mean']:.2f} ({p['se']:.2f})</td>" for p in points)
        + "</tr>"
        for method, points in by_method.items()
    )
    return f"<table>{head}{body}</table>"


def _added(
    added: dict[str, dict[int, list[tuple[int, str]]]], bases: dict[tuple[str, int, int], dict]
) -> str:
    if not added:
        return "<p>ALGAE added no feature in this run.</p>"
    rows = []
    for column, by_seed in added.items():
        for seed, found in by_seed.items():
            # asked at iteration k, the feature is in the reward of iteration k + 1 on (the
            # curves' "after k + 1"): label it with that iteration
            names = "<br>".join(
                f"{k + 1}: {escape(name)}{_runners_up(bases.get((column, seed, k)), name)}"
                for k, name in found
            )
            rows.append(f"<tr><td>{escape(column)}</td><td>{seed}</td><td class=name>{names}</td>")
    head = (
        "<tr><th>Scenario</th><th>Seed</th>"
        "<th>k: the feature in the reward from iteration k on (asked for at k - 1); in grey, "
        "for it and the next candidates, where the backend said: evidence (nats of "
        "demonstration log-likelihood gained) / posterior (evidence and language prior)</th></tr>"
    )
    return f"<table>{head}{''.join(r + '</tr>' for r in rows)}</table>"


def _lm_use(rows: Sequence[dict]) -> str:
    if not rows:
        return "<p>No language-model records.</p>"
    names = [
        "runs",
        "exchanges",
        "unusable",
        "repeats",
        "input",
        "output",
        "cache_write",
        "cache_read",
    ]
    head = (
        "<tr><th>Stage</th><th>Iteration</th>"
        + "".join(f"<th>{n.replace('_', ' ')}</th>" for n in names)
        + "<th>estimated cost (USD)</th><th>saved by caching (USD)</th></tr>"
    )
    body = "".join(
        f"<tr><td>{escape(r['stage'])}</td><td>{r['iteration']}</td>"
        + "".join(f"<td>{r[n]}</td>" for n in names)
        + f"<td>{_cost(r['cost_usd'])}</td><td>{_cost(r.get('cache_saved_usd'))}</td></tr>"
        for r in rows
    )
    note = (
        "<p>Tokens as the backend reported them (the offline backend reports none), each "
        "question's once: a repeat is an exchange whose question an earlier one asked (the "
        "second protocol asks many of the first's), which the response cache answers at no "
        "cost. The cost uses the prices of params.yaml's lm.&lt;backend&gt;.prices, where "
        "given. What prompt caching "
        "saved: the cache reads at the input price less their read price, less the writes' "
        "premium over the input price (negative: writes that were not read enough).</p>"
    )
    return f"{note}<table>{head}{body}</table>"


def _cost(usd: float | None) -> str:
    return "" if usd is None else f"{usd:.4f}"


def _attempts(rows: Sequence[dict]) -> str:
    if not rows:
        return "<p>Every query was answered usably at the first attempt.</p>"
    head = (
        "<tr><th>Scenario</th><th>Seed</th><th>Stage</th><th>Iteration</th><th>Outcome</th>"
        "<th>each attempt: what was wrong with it</th></tr>"
    )
    body = "".join(
        f"<tr><td>{escape(r['column'])}</td><td>{r['seed']}</td><td>{escape(r['stage'])}</td>"
        f"<td>{r['iteration']}</td><td class=name>{escape(r['status'])}</td><td class=name>"
        + "<br>".join(f"{i + 1}: {escape(a)}" for i, a in enumerate(r["attempts"]))
        + "</td></tr>"
        for r in rows
    )
    return f"<div class=wide><table>{head}{body}</table></div>"


def _runners_up(basis: dict | None, chosen: str) -> str:
    if not basis or not basis.get("ranked"):
        return ""
    ranked = basis["ranked"]
    shown = [r for r in ranked if r["name"] == chosen][:1] + [
        r for r in ranked if r["name"] != chosen
    ][:3]
    text = ", ".join(f"{r['name']} {r['evidence']:.2f} / {r['posterior']:.2f}" for r in shown)
    return f' <span style="color:#777">({escape(text)})</span>'


def _figure(figure: Figure) -> str:
    caption = figure.column if figure.seed is None else f"{figure.column}, seed {figure.seed}"
    return (
        f'<figure><img src="{escape(quote(figure.path), quote=True)}" alt="{escape(caption)}">'
        f"<figcaption>{escape(caption)}</figcaption></figure>"
    )
