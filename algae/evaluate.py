"""Scoring trajectories with the hidden true reward, normalized per scene."""

from __future__ import annotations

import numpy as np


def normalized_reward(true_rewards: np.ndarray, index: int) -> float:
    """(R*(τ) − R*(worst)) / (R*(best) − R*(worst)) over the scene's trajectory set.

    0 is the worst trajectory in the set and 1 the best; a scene where every trajectory scores
    the same gives 1.
    """
    low, high = float(true_rewards.min()), float(true_rewards.max())
    if high - low <= 1e-12 * max(1.0, abs(high)):
        return 1.0
    return float((true_rewards[index] - low) / (high - low))
