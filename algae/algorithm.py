"""Algorithm 1 of the paper, top to bottom, for one scenario and seed; and its steps.

    features = the initial ones (the task: distance to the goal)
    for k = 0 .. K-1:
        θ      = fit(features, demonstrations)               MaxEnt IRL        fit-irl
        τ_opt  = optimize(θ)                                 best plan         optimize
        if validate(τ_opt): stop                             explained?        validate
        name   = propose(τ_H ~ D beside τ_opt)               language model    propose
        f      = synthesize(name)                            code, sandboxed   synthesize
        features += f
    θ = fit(features); τ_opt = optimize(θ); validate(τ_opt)                    iter-K

Before the loop, where the evidence cannot decide between two features, the learner may ask
for one more demonstration in a scene of its choosing (algae/asking.py; stages ask and
answer); `run` takes those answers as `more`.

`run` is that loop on library objects; the DVC pipeline (dvc.yaml) runs the same steps one
stage per step and iteration, each reading the previous one's artifacts, so that a rerun
recomputes only what changed and a user can swap one stage. tests/test_algorithm.py checks
that both give the same features, weights and verdicts. Validation is passed in: the paper's
oracle reads the hidden reward (algae/user/oracle.py), demo-rank validation (here) does not; the
loop itself never sees the hidden reward.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from algae.domains import domain_for
from algae.domains.base import Scene
from algae.features.candidates import Training, known_matrices
from algae.features.spec import FeatureSpec
from algae.features.values import feature_matrix
from algae.irl import IrlFit, fit_maxent_scenes
from algae.lm.queries import ACCEPTED, REJECTED, Outcome, propose_feature, synthesize_feature
from algae.lm.session import Session
from algae.planning import best_index
from algae.protocol import Validation, contrast_demo, planner_barred
from algae.refine import Refinement, refine

#: Validation as the loop calls it: the plan of iteration k -> the verdict. The paper's oracle
#: (algae.user.oracle.validate_oracle) closes over the hidden true features; demo-rank over nothing.
Validate = Callable[[Scene, "Plan", int], "Validation"]


@dataclass(frozen=True)
class Iteration:
    """What iteration k of Algorithm 1 saw and did: the reward it fitted, its plan and verdict,
    and, where the verdict failed and k < K, the proposal and the code it asked for."""

    k: int
    features: tuple[FeatureSpec, ...]
    weights: np.ndarray
    plan: Plan
    validation: Validation
    proposal: Outcome | None = None
    synthesis: Outcome | None = None


def run(
    scene: Scene,
    demos: np.ndarray,
    session: Session,
    iterations: int,
    *,
    validate: Validate,
    prompts: Path,
    initial: Sequence[FeatureSpec],
    l2: float,
    seed: int = 0,
    refinement: Refinement | None = None,
    more: Sequence[tuple[Scene, np.ndarray]] = (),
) -> list[Iteration]:
    """Algorithm 1 for one scenario and seed: at most `iterations` features added, one per
    iteration, until a plan validates; the last entry holds the final reward. `more` are
    demonstrations given in other scenes (where the learner asked, algae/asking.py): the fit
    and the proposal's evidence count them; plan, contrast and validation are the training
    scene's. `seed` picks each iteration's contrast demonstration, as the stages do."""
    describe = domain_for(scene.kind).describe
    features = list(initial)
    history = []
    for k in range(iterations + 1):
        weights = fit(scene, demos, features, l2, more).weights  # fit-irl
        plan = optimize(scene, features, weights, refinement, demos)  # optimize
        verdict = validate(scene, plan, k)  # validate
        step = Iteration(k, tuple(features), weights, plan, verdict)
        if verdict.passed or k == iterations:
            history.append(step)
            break
        proposal = propose_feature(  # propose
            session,
            prompts,
            scene,
            demos,
            contrast_demo(len(demos), seed, k, scene.scenario),
            plan.states,
            features,
            [describe(f) for f in features],
            l2,
            more,
        )
        synthesis = None
        if proposal.status == ACCEPTED:  # synthesize
            synthesis = synthesize_feature(
                session, prompts, scene, proposal.name, proposal.description
            )
            synthesis = already_known(synthesis, features)
            if synthesis.feature is not None:
                features.append(synthesis.feature)
        history.append(replace(step, proposal=proposal, synthesis=synthesis))
    return history


def already_known(outcome: Outcome, features: Sequence[FeatureSpec]) -> Outcome:
    """The synthesized feature refused where the set already has one of its name: a second copy
    would only split a weight in two."""
    if outcome.feature is None or outcome.feature.name not in {f.name for f in features}:
        return outcome
    return replace(
        outcome,
        status=REJECTED,
        reason=f"a feature named {outcome.feature.name} is already in the set",
        feature=None,
    )


# --------------------------------------------------------------------------------------------
# The steps, one per stage.


def fit(
    scene: Scene,
    demos: np.ndarray,
    features: Sequence[FeatureSpec],
    l2: float,
    more: Sequence[tuple[Scene, np.ndarray]] = (),
) -> IrlFit:
    """MaxEnt IRL weights for a feature set from the demonstrations of a scene, and of the
    scenes in `more` (where a user was asked for one more), each in its own scene's set."""
    training = Training.of([(scene, demos), *more])
    return fit_maxent_scenes(known_matrices(training, features), l2)


