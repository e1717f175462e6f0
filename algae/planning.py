"""Planning over a trajectory set: the trajectory with the highest reward."""

from __future__ import annotations

import numpy as np


def best_index(set_features: np.ndarray, weights: np.ndarray) -> int:
    """Index of argmax_τ θᵀφ(τ); ties go to the lowest index, so the choice is deterministic."""
    return int(np.argmax(set_features @ weights))
