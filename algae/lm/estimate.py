"""What a run through a network backend would cost, before any call is made to it.

The offline pipeline asks every question a network backend would be asked first, in the same
words (the prompts do not depend on the backend), and keeps each exchange in its records. So
a finished offline run is the dry run: its first questions, each once (the response cache
answers a question asked again), counted in tokens and priced at params' prices. What it
cannot know is how a real model answers: how often its answers are re-asked, and how many
iterations the loop then takes. The estimate gives the expected count for a stated number of
re-asks per code question (`--code-reasks`, 0 by default: every first answer usable), and the
most: every question re-asked as often as lm.max_reasks allows.

No tokenizer of either provider works here without a download, so tokens are counted from
characters (CHARS_PER_TOKEN); `algae estimate-cost --chars-per-token` takes a ratio measured
for the model in use.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass

from algae.lm.backends import AnswerTool, worth_caching
from algae.lm.parsing import ANSWER_SCHEMAS
from algae.lm.session import REJECTED
from algae.results import priced

#: Characters per token of our prompts: the issue that asked for compact prompts (#33)
#: measured a JACO propose prompt of 33,600 characters at about 8,500 tokens (3.95); prose
#: runs longer per token, digits and punctuation shorter.
CHARS_PER_TOKEN = 4.0
#: Claude's smallest cacheable prefix (Sonnet and Opus; Haiku's is 2,048): a shorter marked
#: prefix is sent as plain input, and nothing is written.
MIN_CACHEABLE_TOKENS = 1024
#: The most characters of the reason a re-ask quotes (codecheck caps a refusal at 10
#: problems of 300 characters).
REASON_CHARACTERS = 3000


@dataclass(frozen=True)
class Pricing:
    """How a backend is asked and paid: params' lm.<backend> settings that change the count."""

    #: USD per million tokens by kind: input, output, cache_write, cache_read
    prices: Mapping[str, float]
    #: answers through a tool whose definition is sent with every question
    structured: bool = True
    #: whether the backend marks a prefix for the provider's cache (Claude's prompt_caching)
    marks_prefix: bool = False
    max_reasks: int = 2
    chars_per_token: float = CHARS_PER_TOKEN
    #: re-asks expected per code question (the checks refuse its code; 0: every first code
    #: passes); other questions are expected to be answered at the first attempt
    code_reasks: float = 0.0


@dataclass
class QueryEstimate:
    """One query kind's questions and tokens: as expected (Pricing.code_reasks re-asks per
    code question, none for the others) and at most."""

    query: str
    questions: int = 0
    input: int = 0
    output: int = 0
    cache_write: int = 0
    cache_read: int = 0
    #: every question re-asked lm.max_reasks times, each re-ask resending the conversation
    input_at_most: int = 0
    output_at_most: int = 0
    cache_read_at_most: int = 0
    cost_usd: float = 0.0
    cost_at_most_usd: float = 0.0


def tokens(text: str, chars_per_token: float = CHARS_PER_TOKEN) -> int:
    return math.ceil(len(text) / chars_per_token) if text else 0


def first_questions(records: Iterable[Mapping]) -> list[tuple[str, str, str, str]]:
    """(query, system, first user message, first answer) of every distinct first question in
    the records, in their order: a question asked again (another protocol, a rerun, another
    method's record of the same words) is answered by the response cache and costs nothing,
    so a question is its words, whichever query kind asked it first."""
    seen: set[tuple[str, str]] = set()
    out = []
    for record in records:
        exchanges = json.loads(record["exchanges"]) if record["exchanges"] else []
        if not exchanges:
            continue
        first = exchanges[0]
        user = first["messages"][0]["content"] if first.get("messages") else ""
        key = (first.get("system", ""), user)
        if key in seen:
            continue
        seen.add(key)
        out.append((record["query"], first.get("system", ""), user, first.get("answer", "")))
    return out


def estimate_cost(records: Iterable[Mapping], pricing: Pricing) -> list[QueryEstimate]:
    """Per query kind (in the order first met), the questions and their tokens priced."""
    per_query: dict[str, QueryEstimate] = {}
    count = pricing.chars_per_token
    # what a re-ask adds beside the answer it quotes: the note of what was wrong with it
    note = tokens(REJECTED.format(reason="x" * REASON_CHARACTERS), count)
    for query, system, user, answer in first_questions(records):
        row = per_query.setdefault(query, QueryEstimate(query))
        asked = query.rsplit(":", 1)[-1]  # a baseline's records say "LM-Feature:synthesize"
        tool = _tool_text(asked) if pricing.structured else ""
        prefix = tokens(system, count) + tokens(user, count) + tokens(tool, count)
        answered = tokens(answer, count)
        cached = (
            prefix
            if pricing.marks_prefix and worth_caching(asked) and prefix >= MIN_CACHEABLE_TOKENS
            else 0
        )
        row.questions += 1
        row.input += prefix - cached
        row.cache_write += cached
        row.output += answered
        # each re-ask sends the conversation so far: the prefix (read from the cache where it
        # was written), then every answer and every note of what was wrong with it
        expected = min(pricing.code_reasks, pricing.max_reasks) if asked == "synthesize" else 0
        turns = 0
        for k in range(pricing.max_reasks):
            turns += answered + note
            row.input_at_most += prefix - cached + turns
            row.cache_read_at_most += cached
            share = min(1.0, max(0.0, expected - k))  # of this re-ask, expected
            row.input += round(share * (prefix - cached + turns))
            row.cache_read += round(share * cached)
            row.output += round(share * answered)
        row.input_at_most += prefix - cached
        row.output_at_most += answered * (1 + pricing.max_reasks)
    rows = list(per_query.values())
    for row in rows:
        as_expected = {"input": row.input, "output": row.output, "cache_read": row.cache_read}
        at_most = {
            "input": row.input_at_most,
            "output": row.output_at_most,
            "cache_read": row.cache_read_at_most,
        }
        written = {"cache_write": row.cache_write}
        row.cost_usd = round(priced(as_expected | written, pricing.prices), 4)
        row.cost_at_most_usd = round(priced(at_most | written, pricing.prices), 4)
    return rows


def total(rows: list[QueryEstimate]) -> QueryEstimate:
    """Every query kind's estimate summed."""
    summed = QueryEstimate("all")
    for row in rows:
        for name, value in asdict(row).items():
            if name != "query":
                setattr(summed, name, getattr(summed, name) + value)
    summed.cost_usd, summed.cost_at_most_usd = (
        round(summed.cost_usd, 4),
        round(summed.cost_at_most_usd, 4),
    )
    return summed


def _tool_text(query: str) -> str:
    """What the tool definition of a structured answer adds to every question."""
    if query not in ANSWER_SCHEMAS:
        return ""
    tool = AnswerTool(query, ANSWER_SCHEMAS[query])
    return json.dumps({"name": tool.name, "description": tool.description, "schema": tool.schema})
