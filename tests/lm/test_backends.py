"""The Claude backend against a local server that speaks the Messages API."""

from pathlib import Path

import numpy as np
import pytest

from algae.errors import AlgaeError
from algae.lm.backends import AnthropicBackend, LMError, ReplayBackend
from algae.lm.cache import ResponseCache
from algae.lm.parsing import parse_proposal
from algae.lm.prompts import Prompt
from algae.lm.session import Session
from algae.user.benchmark import load_benchmark
from tests.feature_source import body
from tests.lm.fake_messages_api import FakeMessagesAPI, error, message

GOOD = '{"name": "stove_proximity", "description": "closeness to the stove", "confidence": 0.8}'
PROMPT = Prompt("propose", "system text", "user text")
ROOT = Path(__file__).resolve().parents[2]


#: settings both network backends are tested with
SETTINGS = {"max_tokens": 200, "temperature": 0.0, "max_retries": 2, "timeout": 5.0}


def backend(url, **kw):
    return AnthropicBackend(
        **(SETTINGS | {"model": "claude-test", "base_url": url, "api_key": "test-key"} | kw)
    )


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
    assert request["body"]["messages"][0]["content"] == "user text"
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
    assert AnthropicBackend("claude-test", 100).resolved_base_url == "http://proxy.example"
    monkeypatch.delenv("ANTHROPIC_BASE_URL")
    assert AnthropicBackend("claude-test", 100).resolved_base_url == "https://api.anthropic.com"


def test_replay_miss_names_stage_and_prompt_hash(tmp_path):
    replay = Session(
        ReplayBackend({"backend": "anthropic"}, stage="propose"), ResponseCache(tmp_path)
    )
    with pytest.raises(LMError, match=r"stage 'propose'.*prompt hash [0-9a-f]{16}"):
        replay.ask(PROMPT, parse_proposal)


def test_code_refused_by_the_sandbox_is_reasked_through_claude_and_the_second_is_used(
    api, tmp_path
):
    """The issue's target: a first answer whose code fails the checks, a re-ask that carries
    the reason, and the second answer's code becomes the feature."""
    from algae.lm.queries import ACCEPTED, synthesize_feature
    from algae.user.oracle import collect

    stove = load_benchmark(ROOT / "scenes" / "gridrobot_stove.yaml")
    scene = collect(stove, 0, 1, 50.0, 0).scenes[0]
    constant = "```python\ndef feature(states, scene):\n    return states[:, 0] * 0.0\n```"
    varying = "```python\ndef feature(states, scene):\n    return states[:, 0]\n```"
    api.queue += [(200, message(constant), 0), (200, message(varying), 0)]
    session = Session(backend(api.url), ResponseCache(tmp_path), max_reasks=1)
    outcome = synthesize_feature(session, ROOT / "prompts", scene, "x_position", "the x cell")
    assert outcome.status == ACCEPTED, (outcome.reason, [e.answer for e in outcome.exchanges])
    assert "states[:, 0]\n" in outcome.feature.code
    assert "* 0.0" not in outcome.feature.code
    reask = api.requests[1]["body"]["messages"]
    assert reask[1] == {"role": "assistant", "content": constant}
    assert (
        "refused" in reask[2]["content"]
        and "constant over the trajectory set" in reask[2]["content"]
    )
    first, second = outcome.exchanges
    assert "constant" in first.rejection and second.rejection is None


# --- an OpenAI-compatible chat-completions server -------------------------------------------


def openai_backend(url, **kw):
    from algae.lm.backends import OpenAIBackend

    return OpenAIBackend(
        **(SETTINGS | {"model": "gpt-test", "base_url": f"{url}/v1", "api_key": "test-key"} | kw)
    )


