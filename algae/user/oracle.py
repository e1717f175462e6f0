"""The oracle side of the benchmark: everything that reads the hidden true reward.

The simulated user (scenes drawn where the preference matters, demonstrations, the answer to a
query), the validation judges and the scoring of plans live here, in the simulated user's
package, so that the information barrier of DESIGN.md is a package wide: no learning package
imports it (import-linter's contracts in pyproject.toml, run by `make lint`), and
tests/test_dvc_pipeline.py checks that only the oracle stages reach the files it reads.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from algae.domains import domain_for
from algae.domains.base import Scene, SceneDraw, TrajectorySet
from algae.errors import AlgaeError
from algae.features.spec import GOAL_DISTANCE, FeatureSpec
from algae.features.values import feature_matrix
from algae.planning import best_index
from algae.protocol import Validation, contrast_demo, planner_barred, run_stream
from algae.user.benchmark import Benchmark
from algae.user.demonstrators import demonstrations


@dataclass(frozen=True)
class Collected:
    """A scenario's scenes for one seed and the demonstrations given in its training scene."""

    scenes: list[Scene]
    demos: np.ndarray  # (n_demos, horizon, state_dim)


def demo_stream(seed: int, domain: str, scenario: str) -> np.random.Generator:
    """The simulated user's own random stream, apart from the one that samples scenes."""
    return run_stream(seed, domain, scenario, 1)


def sample_scenes(
    benchmark: Benchmark, seed: int, n_test: int, set_size: int = 1000
) -> list[Scene]:
    """The scenario's training scene, then n_test Goal-shift and n_test Object-shift test
    scenes, each drawn again until every hidden preference matters in it (relevant_draw).
    set_size is the number of trajectories of a sampled set; the grid's is every walk."""
    return benchmark.world.sample_scenes(seed, n_test, set_size, relevant_draw(benchmark))


def relevant_draw(benchmark: Benchmark) -> SceneDraw:
    """The scenario's scene draw (domains.base.SceneDraw) that keeps only scenes where each
    of its hidden preferences matters (draw_relevant_scene)."""

    def draw(make: Callable[[], Scene], where: str, skip: tuple[type[Exception], ...]) -> Scene:
        return draw_relevant_scene(make, benchmark.true_reward, benchmark.relevance, where, skip)

    return draw


def collect(
    benchmark: Benchmark,
    seed: int,
    n_demos: int,
    rationality: float,
    n_test: int,
    set_size: int = 1000,
    demonstrator: str = "set",
) -> Collected:
    """Sample the scenes and draw Boltzmann-rational demonstrations under the true reward, by
    the chosen demonstrator (algae/user/demonstrators.py).

    set_size is the number of trajectories of a sampled set (the arm's); the grid's sets are
    every walk whatever it says.
    """
    scenes = sample_scenes(benchmark, seed, n_test, set_size)
    train = scenes[0]
    world = benchmark.world
    rng = demo_stream(seed, world.domain, world.scenario)
    demos = _demonstrated(demonstrator, train, benchmark.true_reward, n_demos, rationality, rng)
    return Collected(scenes=scenes, demos=demos)


def answer_query(
    scene: Scene,
    true_reward: Sequence[tuple[FeatureSpec, float]],
    rationality: float,
    rng: np.random.Generator,
    demonstrator: str = "set",
) -> np.ndarray:
    """The simulated user's answer: one demonstration in the query scene, as collect-demos
    draws them (oracle code: it reads the hidden reward)."""
    return _demonstrated(demonstrator, scene, true_reward, 1, rationality, rng)


def _demonstrated(demonstrator, scene: Scene, true_reward, n: int, rationality: float, rng):
    trajectories = domain_for(scene.kind).trajectory_set(scene)
    values = true_reward_of_set(scene, trajectories, true_reward)
    return demonstrations(
        demonstrator, scene, trajectories, values, true_reward, n, rationality, rng
    )


def true_reward_of_set(
    scene: Scene, trajectories: TrajectorySet, reward: Sequence[tuple[FeatureSpec, float]]
) -> np.ndarray:
    """R*(τ) for every trajectory of the set. Only oracle code may call this."""
    return true_rewards_of(scene, trajectories.states, reward)


def true_rewards_of(
    scene: Scene, paths: np.ndarray, reward: Sequence[tuple[FeatureSpec, float]]
) -> np.ndarray:
    """R*(τ) for every path of (n, horizon, state length). Only oracle code may call this."""
    domain = domain_for(scene.kind)
    phi = feature_matrix(domain, scene, paths, [spec for spec, _ in reward])
    return phi @ np.array([w for _, w in reward], dtype=float)


def reward_range(true_rewards: np.ndarray) -> tuple[float, float | None]:
    """The set's worst reward and its span to the best; span None where every trajectory
    scores the same (nothing to scale by)."""
    low, high = float(true_rewards.min()), float(true_rewards.max())
    return low, (high - low if high - low > 1e-12 * max(1.0, abs(high)) else None)


