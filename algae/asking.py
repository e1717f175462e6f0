"""Asking the user for one more demonstration where the evidence cannot decide.

The paper leaves human-in-the-loop validation to future work; this is one step of it. Before the
loop starts, the learner ranks the candidate features by held-out evidence (the same ranking the
offline proposer makes at iteration 0). Where the best candidate's lead over the best candidate
of another family (another kind, or the same kind about another object) is below a margin, or
below a few standard errors of that lead over the held-out demonstrations (a lead that one
demonstration makes and the others do not share is no lead), the training scene cannot tell them
apart, and the learner asks for one demonstration in the scene that would tell most: of scenes
the domain draws from what the learner sees (the training scene's objects, new start and goal),
the one where the contenders' rewards predict the most different demonstrations (the mutual
information between which contender is right and the demonstrated trajectory, under each one's
MaxEnt distribution). Nothing here reads the hidden reward; the simulated user's answer
(`algae.user.oracle.answer_query`) does, behind the same barrier as collect-demos.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from algae.domains import domain_for
from algae.domains.base import Scene
from algae.errors import AlgaeError
from algae.features.candidates import (
    Baseline,
    Evidence,
    Training,
    known_matrices,
    rank_by_evidence,
)
from algae.features.spec import FeatureSpec
from algae.features.values import feature_matrix
from algae.irl import fit_maxent_scenes, softmax


@dataclass(frozen=True)
class Tie:
    """The best candidate, its rival (the best of another family), and every family's best
    candidate whose lead the best does not hold decisively, the contenders a demonstration
    should tell apart."""

    best: Evidence
    rival: Evidence
    contenders: tuple[Evidence, ...]
    #: the standard error of the best's lead over the rival (nats)
    standard_error: float = 0.0

    @property
    def margin(self) -> float:
        return self.best.held_out - self.rival.held_out


def lead_standard_error(best: Evidence, other: Evidence) -> float:
    """The standard error of best's held-out lead over other, from their per-demonstration
    differences: sqrt(n) times their standard deviation, as for a difference of
    leave-one-out predictive log-likelihoods (Vehtari, Gelman and Gabry 2017). With as few
    demonstrations as a scene has it is a rough measure, but it tells a lead that every
    demonstration shares from one that a single demonstration makes; 0 with fewer than two."""
    if len(best.fold_gains) < 2 or len(best.fold_gains) != len(other.fold_gains):
        return 0.0
    differences = np.subtract(best.fold_gains, other.fold_gains)
    return float(np.sqrt(len(differences)) * differences.std(ddof=1))


def find_tie(
    training: Training,
    known: Sequence[FeatureSpec],
    l2: float,
    margin: float,
    standard_errors: float = 0.0,
) -> Tie | None:
    """The tie to ask about, or None: where no candidate gains held-out evidence (nothing seems
    missing), or the best leads the runner-up (the best of another family) decisively: by
    `margin` nats or more and by `standard_errors` standard errors of the lead or more. Only
    the runner-up decides whether to ask: a family further behind whose lead has a large error
    (one demonstration against it, the others indifferent) is no reason to ask where the
    runner-up is plainly beaten. Once asking, the contenders are every family's best whose
    lead the best does not hold decisively."""
    base = Baseline.of(known_matrices(training, known), l2)
    ranked = rank_by_evidence(training, base, [(s.kind, s.object) for s in known])
    if not ranked or ranked[0].held_out <= 0:
        return None
    per_family: dict[tuple[str, str], Evidence] = {}
    for evidence in ranked:  # best first: each family's first is its best
        per_family.setdefault((evidence.spec.kind, evidence.spec.object), evidence)
    best, *others = per_family.values()

    def undecided(other: Evidence) -> bool:
        lead = best.held_out - other.held_out
        return lead < margin or lead < standard_errors * lead_standard_error(best, other)

    if not others or not undecided(others[0]):
        return None
    close = (best, *(e for e in others if undecided(e)))
    return Tie(best, others[0], close, lead_standard_error(best, others[0]))


@dataclass(frozen=True)
class QueryScene:
    scene: Scene
    #: the mutual information (nats) between which contender is right and the demonstration
    information: float
    #: per contender, the most likely trajectory of the scene's set under its reward
    plans: tuple[int, ...] = ()


def choose_query_scene(
    training: Training,
    known: Sequence[FeatureSpec],
    tie: Tie,
    l2: float,
    rng: np.random.Generator,
    draws: int,
    scene_id: str = "query-0",
    min_information: float = 0.0,
) -> QueryScene | None:
    """Of `draws` scenes the domain offers (new start and goal, the objects in place), the one
    where a demonstration would tell most about which contender is right: each contender's
    reward, fitted to the demonstrations so far, gives a MaxEnt distribution over the scene's
    trajectories, and the scene of highest mutual information between the contender (weighted
    by its held-out evidence) and the demonstrated trajectory wins. None where no scene tells
    them apart by more than `min_information` nats: the answer is one demonstration, drawn
    with the user's noise, and it also enters the IRL fit, so a query that can hardly tell the
    contenders apart can move the fit without settling the tie."""
    train = training.primary
    domain = domain_for(train.kind)
    evidence = np.array([c.held_out for c in tie.contenders])
    belief = softmax(evidence)
    rewards = []
    for contender in tie.contenders:
        specs = [*known, contender.spec]
        rewards.append((specs, fit_maxent_scenes(known_matrices(training, specs), l2).weights))
    chosen: QueryScene | None = None
    for _ in range(draws):
        try:
            scene = domain.query_scene(train, rng, scene_id)
            states = domain.trajectory_set(scene).states
        except AlgaeError:
            continue  # e.g. poses whose paths hardly ever clear the table: draw again
        predictions = np.array(
            [softmax(feature_matrix(domain, scene, states, specs) @ w) for specs, w in rewards]
        )
        information = _entropy(belief @ predictions) - float(
            belief @ [_entropy(p) for p in predictions]
        )
        if information > max(min_information, 1e-9) and (
            chosen is None or information > chosen.information
        ):
            plans = tuple(int(np.argmax(p)) for p in predictions)
            chosen = QueryScene(scene, information, plans)
    return chosen


def _entropy(p: np.ndarray) -> float:
    p = p[p > 0]
    return float(-(p * np.log(p)).sum())
