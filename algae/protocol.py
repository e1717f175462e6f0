"""The rules of the exchange between the learner and the simulated user, which both sides
follow and neither owns: each run's random streams, which demonstration an iteration contrasts
against, which trajectories of a set a plan may not be, and the shape of a verdict.

It sits below both (it imports only the domains), so that the learner's packages and the
simulated user's (algae/user) can share these rules without importing each other; the
import-linter contracts in pyproject.toml keep it so.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from algae.domains.base import TrajectorySet


def run_stream(
    seed: int, domain: str, scenario: str, purpose: int, round_: int = 0
) -> np.random.Generator:
    """A run's random stream for one purpose (1 the simulated user's demonstrations, 2 the
    learner's candidate query scenes, 3 the user's answers) and, for the queries, one round of
    asking (0 the first), apart from every other and from the one that samples the scenario's
    scenes."""
    entropy = [seed, purpose, zlib.crc32(f"{domain}/{scenario}".encode())]
    return np.random.default_rng(entropy + ([round_] if round_ else []))


def contrast_demo(n_demos: int, seed: int, iteration: int, scenario: str) -> int:
    """The demonstration τ_H ~ D that this iteration contrasts against (Algorithm 1).

    Drawn from its own seeded stream, so that validation and the language-model query of an
    iteration look at the same demonstration and a rerun picks it again.
    """
    rng = np.random.default_rng([seed, iteration, zlib.crc32(scenario.encode())])
    return int(rng.integers(n_demos))


def chosen_iteration(checks: Sequence[tuple[bool, float]]) -> int:
    """The iteration whose reward the loop hands over, from the user's verdicts on iterations
    0..K, each (passed, its validation statistic: smaller is closer to the
    demonstrations): the last where a
    plan validated (the loop stops there and later iterations keep its reward), else the one
    whose plan the user judged closest to their own, the latest of equals. A feature that made
    the plan worse in the user's eyes is not handed over for being added last: a person who
    rejected every plan can still say which was least wrong."""
    if not checks:
        raise ValueError("chosen_iteration: no iterations")
    if any(passed for passed, _ in checks):
        return len(checks) - 1
    closest = min(statistic for _, statistic in checks)
    return max(k for k, (_, statistic) in enumerate(checks) if statistic <= closest)


def planner_barred(trajectories: TrajectorySet, demos: np.ndarray | None) -> np.ndarray:
    """Indices of the set the planner may not return: the demonstrations' own, in a sampled set."""
    if demos is None or trajectories.exact:
        return np.zeros(0, dtype=int)
    members = [trajectories.index_of(d) for d in demos]
    return np.array(sorted({i for i in members if i >= 0}), dtype=int)


@dataclass(frozen=True)
class Validation:
    """A verdict on a plan: the demonstration it was compared with (-1: none, or all), the
    statistic the mode computes and whether it passed."""

    demo_id: int
    distance: float
    passed: bool