def normalized_reward(true_rewards: np.ndarray, index: int) -> float:
    """(R*(τ) − R*(worst)) / (R*(best) − R*(worst)) over the scene's trajectory set.

    0 is the worst trajectory in the set and 1 the best; a scene where every trajectory scores
    the same gives 1.
    """
    low, span = reward_range(true_rewards)
    if span is None:
        return 1.0
    return float((true_rewards[index] - low) / span)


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
    preferences = [j for j, spec in enumerate(specs) if spec != GOAL_DISTANCE]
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


def validate_oracle_optimum(
    scene: Scene,
    demos: np.ndarray,
    optimized: np.ndarray,
    true_reward: Sequence[tuple[FeatureSpec, float]],
    epsilon: float,
) -> Validation:
    """The user's own judgement of the plan: does τ_opt lie within ε, in true-feature space,
    of the trajectory the user would choose, the best of the planner's set under the hidden
    reward (the demonstrations barred, as for the plan)? The paper compares τ_opt with a
    demonstration instead, which its near-optimal demonstrations make the same test; ours are
    Boltzmann-noisy (demos.rationality), and on JACO the hidden reward's own best plan lies
    farther than ε from the sampled demonstration in most checks, so that the loop went on
    adding features to a reward that needed none. demo_id is -1: no demonstration is used."""
    domain = domain_for(scene.kind)
    trajectories = domain.trajectory_set(scene)
    specs = [spec for spec, _ in true_reward]
    set_true = feature_matrix(domain, scene, trajectories.states, specs)
    weights = np.array([w for _, w in true_reward], dtype=float)
    best = best_index(set_true, weights, planner_barred(trajectories, demos))
    planned = feature_matrix(domain, scene, optimized[None], specs)[0]
    distance = oracle_distance(set_true, planned, set_true[best])
    return Validation(-1, distance, distance < epsilon)


def validate_demo_compare(
    scene: Scene,
    demos: np.ndarray,
    optimized: np.ndarray,
    true_reward: Sequence[tuple[FeatureSpec, float]],
    tolerance: float,
) -> Validation:
    """The user's judgement as a person could make it: is the plan at least as good as what
    they demonstrated? It passes when the plan's hidden reward falls short of the median
    demonstration's by at most `tolerance`, the reward in the units the simulated user's own
    choices are made in (scaled to [0, 1] over the scene's set, as demos.rationality is).

    A person can compare a plan with their own few demonstrations; they cannot rank a
    thousand sampled paths to find the best (oracle-optimum does that). The median, not the
    best or the worst demonstration, because one noisy demonstration should neither make the
    bar unreachable nor drop it to a plan that ignores the preference. distance is the
    shortfall (negative where the plan is better); demo_id is -1: no one demonstration."""
    trajectories = domain_for(scene.kind).trajectory_set(scene)
    _, span = reward_range(true_reward_of_set(scene, trajectories, true_reward))
    rewards = true_rewards_of(scene, np.concatenate([demos, optimized[None]]), true_reward)
    shortfall = float((np.median(rewards[:-1]) - rewards[-1]) / (span or 1.0))
    return Validation(-1, shortfall, shortfall <= tolerance)


@dataclass(frozen=True)
class Judge:
    """How the simulated user judges a plan (validate.mode) and the threshold that mode reads:
    epsilon for the true-feature distances, tolerance for demo-compare."""

    mode: str
    threshold: float

    def __call__(
        self,
        scene: Scene,
        demos: np.ndarray,
        optimized: np.ndarray,
        true_reward: Sequence[tuple[FeatureSpec, float]],
        seed: int,
        iteration: int,
    ) -> Validation:
        if self.mode == "demo-compare":
            return validate_demo_compare(scene, demos, optimized, true_reward, self.threshold)
        if self.mode == "oracle-optimum":
            return validate_oracle_optimum(scene, demos, optimized, true_reward, self.threshold)
        if self.mode == "oracle":
            specs = [spec for spec, _ in true_reward]
            return validate_oracle(scene, demos, optimized, specs, self.threshold, seed, iteration)
        raise AlgaeError(f"validate: '{self.mode}' is not an oracle mode")


def oracle_distance(set_true: np.ndarray, optimized: np.ndarray, demo: np.ndarray) -> float:
    """‖φ*(τ_opt) − φ*(τ_H)‖ with each true feature min-max scaled over the trajectory set.

    The paper compares raw true-feature counts; scaling each feature to [0, 1] over the set
    first lets one epsilon serve every domain and feature unit.
    """
    low, high = set_true.min(0), set_true.max(0)
    span = np.where(high > low, high - low, 1.0)
    return float(np.linalg.norm((optimized - demo) / span))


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
