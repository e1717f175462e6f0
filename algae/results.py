"""Aggregate evaluation rows into the paper's Table 1, the iterative curve and metrics.json."""

from __future__ import annotations

import itertools
from collections.abc import Collection, Iterable, Mapping, Sequence

import numpy as np

from algae.artifacts import METHODS
from algae.errors import AlgaeError

SHIFTS = ("goal", "object")
PROMPTING_ONLY = ("LM-Feature", "LM-Reward")


def mean_se(values: Sequence[float]) -> dict[str, float]:
    """Mean and standard error (sample std / sqrt(n)) across seeds; se 0 for one seed."""
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        raise AlgaeError("report: no evaluation rows for a cell that should have them")
    se = float(v.std(ddof=1) / np.sqrt(len(v))) if len(v) > 1 else 0.0
    return {"mean": round(float(v.mean()), 4), "se": round(se, 4)}


def per_seed(rows: Iterable[dict], **match) -> dict[int, float]:
    """Mean normalized reward over the matching test scenes, per seed."""
    by_seed: dict[int, list[float]] = {}
    for r in rows:
        if all(r[k] == v for k, v in match.items()):
            by_seed.setdefault(r["seed"], []).append(r["normalized_reward"])
    return _seed_means(by_seed)


def _seed_means(by_seed: dict[int, list[float]]) -> dict[int, float]:
    return {seed: float(np.mean(v)) for seed, v in sorted(by_seed.items())}


#: What a Table 1 cell is made of: the rows of one method at one iteration, in one column
#: (domain and scenario), under one shift (the rows' split).
CELL_KEYS = ("method", "iteration", "domain", "scenario", "split")


#: What a cell of what each method hands over is made of (the rows marked `final`): ALGAE's
#: iteration is the one each run chose, so it is not part of the cell.
FINAL_CELL_KEYS = ("method", "domain", "scenario", "split")


def cells_per_seed(
    rows: Iterable[dict], keys: tuple[str, ...] = CELL_KEYS
) -> dict[tuple, dict[int, float]]:
    """per_seed of every cell at once, by its `keys` values: one pass over the rows, where
    asking per_seed cell by cell passed over all of them for each (a report of ten seeds has
    tens of thousands of rows and hundreds of cells)."""
    by_cell: dict[tuple, dict[int, list[float]]] = {}
    for r in rows:
        cell = by_cell.setdefault(tuple(r[k] for k in keys), {})
        cell.setdefault(r["seed"], []).append(r["normalized_reward"])
    return {key: _seed_means(by_seed) for key, by_seed in by_cell.items()}


def split_tables(rows: Sequence[dict], domain_order: Sequence[str] = ()) -> tuple[dict, dict]:
    """Table 1 of the scenarios whose preference the vocabulary can write, and the same layout
    for those whose preference holds an authored term (rows' `authored`), the iterative ones
    (rows' `iterative`) in neither: those feed the curves. The second is {} when there are
    none."""
    several_missing = {(r["domain"], r["scenario"]) for r in rows if r["iterative"]}
    authored = {(r["domain"], r["scenario"]) for r in rows if r["authored"]}
    table = table1(rows, domain_order, several_missing | authored)
    if not authored - several_missing:
        return table, {}
    beyond = [r for r in rows if (r["domain"], r["scenario"]) in authored]
    return table, table1(beyond, domain_order, several_missing)


def final_cells(rows: Iterable[dict]) -> dict[tuple, dict[int, float]]:
    """cells_per_seed of what each method hands over (rows marked `final`), by
    FINAL_CELL_KEYS."""
    return cells_per_seed((r for r in rows if r["final"]), FINAL_CELL_KEYS)


def final_iteration(rows: Sequence[dict]) -> int:
    iterations = [r["iteration"] for r in rows if r["method"] == "ALGAE"]
    if not iterations:
        raise AlgaeError("report: the evaluation has no ALGAE rows")
    return max(iterations)


