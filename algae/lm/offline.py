"""The embedded offline backend: the domain's candidates ranked by evidence and a language prior.

It answers the same queries as Claude, in the same text format, so its answers go through the
same parser, static checks and sandbox. For `propose` it scores every candidate of the scene's
vocabulary (algae/features/candidates.py: every kind over every object type, parameters
fitted) by

    log posterior = held-out evidence + log language prior,

where the evidence is how much adding the candidate raises the demonstrations' leave-one-out
predictive MaxEnt log-likelihood over the scene's trajectory set, and the prior is uniform by
default or, opt-in, a small local language model's length-normalized log-likelihood of the
candidate's description after the task and the contrast between demonstration and current
plan stated in words. The answer names the most probable candidate, as the prompt asks: the
loop asks only after validation found the reward wanting, so "nothing is missing" is not an
answer. It declines only where no candidate predicts a held-out demonstration better than the
current reward (best evidence <= 0), since naming one would be naming noise. The reported
confidence is the candidate's posterior beside the hypothesis that nothing is missing
(evidence 0, half the prior mass), so a weakly supported answer says so.
For `synthesize` it writes the vocabulary's code for the named feature.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from scipy.special import log_softmax, logsumexp, softmax

from algae.domains import domain_for
from algae.domains.base import Scene
from algae.errors import AlgaeError
from algae.features.candidates import (
    Baseline,
    Training,
    candidate_code,
    families,
    known_matrices,
    rank_by_evidence,
    scene_only_candidates,
)
from algae.features.spec import CODE, FeatureSpec, parse_name
from algae.lm.cache import Reply

#: Bumped when the answers change in a way the sources do not show.
CANDIDATES_VERSION = 2


#: What the offline answers are computed from, relative to the package: the candidates and
#: their evidence (features, IRL), the domains (trajectory sets, feature values, words), the
#: sandbox that runs the answered code, and the prior. tests/lm/test_offline.py checks that
#: every module an answer loads is here.
ANSWER_SOURCES = (
    "__init__.py",
    "errors.py",
    "irl.py",
    "sandbox.py",
    "_sandbox_child.py",
    "text.py",
    "domains",
    "features",
    "lm/__init__.py",
    "lm/cache.py",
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


def _source_digest() -> str:
    """A hash of the code that makes the offline answers, so that a cached answer is never
    replayed for code that would now answer differently."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for path in answer_source_files():
        h.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes())
    return h.hexdigest()[:16]


#: The language prior scores only the candidates whose evidence is within this many nats of
#: the best (at most SHORTLIST of them): a prior that moves a per-token log-probability by a
#: nat or two can only reorder near-ties, and each scored candidate costs ~0.4 s on one core.
EVIDENCE_WINDOW = 5.0
SHORTLIST = 4


class Prior(Protocol):
    identity: dict[str, Any]

    def log_scores(self, context: str, candidates: list[str]) -> np.ndarray:
        """Length-normalized log-likelihood of each candidate after the context."""
        ...


class UniformPrior:
    @property
    def identity(self) -> dict[str, Any]:
        return {"prior": "none"}

    def log_scores(self, context: str, candidates: list[str]) -> np.ndarray:
        return np.zeros(len(candidates))


def _digest(*parts: Any) -> str:
    h = hashlib.sha256()
    for part in parts:
        data = part.tobytes() if isinstance(part, np.ndarray) else str(part).encode()
        h.update(len(data).to_bytes(8, "little") + data)
    return h.hexdigest()


@dataclass(frozen=True)
class ProposeContext:
    """What the offline backend looks at for `propose`: all learner-visible, no true reward."""

    scene: Scene
    demos: np.ndarray
    contrast_demo: int
    best: np.ndarray
    known: tuple[FeatureSpec, ...]
    l2: float
    #: demonstrations given in other scenes (a user asked where the evidence tied): they count
    #: in the evidence; the contrast stays the training scene's
    more: tuple[tuple[Scene, np.ndarray], ...] = ()

    def digest(self) -> str:
        known = [s.to_json() for s in self.known]
        more = [part for scene, demos in self.more for part in (scene.to_json(), demos)]
        return _digest(
            "propose",
            self.scene.to_json(),
            self.demos,
            self.contrast_demo,
            self.best,
            known,
            self.l2,
            *more,
        )

    @property
    def training(self) -> Training:
        return Training.of([(self.scene, self.demos), *self.more])


