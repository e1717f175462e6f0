"""Build the backend and session that params.yaml's `lm` section asks for."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from algae.errors import AlgaeError
from algae.features.ranking import UniformPrior
from algae.lm.backends import (
    AnthropicBackend,
    Backend,
    OpenAIBackend,
    ReplayBackend,
    Snapshot,
)
from algae.lm.cache import ResponseCache
from algae.lm.offline import OfflineBackend
from algae.lm.session import Session
from algae.params import flag, number, whole_number

BACKENDS = ("offline", "anthropic", "openai", "replay")
NETWORK_BACKENDS = ("anthropic", "openai")
PRIORS = ("smollm2", "none")


def _need(section: dict[str, Any], key: str, where: str) -> Any:
    if not isinstance(section, dict) or key not in section:
        raise AlgaeError(f"params: missing field '{where}.{key}'")
    return section[key]


def make_backend(
    lm: dict[str, Any], name: str | None = None, stage: str = "", replaying: bool = False
) -> Backend:
    """The backend params name; `replaying` builds a live one for its identity alone, its
    model snapshot taken from what the live run recorded (no server is asked)."""
    name = name or _need(lm, "backend", "lm")
    if name == "offline":
        prior = _need(_need(lm, "offline", "lm"), "prior", "lm.offline")
        if prior not in PRIORS:
            raise AlgaeError(f"params: lm.offline.prior is '{prior}', expected one of {PRIORS}")
        if prior == "none":
            return OfflineBackend(UniformPrior())
        from algae.lm.smollm import SmolLMPrior

        return OfflineBackend(SmolLMPrior())
    if name in NETWORK_BACKENDS:
        a = _need(lm, name, "lm")
        _need(a, "max_tokens", f"lm.{name}")
        where = f"params: lm.{name}"
        a = {"max_retries": 4, "timeout": 60.0, "structured": True, "prompt_caching": True, **a}
        settings: dict[str, Any] = dict(
            model=str(_need(a, "model", f"lm.{name}")),
            max_tokens=whole_number(a, "max_tokens", where, at_least=1),
            temperature=None
            if a.get("temperature") is None
            else number(a, "temperature", where, at_least=0, at_most=2 if name == "openai" else 1),
            max_retries=whole_number(a, "max_retries", where),
            timeout=number(a, "timeout", where, at_least=0.1),
            base_url=a.get("base_url"),
            structured=flag(a, "structured", where),
        )
        live: AnthropicBackend | OpenAIBackend = (
            AnthropicBackend(
                **settings,
                prompt_caching=flag(a, "prompt_caching", where),
            )
            if name == "anthropic"
            else OpenAIBackend(**settings, api_key_env=str(a.get("api_key_env", "OPENAI_API_KEY")))
        )
        folder = cache_folder(lm, name)
        live.snapshot = (
            Snapshot.as_recorded(folder, live.resolved_base_url, live.model)
            if replaying
            else Snapshot(folder)
        )
        return live
    if name == "replay":
        replayed = _need(lm, "replay_of", "lm")
        if replayed == "replay" or replayed not in BACKENDS:
            raise AlgaeError(
                f"params: lm.replay_of is '{replayed}', expected offline, anthropic or openai"
            )
        return ReplayBackend(make_backend(lm, replayed, replaying=True).identity, stage=stage)
    raise AlgaeError(f"params: lm.backend is '{name}', expected one of {BACKENDS}")


def max_reasks(lm: dict[str, Any]) -> int:
    """How often a question may be asked again after an unusable answer (lm.max_reasks)."""
    return whole_number({"max_reasks": 2, **lm}, "max_reasks", "params: lm")


def make_session(lm: dict[str, Any], stage: str) -> Session:
    reasks = max_reasks(lm)
    name = _need(lm, "backend", "lm")
    folder = cache_folder(lm, _need(lm, "replay_of", "lm") if name == "replay" else name)
    # the offline backend computes (one core does it fastest) and a replay only reads files:
    # only a model behind a network waits, so only it asks several questions at once
    concurrency = whole_number({"concurrency": 1, **lm}, "concurrency", "params: lm", at_least=1)
    return Session(
        make_backend(lm, stage=stage),
        ResponseCache(folder),
        max_reasks=reasks,
        concurrency=concurrency if name in NETWORK_BACKENDS else 1,
    )


def cache_folder(lm: dict[str, Any], backend: str) -> Path:
    """The backend's own folder under lm.cache (a replay reads the one of the backend it
    replays). A model's answers are worth sharing and the offline backend's are not (it
    recomputes them, and they are large), so each can be committed, or ignored, on its own."""
    root = _need(lm, "cache", "lm")
    if not isinstance(root, str) or not root:
        raise AlgaeError(f"params: field 'lm.cache' should be a folder path, got {root!r}")
    return Path(root) / str(backend)