def table1(
    rows: Sequence[dict],
    domain_order: Sequence[str] = (),
    several_missing: Collection[tuple[str, str]] = (),
) -> dict:
    """{method: {"Domain/Scenario": {shift: {"mean", "se"}}}}, what each method hands over
    (ALGAE at the iteration each run chose, rows' `final`), for every (domain, scenario) but
    those with several missing features (the iterative ones).

    Columns go by `domain_order` (params.yaml's domains), then by first appearance.
    """
    final_iteration(rows)  # refuses an evaluation without ALGAE
    columns = _column_order(
        [
            (r["domain"], r["scenario"])
            for r in rows
            if (r["domain"], r["scenario"]) not in several_missing
        ],
        domain_order,
    )
    cells = final_cells(rows)
    out: dict = {}
    for method in METHODS:
        for domain, scenario in columns:
            cell = {}
            for shift in SHIFTS:
                seeds = cells.get((method, domain, scenario, shift), {})
                if seeds:
                    cell[shift] = mean_se(list(seeds.values()))
            if cell:
                out.setdefault(method, {})[f"{domain}/{scenario}"] = cell
    return out


def iterative(rows: Sequence[dict], several_missing: Collection[tuple[str, str]]) -> dict:
    """{"Domain/Scenario": {method: [mean after iteration 0..K]}} for the scenarios with
    several missing features, over both shifts' test scenes; prompting-only baselines do not
    iterate (a flat line)."""
    last = final_iteration(rows)
    out: dict = {}
    for domain, scenario in _column_order([(r["domain"], r["scenario"]) for r in rows], ()):
        if (domain, scenario) not in several_missing:
            continue
        test = [
            r
            for r in rows
            if r["domain"] == domain and r["scenario"] == scenario and r["split"] in SHIFTS
        ]
        curves = {"ALGAE": [_curve_point(test, "ALGAE", k) for k in range(last + 1)]}
        for method in PROMPTING_ONLY:
            if any(r["method"] == method for r in test):
                curves[method] = [_curve_point(test, method, -1)] * (last + 1)
        out[f"{domain}/{scenario}"] = curves
    return out


def _curve_point(rows, method: str, iteration: int) -> dict[str, float]:
    return mean_se(list(per_seed(rows, method=method, iteration=iteration).values()))


def _column_order(pairs: Sequence[tuple[str, str]], domain_order: Sequence[str]) -> list:
    seen = list(dict.fromkeys(pairs))
    rank = {d: i for i, d in enumerate(domain_order)}
    return sorted(seen, key=lambda pair: rank.get(pair[0], len(rank)))  # stable: keeps the rest


#: What a Table 1 cell is, for the pages that show it (Markdown and HTML).
TABLE1_CAPTION = (
    "Mean (standard error) across seeds of each seed's mean over its test scenes; 0 is the "
    "worst trajectory of a scene's set and 1 the best, under the hidden true reward."
)


def handover_caption(last: int) -> str:
    """What Table 1's ALGAE rows are, in words (rows' `final`)."""
    return (
        f"ALGAE after at most {last} iterations: the reward of the iteration whose plan "
        "validated, or, where none did, of the one whose plan the user judged closest to "
        "their demonstrations."
    )


#: The table beside Table 1 for scenarios whose hidden preference holds a term its author
#: wrote as code (a scene spec's `kind: authored`), which no kind of the vocabulary is.
BEYOND_TITLE = "Preferences written as code, beyond the vocabulary"
BEYOND_CAPTION = (
    "Scenarios whose hidden preference holds a term the scene's author wrote as code "
    "(`kind: authored` in its spec): no feature the learner can name is it, so a learner can "
    "only approximate it. Laid out as Table 1; the ceiling is IRL on the true terms, the "
    "authored code among them, from the same demonstrations."
)


#: Table 1's extra rows: the true-feature ceiling (`sanity` under shifts: IRL on the TRUE
#: features from the same demonstrations) and ALGAE's gap to it, the part the features miss.
CEILING, GAP = "Ceiling (true features)", "ALGAE − ceiling"
#: How far under the ceiling a cell is called short (the README's count, index.html's bold).
SHORT_OF_CEILING = 0.05


