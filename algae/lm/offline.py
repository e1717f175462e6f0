"""The embedded offline backend: the domain's candidates ranked by evidence and a language prior.

It answers the same queries as Claude, in the same text format, so its answers go through the
same parser, static checks and sandbox. For `propose` it ranks every candidate of the scene's
vocabulary by held-out evidence and a language prior (algae/features/ranking.py), from the
learner-visible inputs the query carries (algae/lm/contexts.py). The answer names the most
probable candidate, as the prompt asks: the
loop asks only after validation found the reward wanting, so "nothing is missing" is not an
answer. It declines only where no candidate predicts a held-out demonstration better than the
current reward (best evidence <= 0), since naming one would be naming noise. The reported
confidence is the candidate's posterior beside the hypothesis that nothing is missing
(evidence 0, half the prior mass), so a weakly supported answer says so.
For `synthesize` it writes the vocabulary's code for the named feature.
"""

from __future__ import annotations

import functools
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from algae.errors import AlgaeError
from algae.features.candidates import candidate_code
from algae.features.ranking import (
    EVIDENCE_WINDOW,
    SHORTLIST,
    Prior,
    proposal_basis,
    rank_candidates,
    scene_only_features,
)
from algae.features.spec import parse_name
from algae.lm.cache import Reply
from algae.lm.contexts import ProposeContext, SceneOnlyContext, SynthesizeContext

#: Bumped when the answers change in a way the sources do not show.
CANDIDATES_VERSION = 2


#: What the offline answers are computed from, relative to the package: the candidates and
#: their evidence (features, IRL), the domains (trajectory sets, feature values, words), the
#: sandbox that runs the answered code, the store their sets and counts are kept in, and the
#: prior. tests/lm/test_offline.py checks that every module an answer loads is here.
ANSWER_SOURCES = (
    "__init__.py",
    "errors.py",
    "irl.py",
    "sandbox.py",
    "_sandbox_child.py",
    "store.py",
    "text.py",
    "domains",
    "features",
    "lm/__init__.py",
    "lm/cache.py",
    "lm/contexts.py",
    "lm/offline.py",
    "lm/smollm.py",
)


def answer_source_files() -> list[Path]:
    """Every file named by ANSWER_SOURCES (folders whole), in a fixed order."""
    root = Path(__file__).resolve().parents[1]
    files: set[Path] = set()
    for name in ANSWER_SOURCES:
        path = root / name
        if path.is_dir():
            files |= {f for f in path.rglob("*") if f.is_file() and "__pycache__" not in f.parts}
        else:
            files.add(path)
    return sorted(files)


@functools.lru_cache(maxsize=1)
def _source_digest() -> str:
    """A hash of the code that makes the offline answers, so that a cached answer is never
    replayed for code that would now answer differently. Made once per process (the code
    does not change under a running stage): every exchange asks for the backend's identity,
    and reading and hashing the files each time took a tenth of a baselines stage."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for path in answer_source_files():
        h.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes())
    return h.hexdigest()[:16]


@dataclass
class OfflineBackend:
    prior: Prior
    #: answers by context digest: a re-ask after an unparseable answer (a decline) carries the
    #: same context, and the answer is a function of the context alone
    _replies: dict[str, Reply] = field(default_factory=dict, repr=False)

    @property
    def identity(self) -> dict[str, Any]:
        return {
            "backend": "offline",
            "candidates": CANDIDATES_VERSION,
            "source": _source_digest(),
            "shortlist": [SHORTLIST, EVIDENCE_WINDOW],
            **self.prior.identity,
        }

    def complete(self, system: str, messages: list[dict[str, str]], context: Any) -> Reply:
        key = context.digest() if hasattr(context, "digest") else None
        if key is not None and key in self._replies:
            return self._replies[key]
        reply = self._answer(context)
        if key is not None:
            self._replies[key] = reply
        return reply

    def _answer(self, context: Any) -> Reply:
        basis: dict[str, Any] = {}
        if isinstance(context, ProposeContext):
            ranked = rank_candidates(context, self.prior)
            basis = proposal_basis(context, ranked)
            if not ranked:
                text = "Every feature I can express is already in the reward."
            elif max(r.evidence for r in ranked) <= 0.0:
                text = (
                    "No feature I can express predicts the held-out demonstrations better than "
                    "the current reward does."
                )
            else:
                top = ranked[0]
                text = json.dumps(
                    {
                        "name": top.spec.name,
                        "description": top.description,
                        "confidence": round(top.posterior, 6),
                    }
                )
        elif isinstance(context, SynthesizeContext):
            text = self._code(context)
        elif isinstance(context, SceneOnlyContext):
            text = json.dumps({"features": scene_only_features(context, self.prior)})
        else:
            raise AlgaeError("offline backend: this query needs a propose or synthesize context")
        return Reply(
            text=text,
            stop_reason="end_turn",
            usage={"input_tokens": 0, "output_tokens": 0},
            basis=basis,
        )

    @staticmethod
    def _code(context: SynthesizeContext) -> str:
        try:
            spec = parse_name(context.name, "offline backend")
        except AlgaeError:
            return f"I can only write code for my vocabulary's features, not '{context.name}'."
        code = candidate_code(context.scene, spec, context.description.rstrip("."))
        if code is None:
            return f"I can only write code for my vocabulary's features, not '{context.name}'."
        return "```python\n" + code + "```"