@dataclass(frozen=True)
class SynthesizeContext:
    scene: Scene
    name: str
    description: str

    def digest(self) -> str:
        return _digest("synthesize", self.scene.to_json(), self.name, self.description)


@dataclass(frozen=True)
class SceneOnlyContext:
    """For the prompting-only baselines (LM-Feature, LM-Reward): task and scene, no trajectories."""

    scene: Scene
    with_weights: bool

    def digest(self) -> str:
        return _digest("scene-only", self.scene.to_json(), self.with_weights)


@dataclass(frozen=True)
class Ranked:
    spec: FeatureSpec
    description: str
    evidence: float  # held-out: leave-one-demonstration-out log-likelihood gained (nats)
    prior: float
    posterior: float
    in_sample: float = 0.0  # the log-likelihood gained fitting on every demonstration


def contrast_in_words(scene: Scene, demo: np.ndarray, best: np.ndarray) -> str:
    """How the demonstration and the plan differ, in plain words, for a language prior.

    Every parameter-free kind of the scene's vocabulary over every object type (or axis), as
    its mean along each path; the three largest differences, measured in standard deviations
    of that mean over the scene's trajectory set, come first, since a small model can only
    use a contrast it is told.
    """
    domain = domain_for(scene.kind)
    states = domain.trajectory_set(scene).states
    said = []
    for family in families(scene):
        if family.parametric:
            continue
        spec = family.spec()
        spread = float(domain.state_features(scene, states, spec).mean(axis=-1).std())
        demo_mean, plan_mean = (
            float(domain.state_features(scene, path, spec).mean()) for path in (demo, best)
        )
        if spread > 1e-12:
            said.append(
                (
                    abs(demo_mean - plan_mean) / spread,
                    f"{domain.describe(spec)}: {demo_mean:.2f} on average along the person's "
                    f"path, {plan_mean:.2f} along the robot's plan",
                )
            )
    said = [(size, text) for size, text in said if size >= 0.25]
    if not said:
        return "The person's path and the robot's plan relate alike to every object."
    said.sort(key=lambda item: -item[0])
    return "Compared with the robot's plan: " + "; ".join(t for _, t in said[:3]) + "."


def _relation(spec: FeatureSpec) -> tuple[str, str]:
    """(kind, object) of a known feature; a synthesized one by its name where that reads as a
    vocabulary feature (the offline answers are named so)."""
    if spec.kind == CODE and spec.label:
        try:
            named = parse_name(spec.label, "known feature")
        except AlgaeError:
            return (CODE, spec.label)
        return (named.kind, named.object)
    return (spec.kind, spec.object)


def rank_candidates(context: ProposeContext, prior: Prior) -> list[Ranked]:
    """Every new candidate, its parameter fitted, with its held-out evidence, prior and
    posterior, best first. A family already in the reward (same kind and object, whatever
    its parameter) is not proposed again."""
    scene = context.scene
    domain = domain_for(scene.kind)
    training = context.training
    base = Baseline.of(known_matrices(training, context.known), context.l2)
    skip = [_relation(s) for s in context.known]
    found = rank_by_evidence(training, base, skip)
    if not found:
        return []
    rows = [(e, domain.describe(e.spec)) for e in found]
    words = contrast_in_words(scene, context.demos[context.contrast_demo], context.best)
    prompt = f"Task: {scene.task}\n{words}\nThe feature that explains what the person cared about:"
    evidence = np.array([e.held_out for e in found])
    order = np.argsort(-evidence, kind="stable")
    shortlist = [i for i in order[:SHORTLIST] if evidence[i] >= evidence.max() - EVIDENCE_WINDOW]
    scored = prior.log_scores(prompt, [rows[i][1] for i in shortlist])
    prior_scores = np.full(len(rows), scored.min())
    prior_scores[shortlist] = scored
    log_prior = log_softmax(prior_scores)
    # "Nothing is missing" is one more hypothesis, with evidence 0 and half the prior mass:
    # each candidate's posterior is exp(evidence + log prior) / (1 + Σ of them), so they sum
    # to the probability that some candidate is missing (the confidence the answer reports).
    scores = evidence + log_prior
    posterior = np.exp(scores - np.logaddexp(0.0, logsumexp(scores)))
    ranked = [
        Ranked(e.spec, description, e.held_out, float(lp), float(p), e.in_sample)
        for (e, description), lp, p in zip(rows, log_prior, posterior, strict=True)
    ]
    order = sorted(range(len(ranked)), key=lambda i: (-ranked[i].posterior, i))
    return [ranked[i] for i in order]


