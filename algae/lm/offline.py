"""The embedded offline backend: the grammar's candidates ranked by evidence and a language prior.

It answers the same queries as Claude, in the same text format, so its answers go through the
same parser, static checks and sandbox. For `propose` it scores every grammar candidate by

    log posterior = contrastive evidence + log language prior,

where the evidence is how much adding the candidate raises the demonstrations' MaxEnt
log-likelihood over the scene's trajectory set, and the prior is a small local language
model's length-normalized log-likelihood of the candidate's description after the task and the
contrast between demonstration and current plan stated in words (or uniform, for ablation).
The reported confidence is the chosen candidate's normalized posterior. For `synthesize` it
writes the grammar's code for the named candidate.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from scipy.special import log_softmax, softmax

from algae.domains import domain_for
from algae.domains.base import Scene, demo_feature_matrix, feature_matrix
from algae.errors import AlgaeError
from algae.features.grammar import candidate_code, candidates
from algae.features.spec import CODE, FeatureSpec, parse_name
from algae.irl import fit_maxent
from algae.lm.cache import Reply

GRAMMAR_VERSION = 1


def _source_digest() -> str:
    """A hash of the code that makes the offline answers, so that a cached answer is never
    replayed for code that would now answer differently."""
    from pathlib import Path

    import algae.features.grammar as grammar

    h = hashlib.sha256()
    for path in sorted({Path(__file__), Path(grammar.__file__)}):
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


#: The language prior scores only the candidates whose evidence is within this many nats of
#: the best (at most SHORTLIST of them): a prior that moves a per-token log-probability by a
#: nat or two can only reorder near-ties, and each scored candidate costs ~0.4 s on one core.
EVIDENCE_WINDOW = 5.0
SHORTLIST = 4


class Prior(Protocol):
    identity: dict[str, Any]

    def log_scores(self, context: str, candidates: list[str]) -> np.ndarray:
        """Length-normalized log-likelihood of each candidate after the context."""
        ...


class UniformPrior:
    @property
    def identity(self) -> dict[str, Any]:
        return {"prior": "none"}

    def log_scores(self, context: str, candidates: list[str]) -> np.ndarray:
        return np.zeros(len(candidates))


def _digest(*parts: Any) -> str:
    h = hashlib.sha256()
    for part in parts:
        data = part.tobytes() if isinstance(part, np.ndarray) else str(part).encode()
        h.update(len(data).to_bytes(8, "little") + data)
    return h.hexdigest()


@dataclass(frozen=True)
class ProposeContext:
    """What the offline backend looks at for `propose`: all learner-visible, no true reward."""

    scene: Scene
    demos: np.ndarray
    contrast_demo: int
    best: np.ndarray
    known: tuple[FeatureSpec, ...]
    l2: float

    def digest(self) -> str:
        known = [s.to_json() for s in self.known]
        return _digest(
            "propose",
            self.scene.to_json(),
            self.demos,
            self.contrast_demo,
            self.best,
            known,
            self.l2,
        )


@dataclass(frozen=True)
class SynthesizeContext:
    scene: Scene
    name: str
    description: str

    def digest(self) -> str:
        return _digest("synthesize", self.scene.to_json(), self.name, self.description)


@dataclass(frozen=True)
class SceneOnlyContext:
    """For the prompting-only baselines (LM-Feature, LM-Reward): task and scene, no trajectories."""

    scene: Scene
    with_weights: bool

    def digest(self) -> str:
        return _digest("scene-only", self.scene.to_json(), self.with_weights)


@dataclass(frozen=True)
class Ranked:
    spec: FeatureSpec
    description: str
    evidence: float
    prior: float
    posterior: float


def contrast_in_words(scene: Scene, demo: np.ndarray, best: np.ndarray) -> str:
    """How the demonstration and the plan differ around each object type, in plain words.

    Per type: the closest approach (and, on the grid, the number of steps spent on its cells);
    for the arm also how upright the cup stayed. The largest differences come first, since a
    small model can only use a contrast it is told.
    """
    if scene.kind == "arm":
        said = _arm_contrast(scene, demo, best)
    elif scene.kind == "mobile":
        said = _mobile_contrast(scene, demo, best)
    else:
        said = _grid_contrast(scene, demo, best)
    said = [(size, text) for size, text in said if size >= 0.05]
    if not said:
        return "The person's path and the robot's plan keep the same distances to every object."
    said.sort(key=lambda item: -item[0])
    return "Compared with the robot's plan: " + "; ".join(t for _, t in said[:3]) + "."


def _grid_contrast(scene: Scene, demo: np.ndarray, best: np.ndarray) -> list[tuple[float, str]]:
    said = []
    for object_type in scene.object_types():
        targets = scene.positions_of(object_type)
        (demo_near, demo_on), (plan_near, plan_on) = (
            _closest_approach(demo, targets),
            _closest_approach(best, targets),
        )
        size = abs(demo_near - plan_near) + abs(demo_on - plan_on)
        if demo_on != plan_on:
            text = (
                f"the person's path stood on the {object_type} {demo_on} times and the "
                f"robot's plan {plan_on} times"
            )
        else:
            text = (
                f"the person's path came no closer than {demo_near:.1f} cells to the "
                f"{object_type}, the robot's plan {plan_near:.1f} cells"
            )
        said.append((size, text))
    return said


def _arm_contrast(scene: Scene, demo: np.ndarray, best: np.ndarray) -> list[tuple[float, str]]:
    """Closest approach of the cup to each object, horizontally and in height, in metres
    (scaled by 10 to weigh like grid cells), and the cup's mean tilt."""
    domain = domain_for(scene.kind)
    said = []
    for object_type in scene.object_types():
        for relation, words in (("xy_distance", "horizontally"), ("z_distance", "in height")):
            if object_type == "table" and relation == "xy_distance":
                continue  # the table is a plane: its centre means nothing (as in the grammar)
            spec = FeatureSpec(relation, object_type)
            demo_near, plan_near = (
                float(domain.state_features(scene, path, spec).min()) for path in (demo, best)
            )
            said.append(
                (
                    10 * abs(demo_near - plan_near),
                    f"the person's path came within {demo_near:.2f} m of the {object_type} "
                    f"{words}, the robot's plan within {plan_near:.2f} m",
                )
            )
    tilt = FeatureSpec("tilt", "z")
    demo_tilt, plan_tilt = (
        float(domain.state_features(scene, path, tilt).mean()) for path in (demo, best)
    )
    more = "more" if demo_tilt < plan_tilt else "less"
    said.append(
        (
            10 * abs(demo_tilt - plan_tilt),
            f"the person's path held the cup {more} upright (mean tilt {demo_tilt:.2f}, the "
            f"robot's plan {plan_tilt:.2f})",
        )
    )
    return said


