"""The offline proposer's ranking: every candidate of the scene's vocabulary (every kind over
every object type, its parameter fitted; algae/features/candidates.py) scored by

    log posterior = held-out evidence + log language prior,

where the evidence is how much adding the candidate raises the demonstrations' leave-one-out
predictive MaxEnt log-likelihood over the scene's trajectory set, and the prior is uniform by
default or, opt-in, a small local language model's length-normalized log-likelihood of the
candidate's description after the task and the contrast between demonstration and current
plan stated in words (the words come from each domain's feature kinds). The offline backend
(algae/lm/offline.py) turns the ranking into an answer.

The prompting-only baselines' answers (`scene_only_features`) come from the prior alone, or,
where the prior cannot choose, from ZERO_SHOT_REWARD_RULE."""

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
    known_rejected,
    rank_by_evidence,
    scene_only_candidates,
    typical_parameter,
)
from algae.features.spec import CODE, GOAL_DISTANCE, FeatureSpec, parse_name
from algae.features.vocabulary import AXES, AXIS, FeatureKind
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
    #: held-out: leave-one-demonstration-out log-likelihood gained, and the verdict's (nats)
    evidence: float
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
    known = known_matrices(training, context.known)
    base = Baseline.of(known, context.l2, known_rejected(training, context.known, known[0][0]))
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


#: LM-Reward's answer under the offline backend when its prior cannot tell the candidates
#: apart (the default, uniform one): the zero-shot reward a generic model would write from the
#: task and the scene's object names alone; LM-Feature's answer is its features without the
#: weights. `zero_shot_reward` is its one implementation; the README quotes it.
ZERO_SHOT_REWARD_RULE = (
    "Reach the goal: weight -1 on the distance to the goal. Keep away from the objects in "
    "the scene: from their names alone nothing tells which could be harmed or spilled on, so "
    "every object type in the scene is treated alike, with weight -1 on how close the robot "
    "comes to it within a radius (shared among the domain's closeness kinds), the radius the "
    "median of the distances to it over the scene's trajectory set. Keep the carried object "
    "upright: weight -1 on the tilt of the axis of the robot's frame that points most upward "
    "at the start pose (shared among the domain's per-axis kinds). Each weight is divided by "
    "its feature's span (largest minus smallest trajectory value) over the scene's trajectory "
    "set, so that each of these wishes can move the reward across the set as much as any "
    "other, whatever its feature's units."
)

#: Every domain's vocabulary makes a kind with a radius closeness within it,
#: max(0, r - distance): keeping away from an object is keeping that low.
CLOSENESS_PARAMETER = "radius"
#: The task's own points, which are no object to keep away from.
TASK_POINTS = ("goal", "start")


def _span(scene: Scene, states: np.ndarray, spec: FeatureSpec) -> float:
    """How much the feature's trajectory value (its sum over the states) varies over the set;
    0 for a feature (nearly) constant there, which the checks would refuse."""
    totals = domain_for(scene.kind).state_features(scene, states, spec).sum(axis=-1)
    spread = float(np.ptp(totals))
    return spread if spread > 1e-9 * max(1.0, float(np.abs(totals).max())) else 0.0


def _upright_axis(scene: Scene, states: np.ndarray, kind: FeatureKind) -> str:
    """The axis of the robot's frame that a per-axis kind scores lowest (points most upward,
    for a tilt) at the start pose, the first state of the scene's trajectories: what the
    carried object's "up" is, read from how the scene holds it, never named per scene."""
    domain = domain_for(scene.kind)
    at_start = [
        float(domain.state_features(scene, states[:, :1], FeatureSpec(kind.name, a)).mean())
        for a in AXES
    ]
    return AXES[int(np.argmin(at_start))]


def _weighted(
    scene: Scene, states: np.ndarray, wish: list[FeatureSpec], sign: float
) -> list[dict[str, Any]]:
    """One wish of a reward (reach the goal, keep away from one object, keep upright) as its
    features with one unit of weight shared among them, each divided by its span over the set
    so that features of any scale count alike; a feature constant over the set is left out."""
    domain = domain_for(scene.kind)
    live = [(spec, span) for spec in wish if (span := _span(scene, states, spec)) > 0]
    return [
        {
            "name": spec.name,
            "description": domain.describe(spec),
            "weight": float(f"{sign / (len(live) * span):.4g}"),
        }
        for spec, span in live
    ]


