"""The ALGAE iteration rule: when the optimized trajectory explains the demonstrations."""

from __future__ import annotations

import zlib

import numpy as np


def contrast_demo(n_demos: int, seed: int, iteration: int, scenario: str) -> int:
    """The demonstration τ_H ~ D that this iteration contrasts against (Algorithm 1).

    Drawn from its own seeded stream, so that validation and the language-model query of an
    iteration look at the same demonstration and a rerun picks it again.
    """
    rng = np.random.default_rng([seed, iteration, zlib.crc32(scenario.encode())])
    return int(rng.integers(n_demos))


def oracle_distance(set_true: np.ndarray, optimized: np.ndarray, demo: np.ndarray) -> float:
    """‖φ*(τ_opt) − φ*(τ_H)‖ with each true feature min-max scaled over the trajectory set.

    The paper compares raw true-feature counts; scaling each feature to [0, 1] over the set
    first lets one epsilon serve every domain and feature unit.
    """
    low, high = set_true.min(0), set_true.max(0)
    span = np.where(high > low, high - low, 1.0)
    return float(np.linalg.norm((optimized - demo) / span))
