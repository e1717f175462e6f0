"""One (scenario, seed) worth of each pipeline step, on library objects rather than files.

The stages in `stages/` loop over the scenarios and seeds of a domain, read and write artifacts,
and call these; keeping the work here makes every step usable (and testable) without files.
"""

from __future__ import annotations

import itertools
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from algae.demos import sample_demonstrations
from algae.domains import Scenario, domain_for
from algae.domains.base import Scene, TrajectorySet, feature_matrix
from algae.errors import AlgaeError
from algae.evaluate import normalized_reward
from algae.features.candidates import Training, known_matrices
from algae.features.spec import FeatureSpec
from algae.irl import IrlFit, fit_maxent_scenes
from algae.loop import contrast_demo, oracle_distance
from algae.planning import best_index
from algae.refine import Refinement, refine


@dataclass(frozen=True)
class Collected:
    """A scenario's scenes for one seed and the demonstrations given in its training scene."""

    scenes: list[Scene]
    demos: np.ndarray  # (n_demos, horizon, state_dim)


def run_stream(seed: int, domain: str, scenario: str, purpose: int) -> np.random.Generator:
    """A run's random stream for one purpose (1 the simulated user's demonstrations, 2 the
    learner's candidate query scenes, 3 the user's answers), apart from every other and from
    the one that samples the scenario's scenes."""
    return np.random.default_rng([seed, purpose, zlib.crc32(f"{domain}/{scenario}".encode())])


def demo_stream(seed: int, domain: str, scenario: str) -> np.random.Generator:
    """The simulated user's own random stream, apart from the one that samples scenes."""
    return run_stream(seed, domain, scenario, 1)


def collect(
    scenario: Scenario,
    seed: int,
    n_demos: int,
    rationality: float,
    n_test: int,
    set_size: int = 1000,
) -> Collected:
    """Sample the scenes and draw Boltzmann-rational demonstrations under the true reward.

    set_size is the number of trajectories of a sampled set (the arm's); the grid's sets are
    every walk whatever it says.
    """
    scenes = scenario.sample_scenes(seed, n_test, set_size)
    train = scenes[0]
    trajectories = domain_for(scenario.kind).trajectory_set(train)
    true_rewards = true_reward_of_set(train, trajectories, scenario.true_reward)
    rng = demo_stream(seed, scenario.domain, scenario.scenario)
    picks = sample_demonstrations(true_rewards, n_demos, rationality, rng)
    return Collected(scenes=scenes, demos=trajectories.states[picks])


def true_reward_of_set(
    scene: Scene, trajectories: TrajectorySet, reward: Sequence[tuple[FeatureSpec, float]]
) -> np.ndarray:
    """R*(τ) for every trajectory of the set. Only oracle code may call this."""
    domain = domain_for(scene.kind)
    phi = feature_matrix(domain, scene, trajectories.states, [spec for spec, _ in reward])
    return phi @ np.array([w for _, w in reward], dtype=float)


def score_missing_some(scene: Scene, reward: Sequence[tuple[FeatureSpec, float]]) -> float:
    """The best normalized true reward that a learner missing some of the hidden preferences
    reaches in this scene: for every non-empty subset of the true reward's features but the
    distance to the goal (the task itself, which every learner starts with), the set's best
    trajectory under the true reward without them, scored with them; the highest such score.

    With one preference this is the learner that knows only the task. With two (the iterative
    experiment) it is low only where the task alone falls short AND each preference changes
    the plan on its own, so a scene that passes can show a learner adding both, one per
    iteration; where one is implied by the other (an upright cup that happens to keep off the
    laptop) it could not. Oracle code: scene sampling keeps the scenes where this is low.
    """
    domain = domain_for(scene.kind)
    trajectories = domain.trajectory_set(scene)
    specs = [spec for spec, _ in reward]
    weights = np.array([w for _, w in reward], dtype=float)
    phi = feature_matrix(domain, scene, trajectories.states, specs)
    truth = phi @ weights
    preferences = [j for j, spec in enumerate(specs) if spec != FeatureSpec("distance", "goal")]
    scores = []
    for size in range(1, len(preferences) + 1):
        for missing in itertools.combinations(preferences, size):
            kept = np.isin(np.arange(len(specs)), missing, invert=True)
            plan = int(np.argmax(phi[:, kept] @ weights[kept]))
            scores.append(normalized_reward(truth, plan))
    return max(scores, default=1.0)


def draw_relevant_scene(
    make: Callable[[], Scene],
    reward: Sequence[tuple[FeatureSpec, float]],
    relevance: float,
    where: str,
    skip: tuple[type[Exception], ...] = (),
) -> Scene:
    """Draw scenes with `make` until one where every hidden preference matters
    (score_missing_some below `relevance`); a draw that raises one of `skip` counts as a miss.
    200 draws at most."""
    lowest = np.inf
    for _ in range(200):
        try:
            scene = make()
            score = score_missing_some(scene, reward)
            if score < relevance:
                return scene
            lowest = min(lowest, score)
        except skip:
            continue
    measured = f" (at best {lowest:.2f}, relevance {relevance:g})" if np.isfinite(lowest) else ""
    raise AlgaeError(
        f"{where}: found no scene where each preference matters in 200 draws: a learner "
        f"missing a preference scored too well{measured}; raise 'relevance' or change the objects"
    )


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


def planner_barred(trajectories: TrajectorySet, demos: np.ndarray | None) -> np.ndarray:
    """Indices of the set the planner may not return: the demonstrations' own, in a sampled set."""
    if demos is None or trajectories.exact:
        return np.zeros(0, dtype=int)
    members = [trajectories.index_of(d) for d in demos]
    return np.array(sorted({i for i in members if i >= 0}), dtype=int)


@dataclass(frozen=True)
class Validation:
    demo_id: int
    distance: float
    passed: bool


def validate_oracle(
    scene: Scene,
    demos: np.ndarray,
    optimized: np.ndarray,
    true_features: Sequence[FeatureSpec],
    epsilon: float,
    seed: int,
    iteration: int,
) -> Validation:
    """The paper's oracle: does τ_opt lie within ε of a sampled demo in true-feature space?"""
    domain = domain_for(scene.kind)
    set_true = feature_matrix(domain, scene, domain.trajectory_set(scene).states, true_features)
    demo_id = contrast_demo(len(demos), seed, iteration, scene.scenario)
    pair = feature_matrix(domain, scene, np.stack([optimized, demos[demo_id]]), true_features)
    distance = oracle_distance(set_true, pair[0], pair[1])
    return Validation(demo_id, distance, distance < epsilon)


def score(
    scene: Scene, trajectory: np.ndarray, reward: Sequence[tuple[FeatureSpec, float]]
) -> float:
    """Normalized true reward of a trajectory within its scene's set (oracle)."""
    domain = domain_for(scene.kind)
    trajectories = domain.trajectory_set(scene)
    index = trajectories.index_of(trajectory)
    if index < 0:
        raise ValueError(f"trajectory is not in the set of scene {scene.scene_id}")
    return normalized_reward(true_reward_of_set(scene, trajectories, reward), index)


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
