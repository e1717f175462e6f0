"""The paper's baselines, each giving a reward (features and weights) or a random choice.

- Full-State: a linear reward on the raw state numbers of every time step, fitted by the same
  MaxEnt IRL; it can only learn where the demonstrations went, not why.
- LM-Feature: every feature the language model proposes from task and scene alone (no
  contrastive pair), each synthesized and checked as in ALGAE, then weighted by IRL. Under the
  offline backend the model names features of its vocabulary (with its uniform prior, those
  of the zero-shot rule of algae/features/ranking.py, ZERO_SHOT_REWARD_RULE, without the
  weights), and a radius or a height in them is then fitted to the demonstrations by ALGAE's
  own fitter (fit_named_parameters).
- LM-Reward: features and weights both from the language model; no IRL. Under the offline
  backend with its uniform prior, the zero-shot rule of algae/features/ranking.py
  (ZERO_SHOT_REWARD_RULE).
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
from algae.domains import domain_for
from algae.domains.base import Scene
from algae.errors import AlgaeError
from algae.features.candidates import (
    Baseline,
    Family,
    Training,
    fit_parameter,
    known_matrices,
)
from algae.features.spec import COORDINATE, FeatureSpec, parse_name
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


#: Demonstrations given in other scenes (where the learner asked for one more): (scene, its
#: demonstrations), fitted each in its own scene's set as ALGAE's are.
Asked = Sequence[tuple[Scene, np.ndarray]]


def full_state(scene: Scene, demos: np.ndarray, l2: float, more: Asked = ()) -> MethodReward:
    """IRL on every state number of every time step: φ(τ) is the flattened trajectory."""
    horizon, dim = demos.shape[1], demos.shape[2]
    specs = [FeatureSpec(COORDINATE, step=t, index=i) for t in range(horizon) for i in range(dim)]
    result = fit(scene, demos, specs, l2, more)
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


def names_vocabulary_families(session: Session) -> bool:
    """Whether the session's answers name features of the domains' vocabulary whose
    parameters are ours to fit: the offline backend's, live or replayed (a replay keys as the
    backend it replays). A model writes its own code, and a radius in it is its answer."""
    return session.backend.identity.get("backend") == "offline"


def _parametric_family(scene: Scene, name: str) -> Family | None:
    """The family (kind over object) of a named vocabulary feature with a parameter, if the
    name is one the scene's domain offers; else None."""
    domain = domain_for(scene.kind)
    try:
        spec = parse_name(name, "LM-Feature")
        domain.check_feature(scene, spec)
    except AlgaeError:
        return None
    kind = domain.kinds[spec.kind]
    return Family(kind, spec.object) if kind.parameter is not None else None


def fit_named_parameters(
    scene: Scene,
    demos: np.ndarray,
    entries: Sequence[dict],
    known: Sequence[FeatureSpec],
    l2: float,
    more: Asked = (),
) -> list[dict]:
    """The answer's features, each radius or height refitted to the demonstrations.

    The model named each family (a kind over an object type) from task and scene alone; what
    size of "near" the demonstrations show is a question for them, so each parameter is
    fitted by the routine ALGAE's candidate search uses (candidates.fit_parameter: profile
    likelihood over the family's span, then a bounded search), on the same demonstrations the
    weights are then fitted to. Each family is fitted on its own beside the known (task)
    features, as ALGAE's search weighs a candidate at iteration 0: fitting them jointly,
    coordinate by coordinate with every other named feature in the reward, would make each
    profile depend on the order of the sweep and, with a few demonstrations against a dozen
    free weights, mostly flat. A family no value of which varies over the set apart from the
    known features keeps the model's value (nothing there to fit it to)."""
    domain = domain_for(scene.kind)
    training = Training.of([(scene, demos), *more])
    base = Baseline.of(known_matrices(training, known), l2)
    out = []
    for entry in entries:
        family = _parametric_family(scene, entry["name"])
        profile = None if family is None else fit_parameter(training, family, base)
        if family is None or profile is None:
            out.append(dict(entry))
            continue
        spec = family.spec(profile.value)
        out.append({**entry, "name": spec.name, "description": domain.describe(spec)})
    return out


def lm_feature(
    session: Session,
    prompts_dir: Path,
    scene: Scene,
    demos: np.ndarray,
    initial: Sequence[FeatureSpec],
    initial_descriptions: Sequence[str],
    l2: float,
    more: Asked = (),
) -> MethodReward:
    """The model's features from task and scene alone (their parameters fitted to the
    demonstrations where the answers are the offline vocabulary's), synthesized and checked
    as ALGAE's are, beside the initial features, weighted by IRL on the demonstrations (those
    of `more` too: every method of a table fits on the same data)."""
    entries, asked = _scene_only_query(session, prompts_dir, scene, with_weights=False)
    if names_vocabulary_families(session):
        entries = fit_named_parameters(scene, demos, entries, initial, l2, more)
    kept, outcomes = _synthesized(session, prompts_dir, scene, entries)
    kept = [k for k in kept if k[0].name not in {spec.name for spec in initial}]
    specs = [*initial, *(spec for spec, _, _ in kept)]
    descriptions = [*initial_descriptions, *(d for _, d, _ in kept)]
    weights = fit(scene, demos, specs, l2, more).weights
    return MethodReward(specs, descriptions, weights, [("lm_feature", asked), *outcomes])


def lm_reward(session: Session, prompts_dir: Path, scene: Scene) -> MethodReward:
    """The model's features and weights from task and scene alone, synthesized and checked as
    ALGAE's are; a feature whose code fails the checks is left out with its weight."""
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