def test_openai_good_answer_sends_the_system_text_first_and_maps_usage(api, tmp_path):
    from tests.lm.fake_messages_api import chat_completion

    api.queue.append((200, chat_completion(GOOD, prompt_tokens=30, completion_tokens=9), 0))
    answer = Session(openai_backend(api.url), ResponseCache(tmp_path)).ask(PROMPT, parse_proposal)
    assert answer.value.name == "stove_proximity"
    assert answer.exchanges[0].usage == {"input_tokens": 30, "output_tokens": 9}
    assert answer.exchanges[0].stop_reason == "end_turn"
    request = api.requests[0]
    assert request["path"] == "/v1/chat/completions"
    headers = {k.lower(): v for k, v in request["headers"].items()}
    assert headers["authorization"] == "Bearer test-key"
    assert request["body"]["messages"] == [
        {"role": "system", "content": "system text"},
        {"role": "user", "content": "user text"},
    ]
    assert request["body"]["model"] == "gpt-test" and request["body"]["max_tokens"] == 200


@pytest.mark.parametrize("status", [429, 500, 503])
def test_openai_rate_limits_and_server_errors_are_retried(api, tmp_path, status):
    from tests.lm.fake_messages_api import chat_completion

    api.queue += [(status, {"error": {"message": "busy"}}, 0), (200, chat_completion(GOOD), 0)]
    answer = Session(openai_backend(api.url), ResponseCache(tmp_path)).ask(PROMPT, parse_proposal)
    assert answer.value is not None and len(api.requests) == 2


def test_openai_persistent_errors_name_the_server_and_cache_nothing(api, tmp_path):
    api.queue += [(500, {"error": {"message": "down"}}, 0)] * 3
    with pytest.raises(LMError, match=r"openai \(http://127\.0\.0\.1:\d+/v1\): HTTP 500"):
        Session(openai_backend(api.url), ResponseCache(tmp_path)).ask(PROMPT, parse_proposal)
    assert not list(tmp_path.rglob("*.json"))


@pytest.mark.parametrize(
    "body",
    [{"id": "x", "object": "chat.completion", "choices": []}, b"not json at all"],
    ids=["no choices", "not json"],
)
def test_openai_malformed_answers_are_a_clear_error(api, tmp_path, body):
    api.queue.append((200, body, 0))
    with pytest.raises(LMError, match=r"the server.s answer was malformed"):
        Session(openai_backend(api.url, max_retries=0), ResponseCache(tmp_path)).ask(
            PROMPT, parse_proposal
        )


def test_openai_cut_off_and_empty_answers_are_reasked(api, tmp_path):
    from tests.lm.fake_messages_api import chat_completion

    api.queue += [
        (200, chat_completion('{"name": "sto', finish_reason="length"), 0),
        (200, chat_completion(None), 0),
        (200, chat_completion(GOOD), 0),
    ]
    answer = Session(openai_backend(api.url), ResponseCache(tmp_path)).ask(PROMPT, parse_proposal)
    assert answer.value.name == "stove_proximity"
    assert "cut off" in answer.exchanges[0].parse_error and answer.exchanges[1].parse_error
    assert len(api.requests) == 3


def test_openai_needs_a_key_for_openai_itself_but_not_for_a_local_server(monkeypatch):
    from algae.lm.backends import OpenAIBackend

    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    monkeypatch.delenv("OPENAI_BASE_URL", raising=False)
    with pytest.raises(LMError, match="OPENAI_API_KEY is not set"):
        OpenAIBackend("gpt-4o", 100).client()
    local = OpenAIBackend("smollm2", 100, base_url="http://127.0.0.1:8080/v1")
    assert local.client().api_key == "no-key"
    monkeypatch.setenv("MY_KEY", "k")
    assert OpenAIBackend("gpt-4o", 100, api_key_env="MY_KEY").client().api_key == "k"


def test_openai_cache_keys_differ_by_server(api):
    a = openai_backend(api.url).identity
    b = openai_backend(api.url.replace("127.0.0.1", "localhost")).identity
    assert a["base_url"] != b["base_url"] and a["backend"] == "openai"


