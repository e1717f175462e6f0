import numpy as np
import pytest
from scipy.special import logsumexp

from algae.domains.base import Scene, SceneObject
from algae.domains.grid import GridDomain
from algae.features.spec import FeatureSpec
from algae.features.values import feature_matrix
from algae.irl import fit_maxent, log_likelihood, log_partition
from algae.user.benchmark import load_benchmark
from algae.user.oracle import sample_scenes


def brute_force_walks(width, height, moves, start, goal):
    """Every walk by explicit recursion, independent of the vectorized enumeration."""
    out = []

    def extend(path):
        if len(path) == moves + 1:
            if path[-1] == goal:
                out.append(list(path))
            return
        x, y = path[-1]
        for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            if 0 <= x + dx < width and 0 <= y + dy < height:
                extend([*path, (x + dx, y + dy)])

    extend([start])
    return np.array(out, dtype=float)


def grid_scene(size, moves, start, goal, stove):
    """A training scene with one stove, built directly (no scene spec)."""
    return Scene(
        kind="grid",
        domain="Tiny",
        scenario="T",
        scene_id="train",
        split="train",
        task="t",
        start=start,
        goal=goal,
        objects=(SceneObject("stove", "red", stove),),
        layout={"width": size, "height": size, "moves": moves},
    )


def tiny_scene():
    return grid_scene(3, 6, (0.0, 0.0), (2.0, 2.0), (1.0, 1.0))


SPECS = [FeatureSpec("distance", "goal"), FeatureSpec("proximity", "stove", 1.5)]


def tiny_features():
    scene = tiny_scene()
    domain = GridDomain()
    walks = domain.trajectory_set(scene).states
    return scene, walks, feature_matrix(domain, scene, walks, SPECS)


def test_enumeration_matches_brute_force_recursion():
    _scene, walks, _ = tiny_features()
    brute = brute_force_walks(3, 3, 6, (0, 0), (2, 2))
    as_set = lambda a: {tuple(map(tuple, w)) for w in a}  # noqa: E731
    assert len(walks) == len(brute)
    assert as_set(walks) == as_set(brute)


def test_partition_function_against_brute_force_sum():
    scene, _walks, phi = tiny_features()
    theta = np.array([-0.7, -1.3])
    domain = GridDomain()
    brute = 0.0
    for walk in brute_force_walks(3, 3, 6, (0, 0), (2, 2)):
        counts = [domain.state_features(scene, walk[None], s)[0].sum() for s in SPECS]
        brute += np.exp(theta @ np.array(counts))
    assert log_partition(phi, theta) == pytest.approx(np.log(brute), rel=1e-12)


def test_gradient_matches_finite_differences():
    _, _, phi = tiny_features()
    demos = phi[[0, 3, 7]]
    theta = np.array([0.4, -0.9])
    _, grad = log_likelihood(theta, phi, demos, l2=0.3)
    h = 1e-6
    numeric = [
        (
            log_likelihood(theta + h * e, phi, demos, 0.3)[0]
            - log_likelihood(theta - h * e, phi, demos, 0.3)[0]
        )
        / (2 * h)
        for e in np.eye(2)
    ]
    np.testing.assert_allclose(grad, numeric, rtol=1e-6, atol=1e-6)


def test_log_likelihood_is_normalized():
    _, _, phi = tiny_features()
    theta = np.array([0.2, -0.5])
    each = [log_likelihood(theta, phi, phi[[i]])[0] for i in range(len(phi))]
    assert logsumexp(each) == pytest.approx(0.0, abs=1e-12)


def test_recovers_known_weights_within_sampling_error():
    """With N demos the MLE's covariance is (N · Cov_θ[φ])⁻¹; check a 4-sigma Mahalanobis bound."""
    scene = grid_scene(5, 8, (0.0, 2.0), (4.0, 2.0), (2.0, 2.0))
    domain = GridDomain()
    phi = feature_matrix(domain, scene, domain.trajectory_set(scene).states, SPECS)
    theta_true = np.array([-0.4, -1.0])
    p = np.exp(phi @ theta_true - logsumexp(phi @ theta_true))
    n = 4000
    demos = phi[np.random.default_rng(0).choice(len(phi), size=n, p=p)]
    fit = fit_maxent(phi, demos, l2=0.0)
    mean = p @ phi
    fisher = n * ((phi - mean).T * p) @ (phi - mean)
    error = fit.weights - theta_true
    mahalanobis_sq = error @ fisher @ error
    # chi-square with 2 degrees of freedom: P(> 18.4) ≈ 1e-4.
    assert fit.converged
    assert mahalanobis_sq < 18.4


def test_constant_feature_gets_zero_weight():
    _, _, phi = tiny_features()
    with_constant = np.column_stack([phi, np.full(len(phi), 3.0)])
    fit = fit_maxent(with_constant, with_constant[[1, 2]], l2=0.1)
    assert fit.weights[2] == 0.0
    assert np.all(np.isfinite(fit.weights))


def test_regularization_shrinks_weights():
    _, _, phi = tiny_features()
    demos = phi[[0]]
    loose, tight = fit_maxent(phi, demos, 0.01), fit_maxent(phi, demos, 10.0)
    assert np.linalg.norm(tight.weights) < np.linalg.norm(loose.weights)


def test_a_feature_that_is_not_finite_over_the_set_is_refused_by_name():
    from pathlib import Path

    from algae.errors import AlgaeError

    spec_file = Path(__file__).resolve().parents[1] / "scenes" / "gridrobot_stove.yaml"
    scene = sample_scenes(load_benchmark(spec_file), 0, 0)[0]
    domain = GridDomain()
    states = domain.trajectory_set(scene).states.copy()
    states[0, 0, 0] = np.inf
    with pytest.raises(AlgaeError, match=r"distance\(goal\) are not finite"):
        feature_matrix(domain, scene, states, [FeatureSpec("distance", "goal")])


def test_the_likelihood_is_its_definition_to_the_last_bit():
    """scenes_log_likelihood exponentiates each set's scores once for both the partition
    function and p(τ | θ): the numbers must be those of logsumexp and softmax exactly (a fit
    is compared between runs byte for byte)."""
    from algae.irl import logsumexp, scenes_log_likelihood, softmax

    rng = np.random.default_rng(7)
    scenes = [(rng.normal(size=(200, 3)) * 5, rng.normal(size=(3, 3))) for _ in range(2)]
    theta = rng.normal(size=3)
    value, grad = scenes_log_likelihood(theta, scenes, 0.1)
    want_value, want_grad = 0.0, 0.0
    for set_phi, demo_phi in scenes:
        scores = set_phi @ theta
        n = demo_phi.shape[0]
        want_value = want_value + (demo_phi.sum(0) @ theta - n * logsumexp(scores))
        want_grad = want_grad + (demo_phi.sum(0) - n * (softmax(scores) @ set_phi))
    assert value == float(want_value - 0.5 * 0.1 * theta @ theta)
    np.testing.assert_array_equal(grad, want_grad - 0.1 * theta)
