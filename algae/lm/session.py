"""Ask a backend through the cache, parse the answer, and re-ask with what was wrong with it.

An answer can be unusable twice over: it may not parse (the wrong shape), or it may parse and
then fail the checks its value takes (generated code refused by the static check, the sandbox
or the "varies over the set" test). Either way the model is told why, in a follow-up turn of
the same conversation, while the re-ask budget (`lm.max_reasks`) lasts. Every attempt is an
Exchange kept for the artifacts, so that prompts and answers of every iteration stay
inspectable, and usage is summed per run.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Generic, TypeVar

from algae.lm.backends import AnswerTool, Backend, LMError, RequestRefused
from algae.lm.cache import (
    ANSWER,
    REFUSED,
    UNPARSEABLE,
    Entry,
    Reply,
    ResponseCache,
    exchange_key,
)
from algae.lm.parsing import ANSWER_SCHEMAS, ParseError
from algae.lm.prompts import Prompt

T = TypeVar("T")

REASK = (
    "Your answer could not be used: {error}. Answer the same question again, in exactly the "
    "requested format and with nothing else."
)
#: The reason is quoted as a JSON string: it can hold text the model wrote (a refused call,
#: an error message), and quoting keeps that text from reading as part of our instructions.
REJECTED = (
    "Your answer was read, then refused by the checks it must pass. The reason, as a JSON "
    "string: {reason}. Answer the same question again so that it passes, in exactly the "
    "requested format and with nothing else."
)


def answer_tool(backend: Backend, query: str) -> AnswerTool | None:
    """The tool a structured backend answers this query through; None for the others."""
    if getattr(backend, "structured", False) and query in ANSWER_SCHEMAS:
        return AnswerTool(query, ANSWER_SCHEMAS[query])
    return None


@dataclass(frozen=True)
class Exchange:
    attempt: int
    key: str
    system: str
    messages: list[dict[str, str]]
    answer: str
    stop_reason: str
    usage: dict[str, int]
    from_cache: bool
    parse_error: str | None
    basis: dict[str, Any] = field(default_factory=dict)
    #: why the checks refused this attempt's parsed answer (None: not refused)
    rejection: str | None = None


@dataclass
class Answer(Generic[T]):
    value: T | None
    exchanges: list[Exchange] = field(default_factory=list)
    #: the last attempt's parse error, where it did not parse
    error: str | None = None
    #: why the checks refused the last parsed answer ('' if they passed it or never ran)
    rejection: str = ""


@dataclass(frozen=True)
class Request(Generic[T]):
    """One question: its prompt, how to read the answer, and what the offline backend sees."""

    prompt: Prompt
    parse: Callable[[str], T]
    context: Any = None
    context_digest: str = ""


@dataclass
class _Conversation(Generic[T]):
    request: Request[T]
    messages: list[dict[str, str]]
    attempts_left: int
    answer: Answer[T] = field(default_factory=lambda: Answer(None))
    checked: bool = False


@dataclass
class Session:
    """A backend, its cache and the re-ask budget; counts the calls that reached the backend."""

    backend: Backend
    cache: ResponseCache
    max_reasks: int = 2
    backend_calls: int = 0
    #: how many runs' questions a stage may have in flight at once (lm.concurrency; network
    #: backends only): each conversation is keyed by its own turns, so the answers and the
    #: artifacts are those of a serial run
    concurrency: int = 1
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def __getstate__(self) -> dict[str, Any]:
        """A session pickles without its lock (a Ray task takes a copy; the count it adds is
        returned with each run's result, stages/shared/running.each_run)."""
        state = self.__dict__.copy()
        del state["_lock"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._lock = threading.Lock()

    def ask(
        self,
        prompt: Prompt,
        parse: Callable[[str], T],
        context: Any = None,
        context_digest: str = "",
    ) -> Answer[T]:
        """One question, re-asked while its answer does not parse."""
        (answer,) = self.ask_checked([Request(prompt, parse, context, context_digest)])
        return answer

    def ask_checked(
        self,
        requests: Sequence[Request[T]],
        check: Callable[[list[T]], list[str]] | None = None,
    ) -> list[Answer[T]]:
        """Several questions; every answer that parses is checked, all of a round in one call
        of `check` (one sandbox run for a scene's features), which gives '' or the reason to
        refuse each. A refused answer is re-asked with its reason while its budget lasts: one
        first attempt and `max_reasks` more, parse errors and refusals alike."""
        talks = [
            _Conversation(r, [{"role": "user", "content": r.prompt.user}], 1 + self.max_reasks)
            for r in requests
        ]
        for talk in talks:
            self._until_parsed(talk)
        while check is not None:
            due = [t for t in talks if t.answer.value is not None and not t.checked]
            if not due:
                break
            problems = check([t.answer.value for t in due])  # type: ignore[misc]
            for talk, problem in zip(due, problems, strict=True):
                talk.checked = True
                talk.answer.rejection = problem
                if not problem:
                    continue
                last = talk.answer.exchanges[-1]
                talk.answer.exchanges[-1] = replace(last, rejection=problem)
                if talk.attempts_left == 0:
                    continue
                talk.messages = [
                    *talk.messages,
                    {"role": "assistant", "content": last.answer},
                    {"role": "user", "content": REJECTED.format(reason=json.dumps(problem))},
                ]
                talk.answer.value, talk.checked = None, False
                self._until_parsed(talk)
        return [t.answer for t in talks]

    def _until_parsed(self, talk: _Conversation[T]) -> None:
        """Ask on from the conversation's last turn until an answer parses or the attempts
        run out; a parse error is told to the model in the next turn."""
        prompt, answer = talk.request.prompt, talk.answer
        identity = self.backend.identity
        tool = answer_tool(self.backend, prompt.query)
        extra: dict[str, Any] = {} if tool is None else {"tool": tool}
        if hasattr(self.backend, "cache_queries"):  # it decides per query what to cache
            extra["query"] = prompt.query
        while talk.attempts_left > 0:
            talk.attempts_left -= 1
            messages = talk.messages
            key = exchange_key(identity, prompt.system, messages, talk.request.context_digest)
            entry = self.cache.get(key)
            from_cache = entry is not None
            if entry is None:
                try:
                    reply = self.backend.complete(
                        prompt.system, messages, talk.request.context, **extra
                    )
                except RequestRefused as exc:  # the server's message stands as the answer
                    reply = Reply(text=str(exc), stop_reason=REFUSED, usage={})
                except LMError as exc:
                    raise LMError(f"{exc} [query {prompt.query}, prompt hash {key[:16]}]") from None
                with self._lock:
                    self.backend_calls += 1
            else:
                reply = entry.reply
            refused = reply.stop_reason == REFUSED
            try:
                if refused:
                    raise ParseError(f"the server refused the request ({reply.text})")
                if reply.stop_reason == "max_tokens":
                    raise ParseError("the answer was cut off at the token limit; answer briefly")
                value = talk.request.parse(reply.text)
                error = None
            except ParseError as exc:
                value, error = None, str(exc)
            if not from_cache:
                self.cache.put(
                    key,
                    Entry(reply, REFUSED if refused else ANSWER if error is None else UNPARSEABLE),
                    identity=identity,
                    system=prompt.system,
                    messages=messages,
                )
            answer.exchanges.append(
                Exchange(
                    len(answer.exchanges),
                    key,
                    prompt.system,
                    list(messages),
                    reply.text,
                    reply.stop_reason,
                    reply.usage,
                    from_cache,
                    error,
                    reply.basis,
                )
            )
            answer.error = error
            if error is None:
                answer.value = value
                return
            if refused:  # asking again, with more text, would be refused again
                talk.attempts_left = 0
                return
            talk.messages = [
                *messages,
                {"role": "assistant", "content": reply.text},
                {"role": "user", "content": REASK.format(error=error)},
            ]