def test_params_select_the_openai_backend_and_a_replay_keys_as_it_did(api, tmp_path):
    from algae.lm.backends import OpenAIBackend
    from algae.lm.factory import make_backend

    api.models["gpt-4o"] = "gpt-4o-2024-08-06"
    lm = {
        "backend": "openai",
        "cache": str(tmp_path),
        "openai": {"model": "gpt-4o", "max_tokens": 512, "base_url": f"{api.url}/v1"},
    }
    made = make_backend(lm)
    assert isinstance(made, OpenAIBackend) and made.max_tokens == 512 and made.structured
    assert made.identity["snapshot"] == "gpt-4o-2024-08-06" and api.model_lookups == ["gpt-4o"]
    replayed = make_backend({**lm, "backend": "replay", "replay_of": "openai"})
    assert replayed.identity == made.identity and api.model_lookups == ["gpt-4o"]
    plain = make_backend({**lm, "openai": {**lm["openai"], "structured": False}})
    assert not plain.structured and "structured" not in plain.identity
    with pytest.raises(AlgaeError, match="'structured' should be true or false"):
        make_backend({**lm, "openai": {**lm["openai"], "structured": "no"}})


@pytest.mark.parametrize("make", ["anthropic", "openai"])
def test_the_resolved_snapshot_keys_the_cache(api, tmp_path, make):
    """An alias that moves on to a new snapshot is asked again, not answered from the old
    snapshot's cache; a server without a models endpoint keys by the name alone."""
    from tests.lm.fake_messages_api import chat_completion

    name = "claude-test" if make == "anthropic" else "gpt-test"
    reply = message(GOOD) if make == "anthropic" else chat_completion(GOOD)
    build = backend if make == "anthropic" else openai_backend
    api.models[name] = f"{name}-2026-01-01"
    first = Session(build(api.url), ResponseCache(tmp_path))
    api.queue.append((200, reply, 0))
    first.ask(PROMPT, parse_proposal)
    assert first.backend.identity["snapshot"] == f"{name}-2026-01-01"
    api.queue.append((200, reply, 0))
    same = Session(build(api.url), ResponseCache(tmp_path))
    same.ask(PROMPT, parse_proposal)
    assert same.backend_calls == 0
    api.models[name] = f"{name}-2026-06-01"  # the alias moved on
    moved = Session(build(api.url), ResponseCache(tmp_path))
    moved.ask(PROMPT, parse_proposal)
    assert moved.backend_calls == 1
    del api.models[name]  # no models endpoint for it: the name alone
    assert "snapshot" not in build(api.url).identity


@pytest.mark.parametrize("make", ["anthropic", "openai"])
def test_a_request_the_server_refuses_fails_that_query_only_and_is_replayed(api, tmp_path, make):
    """A prompt longer than the model's context is refused with HTTP 400: the query is
    recorded as failed with the server's message, not re-asked, and a rerun replays it."""
    refusal = {
        "error": {
            "message": "This model's maximum context length is 8192 tokens.",
            "type": "invalid_request_error",
            "code": "context_length_exceeded",
        }
    }
    api.queue.append((400, refusal, 0))
    made = backend(api.url) if make == "anthropic" else openai_backend(api.url)
    answer = Session(made, ResponseCache(tmp_path)).ask(PROMPT, parse_proposal)
    assert answer.value is None and len(api.requests) == 1
    assert "the server refused the request" in answer.error and "HTTP 400" in answer.error
    assert "maximum context length" in answer.exchanges[0].answer
    again = Session(made, ResponseCache(tmp_path))
    replayed = again.ask(PROMPT, parse_proposal)
    assert again.backend_calls == 0 and replayed.error == answer.error


def test_an_unknown_model_still_stops_the_stage(api, tmp_path):
    api.queue.append((404, {"error": {"message": "model 'nope' not found"}}, 0))
    with pytest.raises(LMError, match="HTTP 404"):
        Session(openai_backend(api.url), ResponseCache(tmp_path)).ask(PROMPT, parse_proposal)


