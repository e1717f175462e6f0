"""The cost of a network run, estimated from an offline run's records before any call."""

import json
import math

from algae.lm.estimate import (
    MIN_CACHEABLE_TOKENS,
    REASON_CHARACTERS,
    Pricing,
    estimate_cost,
    first_questions,
    tokens,
    total,
)
from algae.lm.session import REJECTED

PRICES = {"input": 3.0, "output": 15.0, "cache_write": 3.75, "cache_read": 0.3}


def record(query, user, answer="ok", system="sys", reasks=0):
    first = {"system": system, "messages": [{"role": "user", "content": user}], "answer": answer}
    again = {"system": system, "messages": [], "answer": answer}
    return {"query": query, "exchanges": json.dumps([first] + [again] * reasks)}


def test_a_question_asked_again_is_counted_once_and_a_skipped_one_not_at_all():
    records = [
        record("propose", "the scene"),
        record("propose", "the scene", reasks=1),  # the same first question: the cache answers
        record("propose", "another scene"),
        {"query": "synthesize", "exchanges": ""},  # skipped: nothing was asked
    ]
    assert [q[2] for q in first_questions(records)] == ["the scene", "another scene"]


def test_tokens_are_counted_from_characters_and_priced_per_kind():
    user, answer = "u" * 400, "a" * 40
    (row,) = estimate_cost(
        [record("propose", user, answer, system="s" * 80)],
        Pricing(PRICES, structured=False, max_reasks=0),
    )
    assert (row.questions, row.input, row.output, row.cache_write) == (1, 120, 10, 0)
    assert row.cost_usd == round((120 * 3.0 + 10 * 15.0) / 1e6, 4)
    assert row.input_at_most == row.input  # no re-asks allowed


def test_a_structured_question_carries_its_tool_definition():
    plain = estimate_cost([record("propose", "u" * 400)], Pricing(PRICES, structured=False))
    tool = estimate_cost([record("propose", "u" * 400)], Pricing(PRICES, structured=True))
    assert tool[0].input > plain[0].input + 20  # the answer's JSON schema is sent too


def test_only_a_long_enough_code_question_is_written_to_the_cache():
    long_user = "u" * (4 * MIN_CACHEABLE_TOKENS)
    rows = estimate_cost(
        [
            record("synthesize", long_user),
            record("LM-Feature:synthesize", long_user + "!"),  # a baseline's code question
            record("synthesize", "short"),
            record("propose", long_user + "?"),  # long, but hardly ever asked again: unmarked
        ],
        Pricing(PRICES, structured=False, marks_prefix=True, max_reasks=2),
    )
    by_query = {row.query: row for row in rows}
    written = tokens("sys") + tokens(long_user)
    assert by_query["synthesize"].cache_write == written
    assert by_query["LM-Feature:synthesize"].cache_write == written + 1
    assert by_query["propose"].cache_write == 0
    # at most: each of the two re-asks reads the prefix where it was written
    assert by_query["synthesize"].cache_read_at_most == 2 * written
    unmarked = estimate_cost(
        [record("synthesize", long_user)], Pricing(PRICES, structured=False, marks_prefix=False)
    )
    assert unmarked[0].cache_write == 0


def test_at_most_every_re_ask_resends_the_conversation_so_far():
    (row,) = estimate_cost(
        [record("propose", "u" * 400, "a" * 40, system="")], Pricing(PRICES, structured=False)
    )
    first, answer = 100, 10
    note = row.input_at_most - 3 * first - 3 * answer  # two re-asks: one note, then two
    assert note % 3 == 0 and note > 0
    assert row.output_at_most == 3 * answer
    assert total([row, row]).input_at_most == 2 * row.input_at_most


def test_tokens_round_up():
    assert tokens("abcde", 4.0) == math.ceil(5 / 4) and tokens("") == 0


def test_expected_re_asks_of_code_count_between_none_and_the_most():
    asked = [record("synthesize", "u" * 400, "a" * 40, system=""), record("propose", "p" * 400)]
    none, one, most = (
        {r.query: r for r in estimate_cost(asked, Pricing(PRICES, structured=False, code_reasks=k))}
        for k in (0.0, 1.0, 2.0)
    )
    first, answer = 100, 10
    note = tokens(REJECTED.format(reason="x" * REASON_CHARACTERS))
    assert one["synthesize"].input == first + (first + answer + note)  # the re-ask resends all
    assert none["synthesize"].input < one["synthesize"].input < most["synthesize"].input
    assert most["synthesize"].input == most["synthesize"].input_at_most  # every re-ask taken
    assert one["synthesize"].output == 2 * answer
    # a proposal is expected to be answered at the first attempt whatever code needs
    assert one["propose"].input == none["propose"].input


def test_words_another_query_kind_asked_are_a_question_asked_again():
    """The response cache keys on the words, not on which method asked: LM-Reward's code
    question in the words LM-Feature's used costs nothing, as the report counts it."""
    rows = estimate_cost(
        [
            record("LM-Feature:synthesize", "the same words"),
            record("LM-Reward:synthesize", "the same words"),
        ],
        Pricing(PRICES, structured=False),
    )
    assert [(row.query, row.questions) for row in rows] == [("LM-Feature:synthesize", 1)]
