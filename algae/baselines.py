"""The paper's baselines, each giving a reward (features and weights) or a random choice.

- Full-State: a linear reward on the raw state numbers of every time step, fitted by the same
  MaxEnt IRL; it can only learn where the demonstrations went, not why.
- LM-Feature: every feature the language model proposes from task and scene alone (no
  contrastive pair), each synthesized and checked as in ALGAE, then weighted by IRL.
- LM-Reward: features and weights both from the language model; no IRL.
- Random: a uniformly random trajectory of each test scene's set.
All use the same backend and the same checks as ALGAE.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from algae.algorithm import fit
from algae.domains.base import Scene
from algae.features.spec import COORDINATE, FeatureSpec
from algae.lm.contexts import SceneOnlyContext
from algae.lm.parsing import parse_feature_list
from algae.lm.prompts import render, scene_fields
from algae.lm.queries import ACCEPTED, FAILED, Outcome, synthesize_features
from algae.lm.session import Session


@dataclass
class MethodReward:
    features: list[FeatureSpec]
    descriptions: list[str]
    weights: np.ndarray
    outcomes: list[tuple[str, Outcome]] = field(default_factory=list)


def full_state(scene: Scene, demos: np.ndarray, l2: float) -> MethodReward:
    """IRL on every state number of every time step: φ(τ) is the flattened trajectory."""
    horizon, dim = demos.shape[1], demos.shape[2]
    specs = [FeatureSpec(COORDINATE, step=t, index=i) for t in range(horizon) for i in range(dim)]
    result = fit(scene, demos, specs, l2)
    names = [s.name for s in specs]
    return MethodReward(specs, names, result.weights)


def _scene_only_query(
    session: Session, prompts_dir: Path, scene: Scene, with_weights: bool
) -> tuple[list[dict], Outcome]:
    query = "lm_reward" if with_weights else "lm_feature"
    prompt = render(prompts_dir, scene.kind, query, **scene_fields(scene, 0))
    context = SceneOnlyContext(scene, with_weights)
    answer = session.ask(
        prompt, lambda text: parse_feature_list(text, with_weights), context, context.digest()
    )
    if answer.value is None:
        return [], Outcome(
            FAILED, f"no usable feature list: {answer.error}", exchanges=answer.exchanges
        )
    names = ", ".join(e["name"] for e in answer.value)
    return answer.value, Outcome(ACCEPTED, "", names, "", exchanges=answer.exchanges)


def _synthesized(
    session: Session, prompts_dir: Path, scene: Scene, entries: list[dict]
) -> tuple[list[tuple[FeatureSpec, str, dict]], list[tuple[str, Outcome]]]:
    """Every proposed feature's code, checked in one sandbox run for the scene."""
    wanted = [(entry["name"], entry["description"]) for entry in entries]
    results = synthesize_features(session, prompts_dir, scene, wanted)
    kept, names = [], set()
    for outcome, entry in zip(results, entries, strict=True):
        # a name given twice is one feature (a reward's features are distinct by name)
        if outcome.feature is not None and outcome.feature.name not in names:
            kept.append((outcome.feature, entry["description"], entry))
            names.add(outcome.feature.name)
    return kept, [("synthesize", o) for o in results]


def lm_feature(
    session: Session,
    prompts_dir: Path,
    scene: Scene,
    demos: np.ndarray,
    initial: Sequence[FeatureSpec],
    initial_descriptions: Sequence[str],
    l2: float,
) -> MethodReward:
    entries, asked = _scene_only_query(session, prompts_dir, scene, with_weights=False)
    kept, outcomes = _synthesized(session, prompts_dir, scene, entries)
    kept = [k for k in kept if k[0].name not in {spec.name for spec in initial}]
    specs = [*initial, *(spec for spec, _, _ in kept)]
    descriptions = [*initial_descriptions, *(d for _, d, _ in kept)]
    weights = fit(scene, demos, specs, l2).weights
    return MethodReward(specs, descriptions, weights, [("lm_feature", asked), *outcomes])


def lm_reward(session: Session, prompts_dir: Path, scene: Scene) -> MethodReward:
    entries, asked = _scene_only_query(session, prompts_dir, scene, with_weights=True)
    kept, outcomes = _synthesized(session, prompts_dir, scene, entries)
    return MethodReward(
        [spec for spec, _, _ in kept],
        [d for _, d, _ in kept],
        np.array([float(e["weight"]) for _, _, e in kept]),
        [("lm_reward", asked), *outcomes],
    )


def random_index(
    n_trajectories: int, seed: int, scene_id: str, scenario: str, domain: str = ""
) -> int:
    stream = f"random/{domain}/{scenario}/{scene_id}".encode()
    rng = np.random.default_rng([seed, zlib.crc32(stream)])
    return int(rng.integers(n_trajectories))
