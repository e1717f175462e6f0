"""The simulated user: Boltzmann-rational demonstrations under the hidden true reward."""

from __future__ import annotations

import numpy as np
from scipy.special import softmax


def boltzmann_probabilities(true_rewards: np.ndarray, rationality: float) -> np.ndarray:
    """p(τ) ∝ exp(β · r̂(τ)) with r̂ the true reward min-max normalized over the set.

    Normalizing first makes β mean the same in every scene and domain: β = 20 makes the best
    trajectory e^20 times likelier than the worst, whatever the reward's units.
    """
    low, high = true_rewards.min(), true_rewards.max()
    span = high - low if high > low else 1.0
    return softmax(rationality * (true_rewards - low) / span)


def sample_demonstrations(
    true_rewards: np.ndarray, n: int, rationality: float, rng: np.random.Generator
) -> np.ndarray:
    """Indices of n independent demonstrations drawn from the Boltzmann distribution."""
    p = boltzmann_probabilities(true_rewards, rationality)
    return rng.choice(len(true_rewards), size=n, replace=True, p=p)
