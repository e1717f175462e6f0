"""Language-model backends behind one small interface: Claude, OpenAI-compatible servers,
replay-only, and offline."""

from __future__ import annotations

import importlib
import json
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Protocol

from algae.artifacts import write_text
from algae.errors import AlgaeError
from algae.lm.cache import Reply
from algae.lm.parsing import tool_answer_text


class LMError(AlgaeError):
    """The backend could not answer (no key, network, server error, cache miss in replay)."""


class RequestRefused(LMError):
    """The server refused this one request as malformed or too large (HTTP 400, 413, 422),
    e.g. a prompt longer than the model's context: the query fails, the run goes on."""


#: Statuses that refuse the request itself; every other error after retries stops the stage.
REFUSING_STATUSES = (400, 413, 422)


def status_error(where: str, status: int, message: str) -> LMError:
    """The error for an HTTP status that the SDK's retries did not get past."""
    kind = RequestRefused if status in REFUSING_STATUSES else LMError
    return kind(f"{where}: HTTP {status} after retries: {message}")


class Backend(Protocol):
    """identity says what determines an answer, and is part of every cache key. A backend
    with `structured` true is also given the answer's schema, as a tool to call."""

    @property
    def identity(self) -> dict[str, Any]: ...

    def complete(self, system: str, messages: list[dict[str, str]], context: Any) -> Reply: ...


@dataclass(frozen=True)
class AnswerTool:
    """The one tool a structured answer comes through: the query's name and input schema."""

    query: str
    schema: dict[str, Any]

    @property
    def name(self) -> str:
        return f"give_{self.query}_answer"

    description = "Give your answer by calling this tool, once."


#: The file, in a backend's cache folder, that remembers which snapshot each model name was
#: resolved to, so that a replay (no network) keys its lookups as the live run did.
SNAPSHOTS_FILE = "snapshots.json"


def _snapshot_entry(base_url: str, model: str) -> str:
    return f"{base_url} {model}"


def _snapshot_book(path: Path) -> dict[str, str]:
    try:
        book = json.loads(path.read_text(encoding="utf-8")) if path.exists() else {}
    except (OSError, ValueError) as exc:
        raise LMError(f"{path}: not a readable snapshot record ({exc})") from None
    if not isinstance(book, dict):
        raise LMError(f"{path}: not a readable snapshot record (expected a JSON object)")
    return book


def recorded_snapshot(folder: Path, base_url: str, model: str) -> str | None:
    """The snapshot a live run recorded for this server and model name, if any."""
    found = _snapshot_book(folder / SNAPSHOTS_FILE).get(_snapshot_entry(base_url, model))
    return found if isinstance(found, str) else None


def record_snapshot(folder: Path, base_url: str, model: str, snapshot: str) -> None:
    """Add the resolution to the folder's record (written atomically; left alone where it
    already holds it, as it does for every stage after the first)."""
    path = folder / SNAPSHOTS_FILE
    book = _snapshot_book(path)
    entry = _snapshot_entry(base_url, model)
    if book.get(entry) != snapshot:
        write_text(path, json.dumps({**book, entry: snapshot}, sort_keys=True, indent=1) + "\n")


@dataclass
class Snapshot:
    """Which model a name stands for on a server, asked once per process of its models
    endpoint: Anthropic resolves an alias (claude-sonnet-4-5) to its dated snapshot, so that
    once the alias moves on, the old snapshot's cached answers are not taken for the new
    one's. None where the server has no models endpoint, or, in a replay, where the live run
    recorded none; the identity then holds the name alone. A live run records what it
    resolved in its cache folder, for replays to key their lookups the same way."""

    folder: Path | None = None
    value: str | None = None
    resolved: bool = False

    def get(self, retrieve: Callable[[], str | None], base_url: str, model: str) -> str | None:
        if not self.resolved:
            self.value = retrieve()
            self.resolved = True
            if self.value is not None and self.folder is not None:
                record_snapshot(self.folder, base_url, model, self.value)
        return self.value

    @classmethod
    def as_recorded(cls, folder: Path, base_url: str, model: str) -> Snapshot:
        """For a replay: what the live run resolved, without asking any server."""
        return cls(folder, recorded_snapshot(folder, base_url, model), resolved=True)


