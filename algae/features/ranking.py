"""The offline proposer's ranking: every candidate of the scene's vocabulary (every kind over
every object type, its parameter fitted; algae/features/candidates.py) scored by

    log posterior = held-out evidence + log language prior,

where the evidence is how much adding the candidate raises the demonstrations' leave-one-out
predictive MaxEnt log-likelihood over the scene's trajectory set, and the prior is uniform by
default or, opt-in, a small local language model's length-normalized log-likelihood of the
candidate's description after the task and the contrast between demonstration and current
plan stated in words (the words come from each domain's feature kinds). The offline backend
(algae/lm/offline.py) turns the ranking into an answer."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from scipy.special import log_softmax, logsumexp, softmax

from algae.domains import domain_for
from algae.domains.base import Scene
from algae.errors import AlgaeError
from algae.features.candidates import (
    Baseline,
    families,
    known_matrices,
    rank_by_evidence,
    scene_only_candidates,
)
from algae.features.spec import CODE, FeatureSpec, parse_name
from algae.lm.contexts import ProposeContext, SceneOnlyContext

#: The language prior scores only the candidates whose evidence is within this many nats of
#: the best (at most SHORTLIST of them): a prior that moves a per-token log-probability by a
#: nat or two can only reorder near-ties, and each scored candidate costs ~0.4 s on one core.
EVIDENCE_WINDOW = 5.0
SHORTLIST = 4


class Prior(Protocol):
    @property
    def identity(self) -> dict[str, Any]: ...

    def log_scores(self, context: str, candidates: list[str]) -> np.ndarray:
        """Length-normalized log-likelihood of each candidate after the context."""
        ...


class UniformPrior:
    @property
    def identity(self) -> dict[str, Any]:
        return {"prior": "none"}

    def log_scores(self, context: str, candidates: list[str]) -> np.ndarray:
        return np.zeros(len(candidates))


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
    by_posterior = sorted(range(len(ranked)), key=lambda i: (-ranked[i].posterior, i))
    return [ranked[i] for i in by_posterior]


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
        entry: dict[str, Any] = {"name": options[i].name, "description": descriptions[i]}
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
