"""Evaluate learned rewards in the test scenes: optimize under each, score with the true reward.

Synthesized features run in the sandbox; to pay its start-up once per feature rather than once
per scene, every (scene, trajectory set) input of a code feature is evaluated in one batch.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from algae.algorithm import optimize
from algae.baselines import random_index
from algae.domains import domain_for
from algae.domains.base import Scene, TrajectorySet
from algae.errors import AlgaeError
from algae.features.spec import CODE, FeatureSpec
from algae.features.values import run_code_features
from algae.refine import Refinement
from algae.sandbox import CodeRejected
from algae.user.oracle import normalized_reward, true_reward_of_set


@dataclass(frozen=True)
class Reward:
    """A method's learned reward, or None features for Random."""

    method: str
    iteration: int
    features: tuple[FeatureSpec, ...] | None
    weights: np.ndarray | None


@dataclass(frozen=True)
class Score:
    method: str
    iteration: int
    scene_id: str
    split: str
    traj_index: int
    normalized_reward: float


def prefetch_code_features(
    uses: Iterable[tuple[str, Sequence[Reward], Sequence[Scene]]],
) -> None:
    """Run every distinct code feature once, over the scenes of every scenario that uses it.

    `uses` holds (scenario label, rewards, scenes). A feature that fails on a test scene is an
    error naming the method, the feature and the scenario.
    """
    users: dict[str, list[str]] = {}
    requests = []
    for label, rewards, scenes in uses:
        for reward in rewards:
            for spec in reward.features or ():
                if spec.kind == CODE and spec.code:
                    users.setdefault(spec.code, []).append(f"{reward.method} {spec.name} ({label})")
            requests += [
                (scene, domain_for(scene.kind).trajectory_set(scene).states, reward.features or ())
                for scene in scenes
            ]
    for code, result in sorted(run_code_features(requests).items()):
        if isinstance(result, CodeRejected):
            raise AlgaeError(
                f"evaluate: the feature {', '.join(sorted(set(users[code])))} failed on a scene "
                f"of its scenario: {result}"
            )


def evaluate_scene(
    scene: Scene,
    true_reward: Sequence[tuple[FeatureSpec, float]],
    rewards: Sequence[Reward],
    seed: int,
    refinement: Refinement | None = None,
) -> list[Score]:
    """Each reward's optimized trajectory in one scene, scored by the hidden true reward.

    With refinement, plans may leave the set (traj_index -1), and the scene's 0 and 1 are the
    worst and best true reward over the set and every refined plan of the scene alike."""
    domain = domain_for(scene.kind)
    trajectories = domain.trajectory_set(scene)
    truth = true_reward_of_set(scene, trajectories, true_reward)
    picks = []  # (reward, set index or -1, the plan's true reward)
    for reward in rewards:
        if reward.features is None or reward.weights is None:  # Random: both None
            index = random_index(
                len(trajectories), seed, scene.scene_id, scene.scenario, scene.domain
            )
            picks.append((reward, index, float(truth[index])))
            continue
        plan = optimize(scene, reward.features, reward.weights, refinement)
        value = (
            float(truth[plan.index])
            if plan.index >= 0
            else float(
                true_reward_of_set(scene, TrajectorySet(plan.states[None], False), true_reward)[0]
            )
        )
        picks.append((reward, plan.index, value))
    everything = np.concatenate([truth, [value for _, _, value in picks]])
    return [
        Score(
            reward.method,
            reward.iteration,
            scene.scene_id,
            scene.split,
            index,
            normalized_reward(everything, len(truth) + i),
        )
        for i, (reward, index, _) in enumerate(picks)
    ]
