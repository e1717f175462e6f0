"""Asking the user for one more demonstration where the evidence cannot decide.

The paper leaves human-in-the-loop validation to future work; this is one step of it. Before the
loop starts, the learner ranks the candidate features by held-out evidence (the same ranking the
offline proposer makes at iteration 0). Where the best candidate's lead over the best candidate
of another family (another kind, or the same kind about another object) is below a margin, the
training scene cannot tell them apart, and the learner asks for one demonstration in a scene
where the two would plan most differently: the scene, drawn by the domain from what the learner
sees (the training scene's objects, new start and goal), where the plan that is best under each
candidate's reward scores worst under the other's. Nothing here reads the hidden reward; the
simulated user's answer (`answer_query`) does, behind the same barrier as collect-demos.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from algae.demos import sample_demonstrations
from algae.domains import domain_for
from algae.domains.base import Scene, feature_matrix
from algae.errors import AlgaeError
from algae.evaluate import normalized_reward
from algae.features.candidates import (
    Baseline,
    Evidence,
    Training,
    known_matrices,
    rank_by_evidence,
)
from algae.features.spec import FeatureSpec
from algae.irl import fit_maxent_scenes


@dataclass(frozen=True)
class Tie:
    """The best candidate, its rival of another family, and the best's lead (nats)."""

    best: Evidence
    rival: Evidence

    @property
    def margin(self) -> float:
        return self.best.held_out - self.rival.held_out


def find_tie(
    training: Training, known: Sequence[FeatureSpec], l2: float, margin: float
) -> Tie | None:
    """The tie to ask about, or None: where no candidate gains held-out evidence (nothing seems
    missing), or the best leads every other family by `margin` nats or more."""
    base = Baseline.of(known_matrices(training, known), l2)
    ranked = rank_by_evidence(training, base, [(s.kind, s.object) for s in known])
    if not ranked or ranked[0].held_out <= 0:
        return None
    best = ranked[0]
    family = (best.spec.kind, best.spec.object)
    rival = next((e for e in ranked[1:] if (e.spec.kind, e.spec.object) != family), None)
    if rival is None:
        return None
    tie = Tie(best, rival)
    return tie if tie.margin < margin else None


@dataclass(frozen=True)
class QueryScene:
    scene: Scene
    #: (1 - the best-under-A plan's score under B) + (1 - the best-under-B plan's under A)
    disagreement: float


def choose_query_scene(
    training: Training,
    known: Sequence[FeatureSpec],
    tie: Tie,
    l2: float,
    rng: np.random.Generator,
    draws: int,
) -> QueryScene | None:
    """Of `draws` scenes the domain offers (new start and goal, the objects in place), the one
    where the two tied rewards, each fitted to the demonstrations so far, disagree most about
    the plan; None where they agree in every one (a demonstration there would not decide)."""
    train = training.primary
    domain = domain_for(train.kind)
    rewards = []
    for candidate in (tie.best.spec, tie.rival.spec):
        specs = [*known, candidate]
        rewards.append((specs, fit_maxent_scenes(known_matrices(training, specs), l2).weights))
    chosen: QueryScene | None = None
    for _ in range(draws):
        try:
            scene = domain.query_scene(train, rng, "query-0")
            states = domain.trajectory_set(scene).states
        except AlgaeError:
            continue  # e.g. poses whose paths hardly ever clear the table: draw again
        scores = [feature_matrix(domain, scene, states, specs) @ w for specs, w in rewards]
        plans = [int(np.argmax(s)) for s in scores]
        disagreement = (1 - normalized_reward(scores[1], plans[0])) + (
            1 - normalized_reward(scores[0], plans[1])
        )
        if disagreement > 1e-9 and (chosen is None or disagreement > chosen.disagreement):
            chosen = QueryScene(scene, float(disagreement))
    return chosen


def answer_query(
    scene: Scene,
    true_reward: Sequence[tuple[FeatureSpec, float]],
    rationality: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """The simulated user's answer: one Boltzmann-rational demonstration in the query scene, as
    collect-demos draws them (oracle code: it reads the hidden reward)."""
    from algae.pipeline import true_reward_of_set

    trajectories = domain_for(scene.kind).trajectory_set(scene)
    values = true_reward_of_set(scene, trajectories, true_reward)
    (pick,) = sample_demonstrations(values, 1, rationality, rng)
    return trajectories.states[pick][None]