def _mobile_contrast(scene: Scene, demo: np.ndarray, best: np.ndarray) -> list[tuple[float, str]]:
    """Closest horizontal approach of the robot's body and of its hand to each object, and
    the hand's height above the object there, in metres (scaled by 10 as for the arm)."""
    said = []
    for object_type in scene.object_types():
        (target,) = scene.positions_of(object_type)[:1]
        for part, words in ((slice(0, 3), "the robot"), (slice(3, 6), "the robot's hand")):
            demo_near, plan_near = (
                float(np.linalg.norm(path[:, part][:, :2] - target[:2], axis=-1).min())
                for path in (demo, best)
            )
            said.append(
                (
                    10 * abs(demo_near - plan_near),
                    f"in the person's path {words} came within {demo_near:.2f} m of the "
                    f"{object_type.replace('_', ' ')} horizontally, in the robot's plan within "
                    f"{plan_near:.2f} m",
                )
            )
        demo_height, plan_height = (
            float(path[np.argmin(np.linalg.norm(path[:, 3:5] - target[:2], axis=-1)), 5])
            - float(target[2])
            for path in (demo, best)
        )
        said.append(
            (
                10 * abs(demo_height - plan_height),
                f"the person's path held the hand {demo_height:.2f} m above the "
                f"{object_type.replace('_', ' ')} where it passed closest, the robot's plan "
                f"{plan_height:.2f} m",
            )
        )
    return said


def _closest_approach(states: np.ndarray, targets: np.ndarray) -> tuple[float, int]:
    """The smallest distance to any target and the number of states standing on one."""
    d = np.linalg.norm(states[:, None, :] - targets, axis=-1).min(axis=1)
    return float(d.min()), int((d < 0.5).sum())


def _known_names(known: tuple[FeatureSpec, ...]) -> set[str]:
    return {s.label if s.kind == CODE and s.label else s.name for s in known}


