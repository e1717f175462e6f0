"""Planning over a trajectory set: the trajectory with the highest reward."""

from __future__ import annotations

import numpy as np


def best_index(
    set_features: np.ndarray, weights: np.ndarray, barred: np.ndarray | None = None
) -> int:
    """Index of argmax_τ θᵀφ(τ) over the set but the `barred` indices; ties go to the lowest
    index, so the choice is deterministic."""
    scores = set_features @ weights
    if barred is not None and len(barred):
        if len(barred) >= len(scores):
            raise ValueError("every trajectory of the set is barred from planning")
        scores = scores.copy()
        scores[barred] = -np.inf
    return int(np.argmax(scores))