def scene_only_features(context: SceneOnlyContext, prior: Prior) -> list[dict]:
    """The prompting-only answer: the candidates the prior finds likelier than average.

    With no demonstration to contrast, the only evidence is the language prior over the
    candidates given the task and the object types; the answer keeps every candidate whose
    prior probability exceeds 1/n. For LM-Reward each also gets a unit weight whose sign the
    prior picks by comparing "keep this high" with "keep this low" (a model this small cannot
    give magnitudes; both phrasings are scored for all chosen candidates at once), and the
    task's own feature, distance to the goal, weight -1.
    """
    scene = context.scene
    domain = domain_for(scene.kind)
    options = scene_only_candidates(scene)
    descriptions = [domain.describe(c) for c in options]
    types = ", ".join(scene.object_types())
    prompt = f"Task: {scene.task}\nObjects: {types}.\nA feature the person may care about:"
    probabilities = softmax(prior.log_scores(prompt, descriptions))
    chosen = [i for i, p in enumerate(probabilities) if p > 1.0 / len(options) + 1e-12]
    if not chosen:  # a uniform prior likes everything equally: keep them all
        chosen = list(range(len(options)))
    picked = [descriptions[i] for i in chosen]
    if context.with_weights:
        task = f"Task: {scene.task}\nObjects: {types}.\n"
        high = prior.log_scores(task + "The person wants the robot to keep this high:", picked)
        low = prior.log_scores(task + "The person wants the robot to keep this low:", picked)
    out = []
    for j, i in enumerate(chosen):
        entry = {"name": options[i].name, "description": descriptions[i]}
        if context.with_weights:
            entry["weight"] = 1.0 if float(high[j]) >= float(low[j]) else -1.0
        out.append(entry)
    if context.with_weights:
        goal = FeatureSpec("distance", "goal")
        out.insert(0, {"name": goal.name, "description": domain.describe(goal), "weight": -1.0})
    return out


#: How many of the ranked candidates a proposal's basis lists (the answer and its runners-up).
BASIS_SIZE = 6


def proposal_basis(context: ProposeContext, ranked: list[Ranked]) -> dict[str, Any]:
    """Why the answer is this feature: the contrast the prior was told and the best-ranked
    candidates with their evidence (nats of demonstration log-likelihood gained), log prior
    and posterior, rounded so that the records' bytes are stable."""
    words = contrast_in_words(context.scene, context.demos[context.contrast_demo], context.best)
    return {
        "contrast": words,
        # the chosen candidate's held-out evidence over the best other one's (nats)
        "margin": (
            round(ranked[0].evidence - max(r.evidence for r in ranked[1:]), 4)
            if len(ranked) > 1
            else None
        ),
        "ranked": [
            {
                "name": r.spec.name,
                "evidence": round(r.evidence, 4),
                "in_sample": round(r.in_sample, 4),
                "log_prior": round(r.prior, 4),
                "posterior": round(r.posterior, 4),
            }
            for r in ranked[:BASIS_SIZE]
        ],
    }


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
