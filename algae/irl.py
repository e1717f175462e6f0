"""Maximum-entropy IRL over a trajectory set: p(τ | θ) ∝ exp(θᵀφ(τ)).

Over a set T the log-likelihood of demonstrations D is
    L(θ) = Σ_{τ∈D} θᵀφ(τ) − |D| log Σ_{τ'∈T} exp(θᵀφ(τ')) − λ/2 ‖θ‖²,
concave in θ, so a quasi-Newton method finds the optimum. Where T is every feasible trajectory
(the grid) the partition function is exact; where T is a sample it is the sampled estimate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


def _normalizer(scores: np.ndarray) -> tuple[float, np.ndarray, float]:
    """The largest score, exp(scores - it) and their sum: what logsumexp, softmax and the
    likelihood's terms are made of, exponentiated once."""
    top = float(scores.max())
    weights = np.exp(scores - top)
    return top, weights, weights.sum()


def logsumexp(scores: np.ndarray) -> float:
    """log Σ exp(scores) of a vector, stably (scipy's general one costs ~30x more per call,
    and a candidate search makes tens of thousands of calls)."""
    top, _, total = _normalizer(scores)
    return top + float(np.log(total))


def softmax(scores: np.ndarray) -> np.ndarray:
    _, weights, total = _normalizer(scores)
    return weights / total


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
    return scenes_log_likelihood(theta, [(set_features, demo_features)], l2)


#: Demonstrations given in several scenes: per scene, (the set's Φ, the demonstrations' Φ), over
#: the same features. Each scene has its own partition function.
Scenes = Sequence[tuple[np.ndarray, np.ndarray]]


def stacked_sets(scenes: Scenes) -> np.ndarray:
    """The sets' part of every scene (Φ matrices, or one feature's columns) as one array: the
    one scene's own array where there is one, so that the common case copies nothing."""
    sets = [set_part for set_part, _ in scenes]
    return sets[0] if len(sets) == 1 else np.concatenate(sets)


def scenes_log_likelihood(theta: np.ndarray, scenes: Scenes, l2: float = 0.0):
    """Σ over scenes of the demonstrations' log-likelihood in their own scene's set, penalized,
    and its gradient in θ."""
    value, grad, _ = _likelihood_terms(theta, _with_totals(scenes), l2)
    return value, grad


#: Per scene: the set's Φ, the demonstrations' feature totals and their number, which is all
#: the likelihood reads of the demonstrations (made once per fit, not once per step).
Totals = list[tuple[np.ndarray, np.ndarray, int]]


def _with_totals(scenes: Scenes) -> Totals:
    return [(set_part, demo_part.sum(0), demo_part.shape[0]) for set_part, demo_part in scenes]


def _likelihood_terms(
    theta: np.ndarray, scenes: Totals, l2: float
) -> tuple[float, np.ndarray, list[tuple[np.ndarray, np.ndarray]]]:
    """scenes_log_likelihood, and per scene p(τ | θ) over its set with the features' mean
    under it, which Newton's Hessian at θ is made of. Each scene's scores are exponentiated
    once for both the partition function and p (_normalizer, as logsumexp and softmax: the
    same numbers), at half the cost (a candidate search calls this ~10⁶ times)."""
    value, grad = 0.0, np.zeros_like(theta)
    under_theta = []
    for set_features, demo_total, n in scenes:
        top, weights, total = _normalizer(set_features @ theta)
        p = weights / total
        mean = p @ set_features
        value = value + (demo_total @ theta - n * (top + float(np.log(total))))
        grad = grad + (demo_total - n * mean)
        under_theta.append((p, mean))
    return float(value - 0.5 * l2 * theta @ theta), grad - l2 * theta, under_theta


def fit_maxent(set_features: np.ndarray, demo_features: np.ndarray, l2: float) -> IrlFit:
    """Maximize the penalized log-likelihood of demonstrations in one scene's set."""
    return fit_maxent_scenes([(set_features, demo_features)], l2)


@dataclass(frozen=True)
class Standardized:
    """The features standardized over the sets of every scene (all scenes' together), so that
    the L2 penalty treats every feature alike whatever its units (a distance summed over 9
    steps vs a 0/1 indicator). It depends on the sets alone, so the fits of a held-out
    search, which differ only in the demonstrations they keep, share one."""

    mean: np.ndarray
    scale: np.ndarray
    #: the features that vary over the sets; one constant there cannot be told apart from
    #: the partition functions and gets weight 0
    varying: np.ndarray
    #: per scene, its set's varying features standardized
    z_sets: tuple[np.ndarray, ...]

    @staticmethod
    def of(scenes: Scenes) -> Standardized:
        every_set = stacked_sets(scenes)
        mean = every_set.mean(0)
        scale = every_set.std(0)
        varying = scale > 1e-12 * np.maximum(1.0, np.abs(mean))
        z_sets = (
            tuple(
                (set_features[:, varying] - mean[varying]) / scale[varying]
                for set_features, _ in scenes
            )
            if varying.any()
            else ()
        )
        return Standardized(mean, scale, varying, z_sets)

    def demos(self, demo_features: np.ndarray) -> np.ndarray:
        """The demonstrations' varying features in the sets' standard units."""
        varying = self.varying
        return (demo_features[:, varying] - self.mean[varying]) / self.scale[varying]