def zero_shot_reward(scene: Scene) -> list[dict]:
    """ZERO_SHOT_REWARD_RULE for the scene: every feature with its weight, as LM-Reward's
    answer. It reads only what the scene states (its object types, the trajectory set, the
    start pose) and each domain's vocabulary (which kinds are closeness, which per axis), so
    that it holds for a scene or a domain it was never tried on."""
    domain = domain_for(scene.kind)
    states = domain.trajectory_set(scene).states
    closeness: dict[str, list[FeatureSpec]] = {}
    for family in families(scene):
        if family.kind.parameter == CLOSENESS_PARAMETER and family.object not in TASK_POINTS:
            r = typical_parameter(scene, states, family)
            if r > 0:
                closeness.setdefault(family.object, []).append(family.spec(r))
    upright = [
        FeatureSpec(kind.name, _upright_axis(scene, states, kind))
        for kind in domain.kinds.values()
        if kind.takes == AXIS
    ]
    wishes = [[GOAL_DISTANCE], *closeness.values(), *([upright] if upright else [])]
    return [entry for wish in wishes for entry in _weighted(scene, states, wish, -1.0)]


def zero_shot_features(scene: Scene) -> list[dict]:
    """LM-Feature's answer where the prior cannot choose: the features of
    ZERO_SHOT_REWARD_RULE without their weights and without the task's own distance to the
    goal (an initial feature already). A model asked for the features that matter from the
    task alone names what it would have weighted, neither every feature its vocabulary can
    spell nor a different list; the baseline then fits each radius to the demonstrations and
    the weights by IRL."""
    return [
        {"name": entry["name"], "description": entry["description"]}
        for entry in zero_shot_reward(scene)
        if entry["name"] != GOAL_DISTANCE.name
    ]


def scene_only_features(context: SceneOnlyContext, prior: Prior) -> list[dict]:
    """The prompting-only answer, from the task and the object types alone.

    With no demonstration to contrast, the only evidence is the language prior over the
    candidates (scene_only_candidates: one per family, a parameter at its typical value).
    A prior that cannot tell the candidates apart (the uniform one) cannot choose among them
    nor pick a sign (it ties "keep this high" with "keep this low"), so the answer is the
    zero-shot rule a generic model follows (ZERO_SHOT_REWARD_RULE): its features for
    LM-Feature (zero_shot_features), its features and weights for LM-Reward. Where the prior
    can choose, LM-Feature's answer keeps every candidate whose prior probability exceeds
    1/n; the baseline then fits their parameters to the demonstrations (algae/baselines.py).

    For LM-Reward, a prior that can (SmolLM2) keeps
    the candidates it finds likelier than average, each with the sign it prefers between
    "keep this high" and "keep this low" (both phrasings scored for all of them at once),
    beside distance to the goal with a negative sign; a model that small gives no magnitudes,
    so each weight is that sign divided by the feature's span over the set, as in the rule
    (a unit weight on raw trajectory sums would let the feature of largest range decide).
    """
    scene = context.scene
    domain = domain_for(scene.kind)
    options = scene_only_candidates(scene)
    descriptions = [domain.describe(c) for c in options]
    types = ", ".join(scene.object_types())
    prompt = f"Task: {scene.task}\nObjects: {types}.\nA feature the person may care about:"
    scores = prior.log_scores(prompt, descriptions)
    uninformed = len(options) == 0 or float(np.ptp(scores)) == 0.0
    if uninformed:
        return zero_shot_reward(scene) if context.with_weights else zero_shot_features(scene)
    probabilities = softmax(scores)
    chosen = [i for i, p in enumerate(probabilities) if p > 1.0 / len(options) + 1e-12]
    if not chosen:  # scores apart by less than the tolerance: as good as equal, keep them all
        chosen = list(range(len(options)))
    if not context.with_weights:
        return [{"name": options[i].name, "description": descriptions[i]} for i in chosen]
    picked = [descriptions[i] for i in chosen]
    task = f"Task: {scene.task}\nObjects: {types}.\n"
    high = prior.log_scores(task + "The person wants the robot to keep this high:", picked)
    low = prior.log_scores(task + "The person wants the robot to keep this low:", picked)
    states = domain.trajectory_set(scene).states
    out = _weighted(scene, states, [GOAL_DISTANCE], -1.0)
    for j, i in enumerate(chosen):
        sign = 1.0 if float(high[j]) >= float(low[j]) else -1.0
        out += _weighted(scene, states, [options[i]], sign)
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