def rank_candidates(context: ProposeContext, prior: Prior) -> list[Ranked]:
    """Every new grammar candidate with its evidence, prior and posterior, best first."""
    scene = context.scene
    domain = domain_for(scene.kind)
    trajectories = domain.trajectory_set(scene)
    states = trajectories.states
    known_set = feature_matrix(domain, scene, states, context.known)
    known_demo = demo_feature_matrix(
        domain, scene, trajectories, known_set, context.demos, context.known
    )
    base = fit_maxent(known_set, known_demo, context.l2).log_likelihood
    taken = _known_names(context.known)
    rows = []
    for spec in candidates(scene):
        if spec.name in taken:
            continue
        column = feature_matrix(domain, scene, states, [spec])
        if np.ptp(column) < 1e-9 or _collinear(column[:, 0], known_set):
            continue
        demo_column = feature_matrix(domain, scene, context.demos, [spec])
        fit = fit_maxent(
            np.hstack([known_set, column]), np.hstack([known_demo, demo_column]), context.l2
        )
        rows.append((spec, domain.describe(spec), fit.log_likelihood - base))
    if not rows:
        return []
    words = contrast_in_words(scene, context.demos[context.contrast_demo], context.best)
    prompt = f"Task: {scene.task}\n{words}\nThe feature that explains what the person cared about:"
    evidence = np.array([gain for _, _, gain in rows])
    order = np.argsort(-evidence, kind="stable")
    shortlist = [i for i in order[:SHORTLIST] if evidence[i] >= evidence.max() - EVIDENCE_WINDOW]
    scored = prior.log_scores(prompt, [rows[i][1] for i in shortlist])
    prior_scores = np.full(len(rows), scored.min())
    prior_scores[shortlist] = scored
    log_prior = log_softmax(prior_scores)
    posterior = softmax(evidence + log_prior)
    ranked = [
        Ranked(spec, description, float(gain), float(lp), float(p))
        for (spec, description, gain), lp, p in zip(rows, log_prior, posterior, strict=True)
    ]
    return sorted(ranked, key=lambda r: -r.posterior)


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
    options = candidates(scene)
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
        entry = {"name": options[i].name, "description": descriptions[i]}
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
        "ranked": [
            {
                "name": r.spec.name,
                "evidence": round(r.evidence, 4),
                "log_prior": round(r.prior, 4),
                "posterior": round(r.posterior, 4),
            }
            for r in ranked[:BASIS_SIZE]
        ],
    }


def _collinear(column: np.ndarray, known: np.ndarray) -> bool:
    for j in range(known.shape[1]):
        other = known[:, j]
        if np.ptp(other) > 0 and abs(np.corrcoef(column, other)[0, 1]) > 0.9999:
            return True
    return False


@dataclass
class OfflineBackend:
    prior: Prior

    @property
    def identity(self) -> dict[str, Any]:
        return {
            "backend": "offline",
            "grammar": GRAMMAR_VERSION,
            "source": _source_digest(),
            "shortlist": [SHORTLIST, EVIDENCE_WINDOW],
            **self.prior.identity,
        }

    def complete(self, system: str, messages: list[dict[str, str]], context: Any) -> Reply:
        basis: dict[str, Any] = {}
        if isinstance(context, ProposeContext):
            ranked = rank_candidates(context, self.prior)
            basis = proposal_basis(context, ranked)
            if not ranked:
                text = "Every feature I can express is already in the reward."
            else:
                top = ranked[0]
                text = json.dumps(
                    {
                        "name": top.spec.name,
                        "description": top.description,
                        "confidence": round(top.posterior, 6),
                    }
                )
        elif isinstance(context, SynthesizeContext):
            text = self._code(context)
        elif isinstance(context, SceneOnlyContext):
            text = json.dumps({"features": scene_only_features(context, self.prior)})
        else:
            raise AlgaeError("offline backend: this query needs a propose or synthesize context")
        return Reply(
            text=text,
            stop_reason="end_turn",
            usage={"input_tokens": 0, "output_tokens": 0},
            basis=basis,
        )

    @staticmethod
    def _code(context: SynthesizeContext) -> str:
        try:
            spec = parse_name(context.name, "offline backend")
        except AlgaeError:
            return f"I can only write code for features of my grammar, not '{context.name}'."
        code = candidate_code(context.scene, spec, context.description.rstrip("."))
        if code is None:
            return f"I can only write code for features of my grammar, not '{context.name}'."
        return "```python\n" + code + "```"
