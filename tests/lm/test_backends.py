"""The Claude backend against a local server that speaks the Messages API."""

import pytest

from algae.lm.backends import AnthropicBackend, LMError, ReplayBackend
from algae.lm.cache import ResponseCache
from algae.lm.parsing import parse_proposal
from algae.lm.prompts import Prompt
from algae.lm.session import Session
from tests.lm.fake_messages_api import FakeMessagesAPI, error, message

GOOD = '{"name": "stove_proximity", "description": "closeness to the stove", "confidence": 0.8}'
PROMPT = Prompt("propose", "system text", "user text")


def backend(url, **kw):
    settings = {
        "model": "claude-test",
        "max_tokens": 200,
        "temperature": 0.0,
        "max_retries": 2,
        "timeout": 5.0,
        "base_url": url,
        "api_key": "test-key",
    } | kw
    return AnthropicBackend(**settings)


@pytest.fixture
def api():
    with FakeMessagesAPI() as server:
        yield server


def test_good_answer_and_usage(api, tmp_path):
    api.queue.append((200, message(GOOD, input_tokens=30, output_tokens=9), 0))
    session = Session(backend(api.url), ResponseCache(tmp_path))
    answer = session.ask(PROMPT, parse_proposal)
    assert answer.value.name == "stove_proximity" and answer.value.confidence == 0.8
    assert answer.exchanges[0].usage == {"input_tokens": 30, "output_tokens": 9}
    request = api.requests[0]
    assert request["path"] == "/v1/messages"
    sent_key = request["key"] or request["headers"].get("Authorization", "").removeprefix("Bearer ")
    assert sent_key == "test-key"
    assert request["body"]["model"] == "claude-test" and request["body"]["system"] == "system text"
    assert request["body"]["messages"] == [{"role": "user", "content": "user text"}]
    assert request["body"]["temperature"] == 0.0 and request["body"]["max_tokens"] == 200


@pytest.mark.parametrize("status", [429, 529])
def test_overload_and_rate_limit_are_retried(api, tmp_path, status):
    api.queue += [(status, error("overloaded_error", "busy"), 0), (200, message(GOOD), 0)]
    answer = Session(backend(api.url), ResponseCache(tmp_path)).ask(PROMPT, parse_proposal)
    assert answer.value is not None and len(api.requests) == 2


def test_persistent_errors_give_up_with_a_clear_message_and_cache_nothing(api, tmp_path):
    api.queue += [(529, error("overloaded_error", "busy"), 0)] * 3
    with pytest.raises(LMError, match=r"HTTP 529 after retries"):
        Session(backend(api.url), ResponseCache(tmp_path)).ask(PROMPT, parse_proposal)
    assert len(api.requests) == 3  # the first try and max_retries=2
    assert not list(tmp_path.rglob("*.json"))


def test_timeout(api, tmp_path):
    api.queue += [(200, message(GOOD), 2.0)] * 2
    with pytest.raises(LMError, match=r"no answer within 0\.5 s"):
        Session(backend(api.url, timeout=0.5, max_retries=1), ResponseCache(tmp_path)).ask(
            PROMPT, parse_proposal
        )
    assert not list(tmp_path.rglob("*.json"))


def test_malformed_body(api, tmp_path):
    api.queue.append((200, b"{not json", 0))
    with pytest.raises(LMError, match="malformed"):
        Session(backend(api.url, max_retries=0), ResponseCache(tmp_path)).ask(
            PROMPT, parse_proposal
        )
    assert not list(tmp_path.rglob("*.json"))


def test_truncated_answer_is_reasked_with_the_reason(api, tmp_path):
    api.queue += [
        (200, message('{"name": "sto', stop_reason="max_tokens"), 0),
        (200, message(GOOD), 0),
    ]
    answer = Session(backend(api.url), ResponseCache(tmp_path)).ask(PROMPT, parse_proposal)
    assert answer.value is not None
    assert "cut off at the token limit" in answer.exchanges[0].parse_error
    reask = api.requests[1]["body"]["messages"]
    assert [m["role"] for m in reask] == ["user", "assistant", "user"]
    assert "cut off" in reask[2]["content"]


def test_missing_key_says_what_to_do(monkeypatch, tmp_path):
    monkeypatch.delenv("ANTHROPIC_API_KEY", raising=False)
    b = AnthropicBackend("claude-test", 100, 0.0)
    with pytest.raises(LMError, match=r"ANTHROPIC_API_KEY is not set.*'offline'"):
        Session(b, ResponseCache(tmp_path)).ask(PROMPT, parse_proposal)


def test_warm_cache_makes_no_call_and_replay_reads_it(api, tmp_path):
    api.queue.append((200, message(GOOD), 0))
    claude = backend(api.url)
    first = Session(claude, ResponseCache(tmp_path))
    first.ask(PROMPT, parse_proposal)
    again = Session(backend(api.url), ResponseCache(tmp_path))
    assert again.ask(PROMPT, parse_proposal).value.name == "stove_proximity"
    assert again.backend_calls == 0 and len(api.requests) == 1
    replay = Session(ReplayBackend(claude.identity, stage="propose"), ResponseCache(tmp_path))
    assert replay.ask(PROMPT, parse_proposal).exchanges[0].from_cache


def test_an_answer_from_another_server_is_not_replayed_as_this_ones(api, tmp_path, monkeypatch):
    """The cache key holds the server: answers from a local stand-in or a proxy are kept
    apart from the API's, and the environment's ANTHROPIC_BASE_URL counts like params'."""
    api.queue.append((200, message(GOOD), 0))
    Session(backend(api.url), ResponseCache(tmp_path)).ask(PROMPT, parse_proposal)
    elsewhere = backend(api.url.replace("127.0.0.1", "localhost"))
    assert elsewhere.identity["base_url"] != backend(api.url).identity["base_url"]
    api.queue.append((200, message(GOOD), 0))
    again = Session(elsewhere, ResponseCache(tmp_path))
    again.ask(PROMPT, parse_proposal)
    assert again.backend_calls == 1 and len(api.requests) == 2
    monkeypatch.setenv("ANTHROPIC_BASE_URL", "http://proxy.example/")
    assert AnthropicBackend("claude-test", 100).identity["base_url"] == "http://proxy.example"
    monkeypatch.delenv("ANTHROPIC_BASE_URL")
    assert AnthropicBackend("claude-test", 100).identity["base_url"] == "https://api.anthropic.com"


def test_replay_miss_names_stage_and_prompt_hash(tmp_path):
    replay = Session(
        ReplayBackend({"backend": "anthropic"}, stage="propose"), ResponseCache(tmp_path)
    )
    with pytest.raises(LMError, match=r"stage 'propose'.*prompt hash [0-9a-f]{16}"):
        replay.ask(PROMPT, parse_proposal)
