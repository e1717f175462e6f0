"""Who demonstrates: the simulated user drawing from the learner's own trajectory set, or one
who plans with an optimizer of their own (demos.demonstrator in params.yaml).

Drawn from the set (`set`), a demonstration is a Boltzmann choice among the very trajectories
the learner scores it against, under a reward linear in the learner's own features: MaxEnt IRL
is then exactly well specified, which no person's demonstrations are. The `planner` is a user
who is not the learner's model:

- On the grid, they act step by step: at each cell they pick a move with probability
  ∝ exp(β · Q(cell, move)), Q the best true reward still reachable after that move (the goal
  reached at the last move). Per-step noise is not a Boltzmann draw over whole walks: a slip
  early costs what it costs, and they do not plan around their own future slips.
- On the arm and the Spot, they plan over a continuous space: the best trajectory of the set
  under their reward, bent further by their own optimizer (differential evolution over smooth
  deformations, algae/refine.py), and then performed with human imprecision: among smooth
  random bends of that plan, they perform one with probability ∝ exp(β · its true reward).
  Their demonstrations are never members of the learner's set.

β is demos.rationality and the true reward is scaled to [0, 1] over the scene's set in both, as
for the set's draw, so one β means the same care for every demonstrator. Oracle code: it reads
the hidden reward.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from algae.domains import domain_for
from algae.domains.base import Deformable, Scene, TrajectorySet
from algae.domains.grid import MOVES
from algae.errors import AlgaeError
from algae.features.spec import FeatureSpec
from algae.features.values import feature_matrix
from algae.irl import softmax
from algae.refine import Refinement, refine
from algae.user.demos import sample_demonstrations

DEMONSTRATORS = ("set", "planner")
#: How many smooth random bends of their own plan the planner chooses among per demonstration.
BENDS = 200

Reward = Sequence[tuple[FeatureSpec, float]]


def demonstrator_of(params: dict, where: object) -> str:
    """params.yaml `demos.demonstrator`, checked."""
    value = params.get("demos.demonstrator")
    if value not in DEMONSTRATORS:
        raise AlgaeError(
            f"{where}: field 'demos.demonstrator' is {value!r}, expected one of "
            f"{', '.join(DEMONSTRATORS)}"
        )
    return str(value)


def demonstrations(
    demonstrator: str,
    scene: Scene,
    trajectories: TrajectorySet,
    set_rewards: np.ndarray,
    true_reward: Reward,
    n: int,
    rationality: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """n demonstrations (n, horizon, state length) in `scene` by the chosen demonstrator;
    `set_rewards` is the true reward of each trajectory of the scene's set."""
    if demonstrator not in DEMONSTRATORS:
        raise AlgaeError(
            f"demos.demonstrator is '{demonstrator}', expected one of {', '.join(DEMONSTRATORS)}"
        )
    if demonstrator == "set":
        return trajectories.states[sample_demonstrations(set_rewards, n, rationality, rng)]
    specs = [spec for spec, _ in true_reward]
    weights = np.array([w for _, w in true_reward], dtype=float)
    low, high = float(set_rewards.min()), float(set_rewards.max())
    scale = rationality / (high - low if high > low else 1.0)
    if isinstance(domain_for(scene.kind), Deformable):
        best = trajectories.states[int(np.argmax(set_rewards))]
        plan = refine(scene, specs, weights, best, Refinement())
        return np.stack([_performed(scene, specs, weights, plan, scale, rng) for _ in range(n)])
    return _walks(scene, specs, weights, scale, n, rng)


def _performed(
    scene: Scene,
    specs: Sequence[FeatureSpec],
    weights: np.ndarray,
    plan: np.ndarray,
    scale: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """One performance of `plan`: among BENDS smooth random bends of it (each coefficient
    uniform within the refinement's own amplitude), one chosen with probability
    ∝ exp(scale · true reward); bends that hit an obstacle are not performed."""
    domain = domain_for(scene.kind)
    assert isinstance(domain, Deformable)
    settings = Refinement()
    shape = (BENDS, settings.waves, int(domain.deformed_coordinates))
    for amplitude in settings.amplitude * 0.5 ** np.arange(4):  # tighter where none clears
        bent, feasible = domain.deformations(scene, plan, rng.uniform(-amplitude, amplitude, shape))
        if feasible.any():
            bent = bent[feasible]
            rewards = feature_matrix(domain, scene, bent, specs) @ weights
            return bent[rng.choice(len(bent), p=softmax(scale * rewards))]
    raise AlgaeError(
        f"scene {scene.domain}/{scene.scenario}/{scene.scene_id}: no bend of the planner's plan "
        f"clears the obstacles, down to {amplitude:g} a coordinate"
    )


def _walks(
    scene: Scene,
    specs: Sequence[FeatureSpec],
    weights: np.ndarray,
    scale: float,
    n: int,
    rng: np.random.Generator,
) -> np.ndarray:
    """n walks on the grid, move by move: p(move) ∝ exp(scale · Q), Q the move's state reward
    plus the best total still reachable from where it lands, with the goal at the last move.
    The table of those best totals is the scene's, made once for every walk."""
    layout = scene.layout
    width, height, moves = (int(layout[k]) for k in ("width", "height", "moves"))
    domain = domain_for(scene.kind)
    cells = np.array([(x, y) for y in range(height) for x in range(width)], dtype=float)
    per_cell = feature_matrix(domain, scene, cells[:, None, :], specs) @ weights
    reward = per_cell.reshape(height, width)
    goal = tuple(int(v) for v in scene.goal)
    # best[t][y, x]: the best reward of the cells still to come after standing at (x, y) at t
    best = [np.full((height, width), -np.inf) for _ in range(moves + 1)]
    best[moves][goal[1], goal[0]] = 0.0
    for t in range(moves - 1, -1, -1):
        for y in range(height):
            for x in range(width):
                values = _move_values(reward, best[t + 1], x, y)
                best[t][y, x] = max(values.values(), default=-np.inf)
    start = (int(scene.start[0]), int(scene.start[1]))
    if not np.isfinite(best[0][start[1], start[0]]):
        raise AlgaeError(
            f"scene {scene.domain}/{scene.scenario}/{scene.scene_id}: no walk of {moves} moves "
            "reaches the goal"
        )
    return np.stack([_walk(reward, best, start, scale, rng) for _ in range(n)])


def _walk(
    reward: np.ndarray,
    best: list[np.ndarray],
    start: tuple[int, int],
    scale: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """One walk from `start`, each move drawn by its Q (see _walks)."""
    x, y = start
    walk = [(x, y)]
    for t in range(len(best) - 1):
        values = _move_values(reward, best[t + 1], x, y)
        options = [m for m, v in values.items() if np.isfinite(v)]
        p = softmax(scale * np.array([values[m] for m in options]))
        x, y = options[int(rng.choice(len(options), p=p))]
        walk.append((x, y))
    return np.array(walk, dtype=float)


def _move_values(
    reward: np.ndarray, after: np.ndarray, x: int, y: int
) -> dict[tuple[int, int], float]:
    """Per reachable neighbouring cell: its reward plus the best still to come from it."""
    height, width = reward.shape
    out = {}
    for dx, dy in MOVES:
        nx, ny = x + int(dx), y + int(dy)
        if 0 <= nx < width and 0 <= ny < height:
            out[(nx, ny)] = float(reward[ny, nx] + after[ny, nx])
    return out