@dataclass(frozen=True)
class Plan:
    index: int
    states: np.ndarray
    learned_reward: float


def optimize(
    scene: Scene,
    features: Sequence[FeatureSpec],
    weights: np.ndarray,
    refinement: Refinement | None = None,
    demos: np.ndarray | None = None,
) -> Plan:
    """The best trajectory of the scene's set under a learned reward, refined beyond the set
    when `refinement` is given (index -1 then: the plan is no member of the set).

    Where the set is a sample (arm, Spot), the user's demonstrations given in `demos` are no
    candidates for the plan: the robot's planner never had the user's trajectories, and a wrong
    reward could otherwise "explain" a demonstration by selecting it. (They stay in the set for
    the MaxEnt partition function, whose support must hold what was demonstrated.) The grid's
    set is every walk, so a demonstration is also a walk the planner finds on its own."""
    domain = domain_for(scene.kind)
    trajectories = domain.trajectory_set(scene)
    set_phi = feature_matrix(domain, scene, trajectories.states, features)
    barred = planner_barred(trajectories, demos)
    index = best_index(set_phi, weights, barred)
    best = trajectories.states[index]
    if refinement is not None:
        refined = refine(scene, features, weights, best, refinement)
        if not np.array_equal(refined, best):
            value = float(feature_matrix(domain, scene, refined[None], features)[0] @ weights)
            return Plan(-1, refined, value)
    return Plan(index, best, float(set_phi[index] @ weights))


def validate_demo_rank(
    scene: Scene,
    demos: np.ndarray,
    features: Sequence[FeatureSpec],
    weights: np.ndarray,
    threshold: float,
) -> Validation:
    """Reward-free validation: does the learned reward rank every demonstration near the top?

    The statistic is the largest, over the demonstrations, fraction of the trajectory set that
    the learned reward scores strictly higher than the demonstration. It needs no hidden
    reward: the paper names oracle validation as its limitation, and this is one answer to it.
    """
    domain = domain_for(scene.kind)
    set_phi = feature_matrix(domain, scene, domain.trajectory_set(scene).states, features)
    demo_phi = feature_matrix(domain, scene, demos, features)
    set_reward, demo_reward = set_phi @ weights, demo_phi @ weights
    fractions = [(set_reward > r + 1e-9).mean() for r in demo_reward]
    worst = int(np.argmax(fractions))
    return Validation(worst, float(fractions[worst]), bool(fractions[worst] <= threshold))
