"""Local refinement of a plan under a learned reward, beyond the sampled trajectory set.

Planning is the argmax over a scene's set; in a sampled set (the arm's) the best trajectory
for a reward may lie between the samples. Refinement starts from the argmax and searches
smooth deformations of it (the domain's `deformations`) with scipy's differential evolution,
which scores a whole population per generation: one batch of feature values per generation,
so that synthesized features pay the sandbox's start-up once per generation, not once per
trajectory (a gradient method would ask for one trajectory at a time). The start (coefficients
0) is in the first population, so the refined plan never scores below the argmax under the
learned reward. Domains without `deformations` (the grid's set is every walk) are left as
they are.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from algae.domains import domain_for
from algae.domains.base import Deformable, Scene
from algae.errors import AlgaeError
from algae.features.spec import FeatureSpec
from algae.features.values import feature_matrix

#: What an infeasible candidate (one that hits the table) scores, in the minimized objective.
_INFEASIBLE = 1e12


@dataclass(frozen=True)
class Refinement:
    """params.yaml `planning`: whether and how hard to refine plans."""

    generations: int = 15  # differential-evolution generations after the first population
    population: int = 6  # scipy's popsize: candidates per generation = population x dimensions
    amplitude: float = 0.3  # bound on each bump's coefficient (rad for the arm, m for Spot)
    waves: int = 2  # bumps of 1..waves half waves per coordinate

    @staticmethod
    def from_params(section: dict, where: str) -> Refinement | None:
        """None when `refine` is false; otherwise the settings, checked."""
        if not isinstance(section, dict):
            raise AlgaeError(f"{where}: planning should be a mapping with refine, generations, ...")
        try:
            if not isinstance(section.get("refine"), bool):
                raise ValueError("'refine' should be true or false")
            if not section["refine"]:
                return None
            made = Refinement(
                generations=int(section["generations"]),
                population=int(section["population"]),
                amplitude=float(section["amplitude"]),
                waves=int(section["waves"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise AlgaeError(
                f"{where}: planning needs refine, generations, population, amplitude, waves ({exc})"
            ) from None
        if min(made.generations, made.population, made.waves) < 1 or made.amplitude <= 0:
            raise AlgaeError(f"{where}: planning's numbers should be positive")
        return made


def refine(
    scene: Scene,
    features: Sequence[FeatureSpec],
    weights: np.ndarray,
    base: np.ndarray,
    settings: Refinement,
) -> np.ndarray:
    """The best deformation of `base` (horizon, state_dim) under θᵀφ, or `base` itself when
    nothing scores higher (or the domain has no deformations). Deterministic: a fixed seed."""
    domain = domain_for(scene.kind)
    if not isinstance(domain, Deformable):
        return base
    shape = (settings.waves, int(domain.deformed_coordinates))

    def candidates(x: np.ndarray):
        return domain.deformations(scene, base, x.reshape(len(x), *shape))

    def negative_reward(population: np.ndarray) -> np.ndarray:  # (dims, S) -> (S,)
        states, feasible = candidates(population.T)
        values = feature_matrix(domain, scene, states, features) @ weights
        return np.where(feasible, -values, _INFEASIBLE)

    dims = int(np.prod(shape))
    from scipy.optimize import differential_evolution  # here: 0.27 s to import

    result = differential_evolution(
        negative_reward,
        [(-settings.amplitude, settings.amplitude)] * dims,
        x0=np.zeros(dims),
        maxiter=settings.generations,
        popsize=settings.population,
        tol=0.0,
        seed=0,
        polish=False,
        vectorized=True,
        updating="deferred",
    )
    base_value = float(feature_matrix(domain, scene, base[None], features)[0] @ weights)
    if not np.isfinite(result.fun) or -result.fun <= base_value:
        return base
    states, feasible = candidates(result.x[None])
    return states[0] if feasible[0] else base