def with_ceiling(table: dict, sanity: dict) -> dict:
    """Table 1 with the ceiling row from sanity.json's under_shifts and ALGAE's gap to it."""
    out = dict(table)
    ceiling: dict = {}
    for domain, entry in sanity.items():
        for scenario, cell in entry.get("under_shifts", {}).items():
            column = f"{domain}/{scenario}"
            if any(column in cells for cells in table.values()):
                ceiling[column] = {shift: cell[shift] for shift in SHIFTS if shift in cell}
    if not ceiling:
        return out
    out[CEILING] = ceiling
    gap: dict = {}
    for column, cell in table.get("ALGAE", {}).items():
        for shift, value in cell.items():
            if shift in ceiling.get(column, {}):
                top = ceiling[column][shift]["mean"]
                gap.setdefault(column, {})[shift] = {"mean": round(value["mean"] - top, 4)}
    out[GAP] = gap
    return out


def seed_by_seed(rows: Sequence[dict], sanity: dict, columns: Collection[str]) -> dict:
    """{"Domain/Scenario": {shift: [{"seed", "algae", "ceiling"}]}}: what ALGAE hands over
    (rows' `final`) against the true-feature ceiling, seed by seed, for Table 1's columns, so
    that a reader sees whether a column's gap is one seed's or every seed's."""
    cells = final_cells(rows)
    out: dict = {}
    for domain, entry in sanity.items():
        for scenario, by_shift in entry.get("per_seed_under_shifts", {}).items():
            column = f"{domain}/{scenario}"
            if column not in columns:
                continue
            for shift in SHIFTS:
                ceilings = by_shift.get(shift, {})
                algae = cells.get(("ALGAE", domain, scenario, shift), {})
                out.setdefault(column, {})[shift] = [
                    {
                        "seed": seed,
                        "algae": round(value, 4),
                        "ceiling": round(float(ceilings[str(seed)]), 4),
                    }
                    for seed, value in algae.items()
                    if str(seed) in ceilings
                ]
    return out


def summary(table: dict, curves: dict) -> dict:
    """What a person compares across experiments, few enough numbers for `dvc exp show`: per
    shift, ALGAE's mean over Table 1's columns and its mean gap to the ceiling, and ALGAE's
    last value on each iterative curve."""
    out: dict = {}
    for shift in SHIFTS:
        for name, method in (("algae_mean", "ALGAE"), ("gap_to_ceiling", GAP)):
            mean = over_columns(table, method, shift)
            if mean is not None:
                out.setdefault(name, {})[shift] = round(mean, 4)
    for column, by_method in curves.items():
        if by_method.get("ALGAE"):
            out.setdefault("iterative_last", {})[column] = by_method["ALGAE"][-1]["mean"]
    return out


def table1_layout(table: dict) -> tuple[list[str], list[tuple[str, str, list[str]]]]:
    """Table 1's columns and its rows as (shift or "", method, "mean (se)" cells), the Goal
    block then the Object block: one layout for the Markdown page and the HTML report."""
    columns = list(dict.fromkeys(c for cells in table.values() for c in cells))
    rows = []
    for shift in SHIFTS:
        for i, method in enumerate(m for m in (*METHODS, CEILING, GAP) if m in table):
            cells = []
            for column in columns:
                value = table[method].get(column, {}).get(shift)
                if value and "se" not in value:  # the gap: a difference of means
                    cells.append(f"{value['mean']:+.2f}")
                else:
                    cells.append(f"{value['mean']:.2f} ({value['se']:.2f})" if value else "–")
            rows.append((shift.capitalize() if i == 0 else "", method, cells))
    return columns, rows