@contextmanager
def sdk_errors(sdk: Any, where: str, timeout: float, retries: int) -> Iterator[None]:
    """The errors of an SDK call as ours, once the SDK's own retries are spent. Anthropic's
    and OpenAI's SDKs are generated alike and name their errors alike."""
    try:
        yield
    except sdk.APITimeoutError:
        raise LMError(f"{where}: no answer within {timeout:g} s after {retries} retries") from None
    except sdk.APIStatusError as exc:
        raise status_error(where, exc.status_code, exc.message) from None
    except sdk.APIConnectionError as exc:
        raise LMError(f"{where}: cannot reach the server ({exc})") from None
    except (sdk.APIResponseValidationError, ValueError) as exc:
        raise LMError(f"{where}: the server's answer was malformed ({exc})") from None


def retrieve_snapshot(sdk: Any, client: Any, model: str, where: str) -> str | None:
    """The id the server's models endpoint gives the model name; None where the server has
    no such endpoint or the key may not use it."""
    try:
        return str(client.models.retrieve(model).id)
    except (sdk.NotFoundError, sdk.PermissionDeniedError):
        return None
    except sdk.APIStatusError as exc:
        raise status_error(f"{where} (models)", exc.status_code, exc.message) from None
    except sdk.APIError as exc:
        raise LMError(f"{where}: cannot ask which model '{model}' is ({exc})") from None


def _function_answer(tool: AnswerTool, arguments: str) -> str:
    """Function-call arguments (a JSON string) as the parser's text; arguments that are not
    JSON are passed on as they are, for the parser to name what is wrong."""
    try:
        return tool_answer_text(tool.query, json.loads(arguments))
    except (TypeError, ValueError):
        return str(arguments)


@dataclass
class LiveBackend:
    """What Claude's and OpenAI's backends share: the settings an answer depends on, the
    server they talk to, the model snapshot it resolves the name to, and one SDK client."""

    #: the backend's name in params and identities, its SDK's module and client class, and
    #: where it goes when neither params nor the environment say (set by each subclass)
    NAME: ClassVar[str] = ""
    SDK: ClassVar[str] = ""
    CLIENT: ClassVar[str] = ""
    DEFAULT_URL: ClassVar[str] = ""

    model: str
    max_tokens: int
    temperature: float | None = None
    max_retries: int = 4
    timeout: float = 60.0
    base_url: str | None = None
    api_key: str | None = None
    #: answers through a tool with the query's input schema (tool use, function calling)
    structured: bool = True
    snapshot: Snapshot = field(default_factory=Snapshot)
    _client: Any = field(default=None, repr=False)

    @property
    def identity(self) -> dict[str, Any]:
        """What an answer depends on, the server and the model snapshot included: a cache
        filled through a proxy or a local stand-in, or by an alias's earlier snapshot, must
        not be replayed as the API's answers."""
        identity: dict[str, Any] = {
            "backend": self.NAME,
            "model": self.model,
            "max_tokens": self.max_tokens,
            "temperature": self.temperature,
            "base_url": self.resolved_base_url,
        }
        if self.structured:  # answers through a tool are not the same answers as free text
            identity["structured"] = True
        sdk = importlib.import_module(self.SDK)
        snapshot = self.snapshot.get(
            lambda: retrieve_snapshot(sdk, self.client(), self.model, self.NAME),
            self.resolved_base_url,
            self.model,
        )
        if snapshot is not None:
            identity["snapshot"] = snapshot
        return identity

    @property
    def resolved_base_url(self) -> str:
        """The server the SDK talks to: params' base_url, else the SDK's environment variable
        (ANTHROPIC_BASE_URL, OPENAI_BASE_URL), else the API's own address."""
        variable = f"{self.NAME.upper()}_BASE_URL"
        return (self.base_url or os.environ.get(variable) or self.DEFAULT_URL).rstrip("/")

    def client(self):
        if self._client is None:
            make = getattr(importlib.import_module(self.SDK), self.CLIENT)
            self._client = make(
                api_key=self.key(),
                base_url=self.resolved_base_url,
                max_retries=self.max_retries,
                timeout=self.timeout,
            )
        return self._client

    def key(self) -> str:
        raise NotImplementedError


