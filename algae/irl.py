"""Maximum-entropy IRL over a trajectory set: p(τ | θ) ∝ exp(θᵀφ(τ)).

Over a set T the log-likelihood of demonstrations D is
    L(θ) = Σ_{τ∈D} θᵀφ(τ) − |D| log Σ_{τ'∈T} exp(θᵀφ(τ')) − λ/2 ‖θ‖²,
concave in θ, so a quasi-Newton method finds the optimum. Where T is every feasible trajectory
(the grid) the partition function is exact; where T is a sample it is the sampled estimate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize
from scipy.special import logsumexp, softmax


@dataclass(frozen=True)
class IrlFit:
    """Learned weights in the features' own units, and how the optimizer ended."""

    weights: np.ndarray
    log_likelihood: float
    converged: bool
    iterations: int


def log_partition(set_features: np.ndarray, theta: np.ndarray) -> float:
    """log Σ_τ exp(θᵀφ(τ)) over the set, computed stably."""
    return float(logsumexp(set_features @ theta))


def log_likelihood(
    theta: np.ndarray, set_features: np.ndarray, demo_features: np.ndarray, l2: float = 0.0
) -> tuple[float, np.ndarray]:
    """The penalized log-likelihood of the demonstrations and its gradient in θ."""
    scores = set_features @ theta
    n = demo_features.shape[0]
    value = float(demo_features.sum(0) @ theta - n * logsumexp(scores) - 0.5 * l2 * theta @ theta)
    expected = softmax(scores) @ set_features
    grad = demo_features.sum(0) - n * expected - l2 * theta
    return value, grad


def fit_maxent(set_features: np.ndarray, demo_features: np.ndarray, l2: float) -> IrlFit:
    """Maximize the penalized log-likelihood with L-BFGS.

    Features are standardized over the set before fitting so that the L2 penalty treats every
    feature alike whatever its units (a distance summed over 9 steps vs a 0/1 indicator); the
    weights are mapped back to raw units. A feature constant over the set cannot be told apart
    from the partition function and gets weight 0.
    """
    mean = set_features.mean(0)
    scale = set_features.std(0)
    varying = scale > 1e-12 * np.maximum(1.0, np.abs(mean))
    weights = np.zeros(set_features.shape[1])
    if not varying.any():
        value, _ = log_likelihood(weights, set_features, demo_features)
        return IrlFit(weights, value, True, 0)
    z_set = (set_features[:, varying] - mean[varying]) / scale[varying]
    z_demo = (demo_features[:, varying] - mean[varying]) / scale[varying]

    def negative(theta: np.ndarray) -> tuple[float, np.ndarray]:
        value, grad = log_likelihood(theta, z_set, z_demo, l2)
        return -value, -grad

    result = minimize(
        negative,
        np.zeros(int(varying.sum())),
        jac=True,
        method="L-BFGS-B",
        options={"maxiter": 1000, "gtol": 1e-9, "ftol": 1e-13},
    )
    weights[varying] = result.x / scale[varying]
    value, _ = log_likelihood(weights, set_features, demo_features)
    # L-BFGS may stop "abnormally" on its strict tolerances at the optimum itself; judge
    # convergence by the penalized gradient instead (per demonstration, standardized units).
    _, grad = negative(result.x)
    converged = bool(np.linalg.norm(grad) <= 1e-5 * max(1, demo_features.shape[0]))
    return IrlFit(weights, value, converged, int(result.nit))
