"""Build the backend and session that params.yaml's `lm` section asks for."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from algae.errors import AlgaeError
from algae.lm.backends import AnthropicBackend, Backend, ReplayBackend
from algae.lm.cache import ResponseCache
from algae.lm.offline import OfflineBackend, UniformPrior
from algae.lm.session import Session

BACKENDS = ("offline", "anthropic", "replay")
PRIORS = ("smollm2", "none")


def _need(section: dict[str, Any], key: str, where: str) -> Any:
    if not isinstance(section, dict) or key not in section:
        raise AlgaeError(f"params: missing field '{where}.{key}'")
    return section[key]


def make_backend(lm: dict[str, Any], name: str | None = None, stage: str = "") -> Backend:
    name = name or _need(lm, "backend", "lm")
    if name == "offline":
        prior = _need(_need(lm, "offline", "lm"), "prior", "lm.offline")
        if prior not in PRIORS:
            raise AlgaeError(f"params: lm.offline.prior is '{prior}', expected one of {PRIORS}")
        if prior == "none":
            return OfflineBackend(UniformPrior())
        from algae.lm.smollm import SmolLMPrior

        return OfflineBackend(SmolLMPrior())
    if name == "anthropic":
        a = _need(lm, "anthropic", "lm")
        return AnthropicBackend(
            model=str(_need(a, "model", "lm.anthropic")),
            max_tokens=int(_need(a, "max_tokens", "lm.anthropic")),
            temperature=None if a.get("temperature") is None else float(a["temperature"]),
            max_retries=int(a.get("max_retries", 4)),
            timeout=float(a.get("timeout", 60.0)),
            base_url=a.get("base_url"),
        )
    if name == "replay":
        replayed = _need(lm, "replay_of", "lm")
        if replayed == "replay" or replayed not in BACKENDS:
            raise AlgaeError(f"params: lm.replay_of is '{replayed}', expected offline or anthropic")
        return ReplayBackend(make_backend(lm, replayed).identity, stage=stage)
    raise AlgaeError(f"params: lm.backend is '{name}', expected one of {BACKENDS}")


def make_session(lm: dict[str, Any], stage: str) -> Session:
    cache = ResponseCache(Path(_need(lm, "cache", "lm")))
    return Session(make_backend(lm, stage=stage), cache, max_reasks=int(lm.get("max_reasks", 2)))
