"""The session's re-asks: after a parse error, and after the checks refuse a parsed answer."""

import json

from algae.lm.cache import Reply, ResponseCache
from algae.lm.parsing import parse_function
from algae.lm.prompts import Prompt
from algae.lm.session import REJECTED, Request, Session

PROMPT = Prompt("synthesize", "system text", "write the feature")
GOOD = "```python\ndef feature(states, scene):\n    return states[:, 0]\n```"
BAD = "```python\ndef feature(states, scene):\n    return open('/etc/passwd')\n```"


class Scripted:
    """A backend that gives the queued answers in order and records what it was sent."""

    def __init__(self, answers):
        self.identity = {"backend": "scripted"}
        self.answers = list(answers)
        self.sent = []

    def complete(self, system, messages, context):
        self.sent.append(messages)
        return Reply(self.answers.pop(0), "end_turn", {"input_tokens": 3, "output_tokens": 2})


def refuse_open(codes):
    return ["calls 'open' (\"quoted\")" if "open(" in code else "" for code in codes]


def test_a_refused_answer_is_reasked_with_its_reason_and_the_second_is_used(tmp_path):
    backend = Scripted([BAD, GOOD])
    session = Session(backend, ResponseCache(tmp_path), max_reasks=2)
    (answer,) = session.ask_checked([Request(PROMPT, parse_function)], refuse_open)
    assert answer.value == parse_function(GOOD) and answer.rejection == ""
    first, second = answer.exchanges
    assert first.rejection == "calls 'open' (\"quoted\")" and second.rejection is None
    reask = backend.sent[1]
    assert reask[1] == {"role": "assistant", "content": BAD}
    # the reason travels as a JSON string, its quotes escaped
    expected = REJECTED.format(reason=json.dumps("calls 'open' (\"quoted\")"))
    assert reask[2] == {"role": "user", "content": expected}
    assert '\\"quoted\\"' in reask[2]["content"]


def test_refusals_and_parse_errors_share_one_budget(tmp_path):
    backend = Scripted(["no code here", BAD, BAD, GOOD])
    session = Session(backend, ResponseCache(tmp_path), max_reasks=2)
    (answer,) = session.ask_checked([Request(PROMPT, parse_function)], refuse_open)
    assert len(answer.exchanges) == 3 and len(backend.answers) == 1  # GOOD was never asked for
    assert answer.exchanges[0].parse_error and answer.exchanges[2].rejection
    assert answer.rejection.startswith("calls 'open'") and answer.value == parse_function(BAD)


def test_each_round_checks_every_parsed_answer_in_one_call(tmp_path):
    backend = Scripted([BAD, GOOD, GOOD])
    calls = []

    def check(codes):
        calls.append(len(codes))
        return refuse_open(codes)

    session = Session(backend, ResponseCache(tmp_path), max_reasks=1)
    other = Prompt("synthesize", "system text", "write another feature")
    answers = session.ask_checked(
        [Request(PROMPT, parse_function), Request(other, parse_function)], check
    )
    assert calls == [2, 1] and all(a.value == parse_function(GOOD) for a in answers)


def test_a_rerun_replays_the_whole_chain_from_the_cache(tmp_path):
    Session(Scripted([BAD, GOOD]), ResponseCache(tmp_path)).ask_checked(
        [Request(PROMPT, parse_function)], refuse_open
    )
    again = Session(Scripted([]), ResponseCache(tmp_path))
    (answer,) = again.ask_checked([Request(PROMPT, parse_function)], refuse_open)
    assert again.backend_calls == 0 and answer.value == parse_function(GOOD)
    assert [e.from_cache for e in answer.exchanges] == [True, True]