def test_claude_gets_a_codes_first_question_as_a_cached_prefix_and_cache_tokens_are_kept(
    api, tmp_path
):
    from algae.lm.parsing import parse_function

    reply = message("```python\n" + body("return states[:, 0]") + "```")
    reply["usage"] |= {"cache_creation_input_tokens": 1500, "cache_read_input_tokens": 0}
    api.queue.append((200, reply, 0))
    asked = Prompt("synthesize", "system text", "user text")
    answer = Session(backend(api.url, structured=False), ResponseCache(tmp_path)).ask(
        asked, parse_function
    )
    sent = api.requests[0]["body"]["messages"]
    assert sent == [
        {
            "role": "user",
            "content": [
                {"type": "text", "text": "user text", "cache_control": {"type": "ephemeral"}}
            ],
        }
    ]
    assert answer.exchanges[0].usage["cache_creation_input_tokens"] == 1500
    # the cache key is the plain conversation: switching caching off replays the same answer
    plain = Session(
        backend(api.url, prompt_caching=False, structured=False), ResponseCache(tmp_path)
    )
    assert plain.ask(asked, parse_function).exchanges[0].from_cache


def test_claude_gets_a_propose_question_unmarked_as_it_is_hardly_ever_asked_again(api, tmp_path):
    api.queue.append((200, message(GOOD), 0))
    Session(backend(api.url), ResponseCache(tmp_path)).ask(PROMPT, parse_proposal)
    assert api.requests[0]["body"]["messages"] == [{"role": "user", "content": "user text"}]


def test_openai_cached_prompt_tokens_are_kept(api, tmp_path):
    from tests.lm.fake_messages_api import chat_completion

    reply = chat_completion(GOOD, prompt_tokens=1500)
    reply["usage"]["prompt_tokens_details"] = {"cached_tokens": 1024}
    api.queue.append((200, reply, 0))
    answer = Session(openai_backend(api.url), ResponseCache(tmp_path)).ask(PROMPT, parse_proposal)
    # prompt_tokens counts the cached ones too: each token is kept under one kind
    assert answer.exchanges[0].usage["cache_read_input_tokens"] == 1024
    assert answer.exchanges[0].usage["input_tokens"] == 476


# --- structured answers: tool use (Claude) and function calling (OpenAI) ---------------------


def test_claude_answers_through_the_querys_tool_and_the_parser_reads_its_input(api, tmp_path):
    from algae.lm.parsing import ANSWER_SCHEMAS

    reply = message("")
    reply["content"] = [
        {
            "type": "tool_use",
            "id": "toolu_1",
            "name": "give_propose_answer",
            "input": {"name": "stove_proximity", "description": "closeness", "confidence": 0.6},
        }
    ]
    reply["stop_reason"] = "tool_use"
    api.queue.append((200, reply, 0))
    answer = Session(backend(api.url), ResponseCache(tmp_path)).ask(PROMPT, parse_proposal)
    assert answer.value.name == "stove_proximity" and answer.value.confidence == 0.6
    body = api.requests[0]["body"]
    assert body["tools"][0]["input_schema"] == ANSWER_SCHEMAS["propose"]
    assert body["tool_choice"] == {"type": "tool", "name": "give_propose_answer"}


def test_code_comes_through_openai_function_calling_and_off_schema_input_is_reasked(api, tmp_path):
    import json

    from algae.lm.parsing import parse_function
    from tests.lm.fake_messages_api import chat_completion

    def called(arguments):
        reply = chat_completion(None, finish_reason="tool_calls")
        reply["choices"][0]["message"]["tool_calls"] = [
            {
                "id": "call_1",
                "type": "function",
                "function": {"name": "give_synthesize_answer", "arguments": arguments},
            }
        ]
        return reply

    code = "def feature(states, scene):\n    return states[:, 0]\n"
    api.queue += [
        (200, called('{"source": "not the field asked for"}'), 0),
        (200, called(json.dumps({"code": code})), 0),
    ]
    prompt = Prompt("synthesize", "system text", "write the feature")
    answer = Session(openai_backend(api.url), ResponseCache(tmp_path)).ask(prompt, parse_function)
    assert answer.value == code and "```python" in answer.exchanges[1].answer
    assert answer.exchanges[0].parse_error  # the off-schema input reached the parser as JSON
    body = api.requests[0]["body"]
    assert body["tool_choice"] == {
        "type": "function",
        "function": {"name": "give_synthesize_answer"},
    }
    assert body["tools"][0]["function"]["parameters"]["required"] == ["code"]


