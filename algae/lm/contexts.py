"""What a query carries to a backend beside its prompt: the learner-visible inputs it was made
from, and a digest of them that keys the response cache.

A network backend reads only the prompt; the offline backend computes its answer from these
(algae/features/ranking.py), so they hold no hidden reward."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from algae.domains.base import Scene
from algae.features.candidates import Training
from algae.features.spec import FeatureSpec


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
    #: demonstrations given in other scenes (a user asked where the evidence tied): they count
    #: in the evidence; the contrast stays the training scene's
    more: tuple[tuple[Scene, np.ndarray], ...] = ()

    def digest(self) -> str:
        known = [s.to_json() for s in self.known]
        more = [part for scene, demos in self.more for part in (scene.to_json(), demos)]
        return _digest(
            "propose",
            self.scene.to_json(),
            self.demos,
            self.contrast_demo,
            self.best,
            known,
            self.l2,
            *more,
        )

    @property
    def training(self) -> Training:
        """The demonstrations, and the plan as one the user rejected: propose is asked only
        after the user judged the plan worse than their demonstrations."""
        return Training.of([(self.scene, self.demos), *self.more], rejected=self.best[None])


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
