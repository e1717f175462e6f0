"""Ask a backend through the cache, parse the answer, and re-ask with the parse error.

Every attempt is an Exchange kept for the artifacts, so that prompts and answers of every
iteration stay inspectable, and usage is summed per run.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

from algae.lm.backends import Backend, LMError
from algae.lm.cache import ANSWER, UNPARSEABLE, Entry, ResponseCache, exchange_key
from algae.lm.parsing import ParseError
from algae.lm.prompts import Prompt

T = TypeVar("T")

REASK = (
    "Your answer could not be used: {error}. Answer the same question again, in exactly the "
    "requested format and with nothing else."
)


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


@dataclass
class Answer(Generic[T]):
    value: T | None
    exchanges: list[Exchange] = field(default_factory=list)
    error: str | None = None


@dataclass
class Session:
    """A backend, its cache and the re-ask budget; counts the calls that reached the backend."""

    backend: Backend
    cache: ResponseCache
    max_reasks: int = 2
    backend_calls: int = 0

    def ask(
        self,
        prompt: Prompt,
        parse: Callable[[str], T],
        context: Any = None,
        context_digest: str = "",
    ) -> Answer[T]:
        messages = [{"role": "user", "content": prompt.user}]
        answer: Answer[T] = Answer(None)
        for attempt in range(1 + self.max_reasks):
            key = exchange_key(self.backend.identity, prompt.system, messages, context_digest)
            entry = self.cache.get(key)
            from_cache = entry is not None
            if entry is None:
                try:
                    reply = self.backend.complete(prompt.system, messages, context)
                except LMError as exc:
                    raise LMError(f"{exc} [query {prompt.query}, prompt hash {key[:16]}]") from None
                self.backend_calls += 1
            else:
                reply = entry.reply
            try:
                if reply.stop_reason == "max_tokens":
                    raise ParseError("the answer was cut off at the token limit; answer briefly")
                value = parse(reply.text)
                error = None
            except ParseError as exc:
                value, error = None, str(exc)
            if not from_cache:
                self.cache.put(
                    key,
                    Entry(reply, ANSWER if error is None else UNPARSEABLE),
                    identity=self.backend.identity,
                    system=prompt.system,
                    messages=messages,
                )
            answer.exchanges.append(
                Exchange(
                    attempt,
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
            if error is None:
                answer.value = value
                return answer
            messages = [
                *messages,
                {"role": "assistant", "content": reply.text},
                {"role": "user", "content": REASK.format(error=error)},
            ]
            answer.error = error
        return answer