def test_free_text_where_structured_answers_are_off(api, tmp_path):
    from tests.lm.fake_messages_api import chat_completion

    api.queue.append((200, chat_completion(GOOD), 0))
    off = openai_backend(api.url, structured=False)
    assert "structured" not in off.identity
    Session(off, ResponseCache(tmp_path)).ask(PROMPT, parse_proposal)
    assert "tools" not in api.requests[0]["body"]


# --- a competent stand-in behind each network backend ----------------------------------------


@pytest.mark.parametrize("make", ["anthropic", "openai"])
def test_through_a_competent_stand_in_the_hidden_term_is_named_coded_and_recovered(make, tmp_path):
    """propose and synthesize through each backend against the stand-in: it names the
    scene's missing term, and its first code comes with an import the checks refuse; the
    re-ask carries the refusal, and the second code gives the vocabulary's values."""
    from algae.algorithm import fit, optimize
    from algae.domains import domain_for
    from algae.features.spec import FeatureSpec, parse_name
    from algae.features.values import code_values_many
    from algae.lm.queries import propose_feature, synthesize_feature
    from algae.results import TOKEN_KINDS
    from algae.user.oracle import collect
    from tests.lm.competent_standin import CompetentModel

    spec = load_benchmark(ROOT / "scenes" / "gridrobot_stove.yaml")
    got = collect(spec, 0, 3, 50.0, 0)
    train, known = got.scenes[0], (FeatureSpec("distance", "goal"),)
    domain = domain_for(train.kind)
    missing = [(s.name, domain.describe(s)) for s, _ in spec.true_reward if s not in known]
    model = CompetentModel({(f"Task: {train.task}",): missing}, wrong_first=True)
    with FakeMessagesAPI(responder=model) as server:
        made = backend(server.url) if make == "anthropic" else openai_backend(server.url)
        session = Session(made, ResponseCache(tmp_path), max_reasks=1)
        best = optimize(train, known, fit(train, got.demos, known, 0.1).weights)
        descriptions = [domain.describe(s) for s in known]
        proposed = propose_feature(
            session, ROOT / "prompts", train, got.demos, 0, best.states, known, descriptions, 0.1
        )
        assert (proposed.status, proposed.name) == ("accepted", missing[0][0])
        coded = synthesize_feature(
            session, ROOT / "prompts", train, proposed.name, proposed.description
        )
        billed = dict(model.billed)
        again = synthesize_feature(
            session, ROOT / "prompts", train, proposed.name, proposed.description
        )
    # what the server billed is what the client was told, once: a question the response
    # cache answers again reaches no server (and so the benchmark's counts are the run's)
    exchanges = (*proposed.exchanges, *coded.exchanges)
    told = {
        kind: sum(e.usage.get(counted, 0) for e in exchanges)
        for counted, kind in TOKEN_KINDS.items()
    }
    sent = ("input", "cache_write", "cache_read")
    assert billed["output"] == told["output"] > 0
    assert sum(billed[k] for k in sent) == sum(told[k] for k in sent) > 0
    assert model.billed == billed and again.code == coded.code
    assert model.gaps == []
    assert coded.status == "accepted" and len(coded.exchanges) == 2
    assert "os" in coded.exchanges[0].rejection and "import os" not in coded.code
    states = domain.trajectory_set(train).states
    (values,) = code_values_many([(coded.code, [(train, states)])])
    wanted = parse_name(missing[0][0], "test")
    assert np.allclose(values[0], domain.state_features(train, states, wanted))