def table1_by_shift(table: dict) -> list[tuple[str, list[str], list[tuple[str, list[str]]]]]:
    """Table 1 turned for a page: per shift, (the shift, the methods as columns, a row per
    scenario of their cells), the cells table1_layout's. With a column per scenario the table
    grows wider than a page with every scenario a user adds; with a column per method it
    grows longer, which a page can hold."""
    columns, rows = table1_layout(table)
    blocks: list[tuple[str, list[str], list[list[str]]]] = []
    for shift, method, cells in rows:
        if shift:
            blocks.append((shift, [], []))
        blocks[-1][1].append(method)
        blocks[-1][2].append(cells)
    return [
        (shift, methods, [(c, [cells[j] for cells in by_method]) for j, c in enumerate(columns)])
        for shift, methods, by_method in blocks
    ]


def table1_markdown(table: dict) -> str:
    columns, rows = table1_layout(table)
    lines = ["| Shift | Method | " + " | ".join(columns) + " |", "|" + "---|" * (len(columns) + 2)]
    for shift, method, cells in rows:
        label = f"**{shift}**" if shift else ""
        lines.append(f"| {label} | {method} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def added_features(records: Iterable[dict]) -> dict[str, dict[int, list[tuple[int, str]]]]:
    """What ALGAE added, from the synthesize records: {"Domain/Scenario": {seed: [(k, feature
    name), ...]}} with k the iteration that asked for it (so the feature is in the reward of
    iteration k + 1 on), in order; a proposal whose code failed added nothing."""
    out: dict[str, dict[int, list[tuple[int, str]]]] = {}
    for r in records:
        if r["query"] == "synthesize" and r["status"] == "accepted":
            column = f"{r['domain']}/{r['scenario']}"
            out.setdefault(column, {}).setdefault(r["seed"], []).append((r["iteration"], r["name"]))
    return {
        column: {seed: sorted(found) for seed, found in sorted(by_seed.items())}
        for column, by_seed in sorted(out.items())
    }


def proposal_bases(records: Iterable[dict]) -> dict[tuple[str, int, int], dict]:
    """What each accepted ALGAE proposal was based on, where its backend said (the offline
    one's ranked candidates): {("Domain/Scenario", seed, iteration): basis} from the answer
    that was accepted, the last exchange of its record."""
    import json

    out = {}
    for r in records:
        if r["query"] == "propose" and r["status"] == "accepted":
            exchanges = json.loads(r["exchanges"])
            basis = exchanges[-1].get("basis") if exchanges else None
            if basis:
                out[(f"{r['domain']}/{r['scenario']}", r["seed"], r["iteration"])] = basis
    return out


#: What each validation mode's statistic is, in words (VALIDATION's 'distance' column).
STATISTICS = {
    "demo-rank": "the largest fraction of the trajectory set that the learned reward scores "
    "above a demonstration",
    "oracle": "the distance in true-feature space between the optimized trajectory and a "
    "demonstration",
    "oracle-optimum": "the distance in true-feature space between the optimized trajectory and "
    "the user's own best trajectory of the planner's set",
    "demo-compare": "how far the optimized trajectory's hidden reward falls short of the median "
    "demonstration's, the reward scaled to [0, 1] over the set (negative: the plan is better)",
}


def validation_caption(check: dict) -> str:
    """A validation row in a few words, for a figure panel."""
    if check["mode"] == "demo-rank":
        return f"worst demo in top {100 * check['distance']:.1f}%"
    if check["mode"] == "demo-compare":
        return f"short of the demos by {check['distance']:.3f}"
    return f"{check['mode']} distance {check['distance']:.3f}"


def learned_reward_markdown(
    scenario: str, n_demos: int, rewards: Sequence, validations: Sequence[dict]
) -> str:
    """What the loop learned in a scene that has no hidden reward (a recording): the features
    and weights after each iteration, and the validation's statistic and verdict.
    `rewards` are LearnedRewards of iterations 0..K, `validations` their validation rows."""
    if len(rewards) != len(validations):
        raise AlgaeError(
            f"report: {len(rewards)} weights files but {len(validations)} validation files; "
            "expected one of each per iteration"
        )
    modes = sorted({v["mode"] for v in validations})
    unknown = [m for m in modes if m not in STATISTICS]
    if unknown:
        raise AlgaeError(f"report: validation mode '{unknown[0]}'; known: {', '.join(STATISTICS)}")
    said = "; ".join(f"{m}: {STATISTICS[m]}" for m in modes)
    lines = [
        f"# What ALGAE learned from {scenario} ({n_demos} demonstrations)\n",
        f"Validation statistic ({said}). An iteration passes when it is at most the threshold "
        "(a scenario that passed stays passed). Produced by `algae summarize`.\n",
        "| Iteration | Features (weight) | Log-likelihood | Statistic | Threshold | Passed |",
        "|---|---|---|---|---|---|",
    ]
    for k, (reward, check) in enumerate(zip(rewards, validations, strict=True)):
        features = "<br>".join(
            f"{d} (`{s.name}`, {w:+.3g})"
            for s, d, w in zip(reward.features, reward.descriptions, reward.weights, strict=True)
        )
        lines.append(
            f"| {k} | {features} | {reward.log_likelihood:.2f} | {check['distance']:.3f} | "
            f"{check['epsilon']:.3f} | {'yes' if check['passed'] else 'no'} |"
        )
    return "\n".join(lines) + "\n"


#: The usage counts an exchange can carry, as the report names them.
TOKEN_KINDS = {
    "input_tokens": "input",
    "output_tokens": "output",
    "cache_creation_input_tokens": "cache_write",
    "cache_read_input_tokens": "cache_read",
}


def lm_use(records: Iterable[dict], prices: dict[str, float] | None) -> list[dict]:
    """Language-model use per stage (query and iteration): runs, exchanges, unusable answers
    (a parse error or a refusal by the checks), repeats, tokens of each kind and, where params
    give the backend's prices (USD per million tokens, by kind), the estimated cost. Cache
    tokens count only where the backend reports them.

    A repeat is an exchange whose question (its cache key) a record before it in `records`
    asked: the response cache answers it, so it reaches no backend and its tokens are not
    counted again (the second protocol asks many of the first's questions). Records cannot
    say which answers came from the cache this time (that would change their bytes on a warm
    rerun), so the tokens are those of a run on an empty cache, each question paid once, and
    a question two stages share is paid by the one listed first (the report lists the
    headline protocol's records first, ALGAE's stages by iteration, then the baselines'),
    which need not be the one that ran first."""
    import json

    stages: dict[tuple[str, int], dict] = {}
    asked: set[str] = set()
    for r in records:
        use = stages.setdefault(
            (r["query"], r["iteration"]),
            {"stage": r["query"], "iteration": r["iteration"], "runs": 0, "exchanges": 0}
            | {"unusable": 0, "repeats": 0, **dict.fromkeys(TOKEN_KINDS.values(), 0)},
        )
        use["runs"] += 1
        for exchange in json.loads(r["exchanges"]) if r["exchanges"] else []:
            use["exchanges"] += 1
            use["unusable"] += bool(exchange.get("parse_error") or exchange.get("rejection"))
            key = exchange.get("key")
            if key is not None and key in asked:
                use["repeats"] += 1
                continue
            if key is not None:
                asked.add(key)
            for counted, kind in TOKEN_KINDS.items():
                use[kind] += int(exchange.get("usage", {}).get(counted, 0))
    rows = [stages[k] for k in sorted(stages, key=lambda k: (k[1], k[0]))]
    for use in rows:
        use["cost_usd"] = round(priced(use, prices), 4) if prices else None
        use["cache_saved_usd"] = round(cache_saving(use, prices) / 1e6, 4) if prices else None
    return rows


def token_prices(prices: Mapping[str, float]) -> dict[str, float]:
    """USD per million tokens of each kind (TOKEN_KINDS' names). A cache price params do not
    give is the input price: the provider then bills those tokens as plain input."""
    base = prices.get("input", 0.0)
    return {
        "input": base,
        "output": prices.get("output", 0.0),
        "cache_write": prices.get("cache_write", base),
        "cache_read": prices.get("cache_read", base),
    }


def priced(tokens: Mapping[str, int], prices: Mapping[str, float]) -> float:
    """USD of tokens by kind at prices in USD per million tokens (`token_prices`)."""
    per_token = token_prices(prices)
    return sum(tokens.get(kind, 0) * price for kind, price in per_token.items()) / 1e6


def cache_saving(tokens: Mapping[str, int], prices: Mapping[str, float]) -> float:
    """What prompt caching saved (USD per million tokens' prices, so divide by 1e6), against
    sending every token as plain input: each token read from the cache costs the read price
    instead of the input price, and each token written costs the write premium over it (a
    cache price params do not give: no saving, no premium, `token_prices`). Negative where the
    writes were not read often enough to pay for themselves."""
    per_token = token_prices(prices)
    base = per_token["input"]
    read = tokens.get("cache_read", 0) * (base - per_token["cache_read"])
    written = tokens.get("cache_write", 0) * (per_token["cache_write"] - base)
    return read - written


def attempts_that_failed(records: Iterable[dict]) -> list[dict]:
    """Every query that took more than one attempt or got no usable answer, with what was
    wrong with each attempt (a parse error, or the checks' reason to refuse its code); by
    column, seed and iteration, so that how the groups split the records changes nothing."""
    import json

    out = []
    for r in records:
        exchanges = json.loads(r["exchanges"]) if r["exchanges"] else []
        if len(exchanges) <= 1 and r["status"] in ("accepted", "skipped"):
            continue
        problems = [e.get("rejection") or e.get("parse_error") or "" for e in exchanges]
        out.append(
            {
                "column": f"{r['domain']}/{r['scenario']}",
                "seed": r["seed"],
                "stage": r["query"],
                "iteration": r["iteration"],
                "status": r["status"],
                "reason": r["reason"],
                "attempts": [p or "used" for p in problems],
            }
        )
    return sorted(out, key=lambda a: (a["column"], a["seed"], a["iteration"]))


def over_columns(table: dict, method: str, shift: str) -> float | None:
    """A method's (or a Table 1 row's) mean over the columns that have the shift; None if
    none has it."""
    cells = [c[shift]["mean"] for c in table.get(method, {}).values() if shift in c]
    return sum(cells) / len(cells) if cells else None


def headline_markdown(metrics: dict) -> str:
    """The README's results: per protocol and shift, each method's mean over Table 1's
    columns, the ceiling, ALGAE's mean gap to it and how many columns fall SHORT_OF_CEILING or
    more under it, from metrics.json alone (so the README says what the pipeline wrote); then
    the same over the columns of preferences written as code, where there are any."""
    protocols = {metrics.get("protocol", "headline"): metrics, **metrics.get("other_protocols", {})}
    methods = [m for m in METHODS if m != "ALGAE"]
    head = (
        f"| protocol | shift | ALGAE | ceiling | ALGAE − ceiling | columns {SHORT_OF_CEILING:g}+ "
        "short | " + " | ".join(methods) + " |\n"
    )
    lines = [head, "|" + "---|" * (6 + len(methods)) + "\n"]
    for (name, result), (which, label) in itertools.product(
        protocols.items(), (("table1", ""), ("beyond_vocabulary", ", written as code"))
    ):
        table = result.get(which) or {}
        if not table:
            continue
        for shift in SHIFTS:
            algae, ceiling = (
                over_columns(table, "ALGAE", shift),
                over_columns(table, CEILING, shift),
            )
            gap = over_columns(table, GAP, shift)
            gaps = [c[shift]["mean"] for c in table.get(GAP, {}).values() if shift in c]
            short = sum(g <= -SHORT_OF_CEILING for g in gaps)
            cells = [
                f"{algae:.3f}" if algae is not None else "",
                f"{ceiling:.3f}" if ceiling is not None else "",
                f"{gap:+.3f}" if gap is not None else "",
                f"{short} of {len(gaps)}" if gaps else "",
            ]
            for method in methods:
                value = over_columns(table, method, shift)
                cells.append(f"{value:.3f}" if value is not None else "")
            lines.append(f"| `{name}`{label} | {shift} | " + " | ".join(cells) + " |\n")
    return "".join(lines)