def fit_maxent_scenes(scenes: Scenes, l2: float, standard: Standardized | None = None) -> IrlFit:
    """Maximize the penalized log-likelihood over every scene's demonstrations: Newton steps
    for a few features, else L-BFGS, on the features standardized over the sets
    (`standard`, made here unless the caller has it for these sets); the weights are mapped
    back to raw units."""
    standard = standard if standard is not None else Standardized.of(scenes)
    varying = standard.varying
    weights = np.zeros(len(varying))
    n = sum(demo_features.shape[0] for _, demo_features in scenes)
    if not varying.any():
        value, _ = scenes_log_likelihood(weights, scenes)
        return IrlFit(weights, value, True, 0)
    z_scenes = [
        (z_set, standard.demos(demo_features))
        for z_set, (_, demo_features) in zip(standard.z_sets, scenes, strict=True)
    ]

    found = _newton(z_scenes, l2) if int(varying.sum()) <= NEWTON_FEATURES else None
    if found is None:
        theta, iterations = _lbfgs(z_scenes, l2)
        _, grad = scenes_log_likelihood(theta, z_scenes, l2)
    else:
        theta, iterations, grad = found
    weights[varying] = theta / standard.scale[varying]
    value, _ = scenes_log_likelihood(weights, scenes)
    # judge convergence by the penalized gradient (per demonstration, standardized units)
    converged = bool(_length(grad) <= 1e-5 * max(1, n))
    return IrlFit(weights, value, converged, iterations)


def _length(vector: np.ndarray) -> float:
    """The Euclidean norm of a vector: np.linalg.norm's own sqrt(x · x) for a vector, without
    its checks, which cost more than the product at the sizes of a fit's gradient."""
    return math.sqrt(float(vector @ vector))


#: Up to this many features the fit takes Newton steps (the Hessian is small); beyond, L-BFGS.
NEWTON_FEATURES = 32


def _newton(z_scenes: Scenes, l2: float) -> tuple[np.ndarray, int, np.ndarray] | None:
    """Damped Newton on the concave penalized log-likelihood: the Hessian is minus the sum over
    scenes of the demonstrations' count times the features' covariance under p(τ | θ) in that
    scene, minus l2. A candidate search fits thousands of small models, where this is several
    times faster than L-BFGS. Returns θ, the iterations and the gradient at θ; None where it
    does not converge (a flat direction with l2 = 0): L-BFGS takes over."""
    n = sum(z_demo.shape[0] for _, z_demo in z_scenes)
    k = z_scenes[0][0].shape[1]
    theta = np.zeros(k)
    ridge = (l2 + 1e-12) * np.eye(k)
    totals = _with_totals(z_scenes)
    value, grad, under_theta = _likelihood_terms(theta, totals, l2)
    for iteration in range(1, 101):
        hessian = np.zeros((k, k))
        for (z_set, _, count), (p, mean) in zip(totals, under_theta, strict=True):
            covariance = (z_set * p[:, None]).T @ z_set - mean[:, None] * mean[None, :]
            hessian = hessian + count * covariance
        hessian = hessian + ridge
        try:
            step = np.linalg.solve(hessian, grad)
        except np.linalg.LinAlgError:
            return None
        size = 1.0
        while size > 1e-10:
            trial = theta + size * step
            trial_value, trial_grad, trial_terms = _likelihood_terms(trial, totals, l2)
            if trial_value >= value - 1e-12:
                break
            size *= 0.5
        else:
            return None
        theta, value, grad, under_theta = trial, trial_value, trial_grad, trial_terms
        if _length(grad) <= 1e-9 * max(1, n):
            return theta, iteration, grad
    return None


def _lbfgs(z_scenes: Scenes, l2: float) -> tuple[np.ndarray, int]:
    def negative(theta: np.ndarray) -> tuple[float, np.ndarray]:
        value, grad = scenes_log_likelihood(theta, z_scenes, l2)
        return -value, -grad

    from scipy.optimize import minimize  # imported here: ~0.27 s, most stages never call it

    result = minimize(
        negative,
        np.zeros(z_scenes[0][0].shape[1]),
        jac=True,
        method="L-BFGS-B",
        options={"maxiter": 1000, "gtol": 1e-9, "ftol": 1e-13},
    )
    return result.x, int(result.nit)
