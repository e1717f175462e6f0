"""Language-model backends behind one small interface: Claude, replay-only, and offline."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any, Protocol

from algae.errors import AlgaeError
from algae.lm.cache import Reply


class LMError(AlgaeError):
    """The backend could not answer (no key, network, server error, cache miss in replay)."""


class Backend(Protocol):
    """identity says what determines an answer, and is part of every cache key."""

    identity: dict[str, Any]

    def complete(self, system: str, messages: list[dict[str, str]], context: Any) -> Reply: ...


#: Where the anthropic SDK sends requests when nothing else is set.
DEFAULT_ANTHROPIC_URL = "https://api.anthropic.com"


@dataclass
class AnthropicBackend:
    """Claude through the official SDK; the SDK retries 429, 529 and connection errors.

    Since anthropic 1.0 the SDK has no `temperature` argument; where one is set it travels in
    the request body, which models that still take sampling settings accept.
    """

    model: str
    max_tokens: int
    temperature: float | None = None
    max_retries: int = 4
    timeout: float = 60.0
    base_url: str | None = None
    api_key: str | None = None
    _client: Any = field(default=None, repr=False)

    @property
    def identity(self) -> dict[str, Any]:
        """What an answer depends on, the server included: a cache filled through a proxy
        or a local stand-in must not be replayed as the API's answers."""
        return {
            "backend": "anthropic",
            "model": self.model,
            "max_tokens": self.max_tokens,
            "temperature": self.temperature,
            "base_url": self.resolved_base_url,
        }

    @property
    def resolved_base_url(self) -> str:
        """The server the SDK talks to: params' base_url, else ANTHROPIC_BASE_URL, else the
        API's own address (the SDK's default)."""
        return (
            self.base_url or os.environ.get("ANTHROPIC_BASE_URL") or DEFAULT_ANTHROPIC_URL
        ).rstrip("/")

    def client(self):
        if self._client is None:
            import anthropic

            key = self.api_key or os.environ.get("ANTHROPIC_API_KEY")
            if not key:
                raise LMError(
                    "lm.backend is 'anthropic' but ANTHROPIC_API_KEY is not set: export your "
                    "key, or set lm.backend to 'offline' (no key needed) or 'replay' (answers "
                    "from the cache only) in params.yaml"
                )
            self._client = anthropic.Anthropic(
                api_key=key,
                base_url=self.resolved_base_url,
                max_retries=self.max_retries,
                timeout=self.timeout,
            )
        return self._client

    def complete(self, system: str, messages: list[dict[str, str]], context: Any) -> Reply:
        import anthropic

        extra = {} if self.temperature is None else {"temperature": self.temperature}
        try:
            response = self.client().messages.create(
                model=self.model,
                max_tokens=self.max_tokens,
                system=system,
                messages=messages,
                extra_body=extra or None,
            )
        except anthropic.APITimeoutError:
            raise LMError(
                f"anthropic: no answer within {self.timeout:g} s after {self.max_retries} retries"
            ) from None
        except anthropic.APIStatusError as exc:
            raise LMError(
                f"anthropic: HTTP {exc.status_code} after retries: {exc.message}"
            ) from None
        except anthropic.APIConnectionError as exc:
            raise LMError(f"anthropic: cannot reach the API ({exc})") from None
        except (anthropic.APIResponseValidationError, ValueError) as exc:
            raise LMError(f"anthropic: the server's answer was malformed ({exc})") from None
        try:
            text = "".join(b.text for b in response.content if getattr(b, "type", "") == "text")
            usage = {
                "input_tokens": int(response.usage.input_tokens),
                "output_tokens": int(response.usage.output_tokens),
            }
            stop = str(response.stop_reason)
        except (AttributeError, TypeError, ValueError) as exc:
            raise LMError(f"anthropic: the server's answer was malformed ({exc})") from None
        return Reply(text=text, stop_reason=stop, usage=usage)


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