#: The queries whose prompt prefix is marked for the provider's cache. A marked prefix costs
#: the write premium once (Claude: 1.25x the input price) and saves on every later read
#: (0.1x the input price), and it is read again only when the same conversation goes on: a
#: re-ask. Marking pays where a query is re-asked more often than premium / saving
#: (0.25 / 0.9 = 0.28 at the list prices). Code is re-asked whenever the checks refuse it;
#: a propose answer only when it does not parse, which a tool-use answer almost never does,
#: and the propose prompts are the long ones: marking them wrote 213k tokens that nothing
#: read (issue #33). A prefix under the provider's minimum is never written, so its length
#: needs no estimate here: marking one costs nothing.
CACHED_QUERIES = ("synthesize",)


def worth_caching(query: str, cached_queries: tuple[str, ...] = CACHED_QUERIES) -> bool:
    """Whether a query's prefix is marked for the provider's cache (CACHED_QUERIES)."""
    return query in cached_queries


#: Where the anthropic SDK sends requests when nothing else is set.
DEFAULT_ANTHROPIC_URL = "https://api.anthropic.com"


@dataclass
class AnthropicBackend(LiveBackend):
    """Claude through the official SDK; the SDK retries 429, 529 and connection errors.

    Since anthropic 1.0 the SDK has no `temperature` argument; where one is set it travels in
    the request body, which models that still take sampling settings accept.
    """

    NAME: ClassVar[str] = "anthropic"
    SDK: ClassVar[str] = "anthropic"
    CLIENT: ClassVar[str] = "Anthropic"
    DEFAULT_URL: ClassVar[str] = DEFAULT_ANTHROPIC_URL

    #: mark the system text and first question as a cacheable prefix (changes no answer),
    #: for the queries of `cache_queries` only (worth_caching)
    prompt_caching: bool = True
    cache_queries: tuple[str, ...] = CACHED_QUERIES

    def key(self) -> str:
        key = self.api_key or os.environ.get("ANTHROPIC_API_KEY")
        if not key:
            raise LMError(
                "lm.backend is 'anthropic' but ANTHROPIC_API_KEY is not set: export your "
                "key, or set lm.backend to 'offline' (no key needed) or 'replay' (answers "
                "from the cache only) in params.yaml"
            )
        return key

    def complete(
        self,
        system: str,
        messages: list[dict[str, str]],
        context: Any,
        tool: AnswerTool | None = None,
        query: str = "",
    ) -> Reply:
        import anthropic

        extra = {} if self.temperature is None else {"temperature": self.temperature}
        tools = {}
        if tool is not None:
            tools = {
                "tools": [
                    {
                        "name": tool.name,
                        "description": tool.description,
                        "input_schema": tool.schema,
                    }
                ],
                "tool_choice": {"type": "tool", "name": tool.name},
            }
        with sdk_errors(anthropic, "anthropic", self.timeout, self.max_retries):
            response = self.client().messages.create(
                model=self.model,
                max_tokens=self.max_tokens,
                system=system,
                messages=with_cache_breakpoint(messages)
                if self.prompt_caching and worth_caching(query, self.cache_queries)
                else messages,
                extra_body=extra or None,
                **tools,
            )
        try:
            called = [b for b in response.content if getattr(b, "type", "") == "tool_use"]
            text = (
                tool_answer_text(tool.query, called[0].input)
                if tool is not None and called
                else "".join(b.text for b in response.content if getattr(b, "type", "") == "text")
            )
            usage = {
                "input_tokens": int(response.usage.input_tokens),
                "output_tokens": int(response.usage.output_tokens),
            }
            for counted in ("cache_creation_input_tokens", "cache_read_input_tokens"):
                if getattr(response.usage, counted, None) is not None:
                    usage[counted] = int(getattr(response.usage, counted))
            stop = str(response.stop_reason)
        except (AttributeError, TypeError, ValueError) as exc:
            raise LMError(f"anthropic: the server's answer was malformed ({exc})") from None
        return Reply(text=text, stop_reason=stop, usage=usage)


def with_cache_breakpoint(messages: list[dict[str, str]]) -> list[dict[str, Any]]:
    """The messages with the first question marked as the end of a cacheable prefix
    (Anthropic's cache_control): a re-ask resends it whole, followed by the answer and what
    was wrong with it, and then reads the prefix from the server's cache at a tenth of the
    price. The system text comes before it and is cached with it."""
    if not messages:
        return messages
    first, *rest = messages
    block = {"type": "text", "text": first["content"], "cache_control": {"type": "ephemeral"}}
    return [{"role": first["role"], "content": [block]}, *rest]


