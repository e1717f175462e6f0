"""estimate-cost: the questions, tokens and price of a run through a network backend, before
any call is made to it, from a finished offline run's records (algae/lm/estimate.py)."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from algae.artifacts import LM_RECORDS, read_artifact
from algae.errors import AlgaeError
from algae.lm.backends import AnthropicBackend, OpenAIBackend
from algae.lm.estimate import CHARS_PER_TOKEN, Pricing, QueryEstimate, estimate_cost, total
from algae.lm.factory import NETWORK_BACKENDS, make_backend, max_reasks
from algae.params import number
from stages.shared.reading import record_paths
from stages.shared.running import clear_errors
from stages.shared.settings import PARAMS_OPTION, load_params


@clear_errors
def estimate_cost_command(
    backend: str = typer.Option(
        "anthropic", help=f"The network backend to price: {' | '.join(NETWORK_BACKENDS)}."
    ),
    data: Path = typer.Option(Path("data"), help="The data folder of a finished offline run."),
    chars_per_token: float = typer.Option(
        CHARS_PER_TOKEN, min=0.5, help="Characters per token of the model's tokenizer."
    ),
    code_reasks: float = typer.Option(
        0.0,
        min=0.0,
        help="Re-asks expected per code question (its code refused by the checks); 0: every "
        "first answer usable.",
    ),
    out: Path | None = typer.Option(None, help="Also write the estimate here, as JSON."),
    params_file: Path = PARAMS_OPTION,
) -> None:
    """Print, per query kind and in all, the questions a run asks first (each once: the cache
    answers a repeat), their input and output tokens and the price at lm.<backend>.prices:
    as expected (--code-reasks re-asks per code question), and at most (every question
    re-asked lm.max_reasks times). The offline run's records hold the same first questions, in
    the same words; how many iterations a real model's answers take is the one thing they
    cannot say."""
    if backend not in NETWORK_BACKENDS:
        raise AlgaeError(
            f"estimate-cost: --backend is '{backend}', expected one of {NETWORK_BACKENDS}"
        )
    params = load_params(params_file, "lm", "groups", "protocols", "loop.fits")
    where = f"{params_file}: lm.{backend}"
    section = params["lm"].get(backend)
    if not isinstance(section, dict):
        raise AlgaeError(f"{where} is missing: the backend's settings and prices")
    prices = section.get("prices")
    if not isinstance(prices, dict) or not prices:
        raise AlgaeError(f"{where}: field 'prices' is missing: USD per million tokens by kind")
    live = make_backend(params["lm"], backend)  # as a run would ask it; no call is made
    assert isinstance(live, AnthropicBackend | OpenAIBackend)  # NETWORK_BACKENDS' own
    pricing = Pricing(
        prices={kind: number(prices, kind, f"{where}.prices", at_least=0) for kind in prices},
        structured=live.structured,
        marks_prefix=isinstance(live, AnthropicBackend) and live.prompt_caching,
        max_reasks=max_reasks(params["lm"]),
        chars_per_token=chars_per_token,
        code_reasks=code_reasks,
    )
    fits = len(params["loop.fits"])
    paths = [
        path
        for group in params["groups"]
        for protocol in params["protocols"]
        for path in record_paths(data / group / protocol["name"], fits)
    ]
    present = [path for path in paths if path.exists()]
    if not present:
        raise AlgaeError(
            f"estimate-cost: no language-model records under {data} (looked for {paths[0]} "
            "and the like): run the offline pipeline first (make pipeline)"
        )
    records = [r for path in present for r in read_artifact(path, LM_RECORDS).to_pylist()]
    rows = estimate_cost(records, pricing)
    summed = total(rows)
    model = section.get("model", "")
    print(_table(rows, summed, f"{backend} ({model})", pricing))
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        temporary = out.with_name(out.name + ".partial")
        body = {
            "backend": backend,
            "model": model,
            "chars_per_token": chars_per_token,
            "code_reasks": code_reasks,
            "records": [str(path) for path in present],
            "queries": [vars(row) for row in [*rows, summed]],
        }
        temporary.write_text(json.dumps(body, indent=1) + "\n")
        temporary.replace(out)


def _table(rows: list[QueryEstimate], summed: QueryEstimate, backend: str, p: Pricing) -> str:
    lines = [
        f"estimate-cost: {backend}, {p.chars_per_token:g} characters a token, "
        f"{p.code_reasks:g} re-asks expected per code question, up to {p.max_reasks} a question",
        f"{'query':<24}{'questions':>10}{'input':>11}{'output':>9}{'cache write':>13}"
        f"{'cache read':>12}{'USD':>10}{'input, at most':>16}{'USD, at most':>14}",
    ]
    for r in [*rows, summed]:
        lines.append(
            f"{r.query:<24}{r.questions:>10}{r.input:>11}{r.output:>9}{r.cache_write:>13}"
            f"{r.cache_read:>12}{r.cost_usd:>10.4f}{r.input_at_most:>16}{r.cost_at_most_usd:>14.4f}"
        )
    lines.append(
        "The questions are the offline run's first ones; a real model's answers can change how "
        "many iterations follow, and so the later questions."
    )
    return "\n".join(lines)