#: Where the openai SDK sends requests when nothing else is set.
DEFAULT_OPENAI_URL = "https://api.openai.com/v1"

#: Chat-completions finish reasons in the Messages API's words, which the session reads:
#: "length" is an answer cut off at the token limit.
_FINISH_REASONS = {"stop": "end_turn", "length": "max_tokens", "tool_calls": "tool_use"}


@dataclass
class OpenAIBackend(LiveBackend):
    """Any server that speaks OpenAI's chat completions: OpenAI itself (GPT-4o, the paper's
    model), or a local one (llama.cpp's, vLLM, Ollama) at `base_url`. The SDK retries 429,
    5xx and connection errors. The key comes from the environment variable `api_key_env`; a
    local server that needs none gets a placeholder, since the SDK insists on some key."""

    NAME: ClassVar[str] = "openai"
    SDK: ClassVar[str] = "openai"
    CLIENT: ClassVar[str] = "OpenAI"
    DEFAULT_URL: ClassVar[str] = DEFAULT_OPENAI_URL

    api_key_env: str = "OPENAI_API_KEY"

    def key(self) -> str:
        key = self.api_key or os.environ.get(self.api_key_env)
        if key:
            return key
        if self.resolved_base_url == DEFAULT_OPENAI_URL:
            raise LMError(
                f"lm.backend is 'openai' but {self.api_key_env} is not set: export "
                "your key, point lm.openai.base_url at a local server, or set "
                "lm.backend to 'offline' or 'replay' in params.yaml"
            )
        return "no-key"  # a local server ignores it

    def complete(
        self,
        system: str,
        messages: list[dict[str, str]],
        context: Any,
        tool: AnswerTool | None = None,
    ) -> Reply:
        import openai

        extra: dict[str, Any] = (
            {} if self.temperature is None else {"temperature": self.temperature}
        )
        if tool is not None:
            function = {"name": tool.name, "description": tool.description}
            extra["tools"] = [
                {"type": "function", "function": function | {"parameters": tool.schema}}
            ]
            extra["tool_choice"] = {"type": "function", "function": {"name": tool.name}}
        where = f"openai ({self.resolved_base_url})"
        with sdk_errors(openai, where, self.timeout, self.max_retries):
            response = self.client().chat.completions.create(
                model=self.model,
                max_tokens=self.max_tokens,
                messages=[{"role": "system", "content": system}, *messages],
                **extra,
            )
        try:
            choice = response.choices[0]
            calls = choice.message.tool_calls or []
            if tool is not None and calls:
                text = _function_answer(tool, calls[0].function.arguments)
            else:
                text = choice.message.content or ""
            if not isinstance(text, str):
                raise TypeError("the message content is not text")
            usage = {
                "input_tokens": int(response.usage.prompt_tokens),
                "output_tokens": int(response.usage.completion_tokens),
            }
            details = getattr(response.usage, "prompt_tokens_details", None)
            cached = getattr(details, "cached_tokens", None)
            if cached is not None:  # OpenAI caches by itself
                # prompt_tokens holds the cached ones; input_tokens is the uncached rest, as
                # in Claude's usage, so that each token is priced once (results.lm_use)
                usage["input_tokens"] -= int(cached)
                usage["cache_read_input_tokens"] = int(cached)
            finish = str(choice.finish_reason)
        except (AttributeError, IndexError, TypeError, ValueError) as exc:
            raise LMError(f"{where}: the server's answer was malformed ({exc})") from None
        return Reply(text=text, stop_reason=_FINISH_REASONS.get(finish, finish), usage=usage)


@dataclass
class ReplayBackend:
    """Answers only from the cache, as the backend it replays would have been keyed."""

    replays: dict[str, Any]
    stage: str = ""

    @property
    def identity(self) -> dict[str, Any]:
        return self.replays

    def complete(self, system: str, messages: list[dict[str, str]], context: Any) -> Reply:
        raise LMError(f"replay: stage '{self.stage}' asked a prompt that is not in the cache")
