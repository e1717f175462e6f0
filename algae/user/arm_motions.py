"""A simulated person guiding (or teleoperating) the JACO, for recordings that move as people
do and not as the learner's sampler does.

The learner samples joint-space paths (straight lines in joint space bent by half-sine bumps,
algae/domains/jaco_states.py) and, in the benchmark, its simulated user picks among those very
paths. A person moving the arm by hand or at a teleoperation interface does neither. They
steer the hand in task space,
along a smooth path through a few places they choose on the way (via points), speeding up and
slowing down as hands do (minimum-jerk timing), sometimes stopping for a moment, and with
whatever arm configuration the inverse kinematics lands in (guiding the arm by the hand, the
wrist follows the joints; a teleoperator may instead hold the cup's orientation: `hold`).
What they care about decides the via points, and nothing else: this module holds that
preference as its own cost over the hand's path, written here in metres and never in
the learner's feature vocabulary, and no file it writes says what it is.

Everything is in the world frame of algae.domains (the base at BASE_POSITION); the recording's
writer moves objects into the base frame, as a recording's authors would give them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import least_squares

from algae.domains.jaco_kinematics import forward_kinematics, load_chain
from algae.recordings import path_length

#: A person's cost of a hand path (n, 3), world frame, metres: what their choices minimise
#: beside the effort of a longer path.
PathCost = Callable[[np.ndarray], float]

#: Which of forward_kinematics' frames is the end effector the learner's features read
#: (link 7's, as in the state vector).
HAND = 6


@dataclass(frozen=True)
class PersonPreference:
    """What the simulated person cares about: `cost` over the hand's path, in units of metres
    of extra path the person would walk the hand to avoid one unit of it."""

    said: str  # the preference in the person's words (for the example's check)
    cost: PathCost


def keep_horizontally_clear(centre: np.ndarray, radius: float) -> PathCost:
    """Penalise the hand passing over or beside `centre` closer than `radius` horizontally:
    the mean over the path of how far inside that circle it is."""
    centre = np.asarray(centre, dtype=float)

    def cost(path: np.ndarray) -> float:
        inside = np.maximum(0.0, radius - np.linalg.norm(path[:, :2] - centre[:2], axis=1))
        return float(inside.mean())

    return cost


def keep_low(surface_z: float) -> PathCost:
    """Penalise height above a surface: the mean height of the hand over it."""

    def cost(path: np.ndarray) -> float:
        return float(np.mean(path[:, 2] - surface_z))

    return cost


def keep_away(centre: np.ndarray, radius: float) -> PathCost:
    """Penalise the hand coming within `radius` of `centre` in 3D."""
    centre = np.asarray(centre, dtype=float)

    def cost(path: np.ndarray) -> float:
        return float(np.maximum(0.0, radius - np.linalg.norm(path - centre, axis=1)).mean())

    return cost


@dataclass(frozen=True)
class Workspace:
    """Where the person may steer the hand: a box (world frame); and the height no part of
    the arm may go below (the table top, with a margin): the arm cannot pass through it."""

    low: np.ndarray  # (3,)
    high: np.ndarray  # (3,)
    floor: float = -np.inf


def clear_of(q: np.ndarray, floor: float) -> bool:
    """Whether every link from the second on, and the hand, stays above `floor` at pose q."""
    positions, _ = forward_kinematics(q[None])
    return bool(positions[0, 1:, 2].min() >= floor)


def smooth_path(points: np.ndarray, samples: int) -> np.ndarray:
    """A smooth curve through `points` (k, 3) in order, at `samples` places spaced along it by
    minimum-jerk timing (s = 10t^3 - 15t^4 + 6t^5: at rest at both ends, fastest midway)."""
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    points = points[np.concatenate([[True], steps > 1e-9])]  # a point twice is one point
    if len(points) < 2:
        return np.repeat(points, samples, axis=0)
    t = np.linspace(0.0, 1.0, samples)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    if len(points) == 2:
        return points[0] + (points[1] - points[0]) * s[:, None]
    chord = path_length(points)
    return CubicSpline(chord / chord[-1], points, axis=0, bc_type="natural")(s)


def chosen_hand_path(
    start: np.ndarray,
    goal: np.ndarray,
    preference: PersonPreference,
    workspace: Workspace,
    rng: np.random.Generator,
    candidates: int = 500,
    care: float = 8.0,
    choosiness: float = 40.0,
    samples: int = 60,
) -> np.ndarray:
    """The path (samples, 3) a person steers the hand along: among `candidates` routes through
    one or two via points scattered about the straight line, one drawn with probability
    exp(-choosiness (length + care * preference cost)), so a person mostly but not always takes
    the route they like best."""
    routes, scores = [], []
    line = goal - start
    for _ in range(candidates):
        vias = int(rng.integers(1, 3))
        at = np.sort(rng.uniform(0.2, 0.8, vias))
        spread = rng.normal(0.0, 1.0, (vias, 3)) * np.array([0.3, 0.3, 0.2])
        middle = np.clip(start + at[:, None] * line + spread, workspace.low, workspace.high)
        path = smooth_path(np.vstack([start, middle, goal]), samples)
        if np.any(path < workspace.low - 1e-9) or np.any(path > workspace.high + 1e-9):
            continue
        routes.append(path)
        scores.append(path_length(path)[-1] + care * preference.cost(path))
    if not routes:
        raise ValueError("no route stays within the workspace")
    score = np.array(scores)
    p = np.exp(-choosiness * (score - score.min()))
    return routes[int(rng.choice(len(routes), p=p / p.sum()))]


def pose_for(
    target: np.ndarray,
    rotation: np.ndarray,
    seed: np.ndarray,
    turn_weight: float = 0.3,
    stay: float = 0.01,
) -> tuple[np.ndarray, float]:
    """Joint angles near `seed` putting the hand at `target` (world, m) and its frame near
    `rotation` (a teleoperation controller's inverse kinematics, holding the cup as it was
    held), each radian of joint motion costing as much as `stay` metres of miss, so that the
    arm moves no more than it must and keeps its configuration; returns them and the
    position miss (m)."""
    chain = load_chain()
    low, high = chain.lower, chain.upper  # ±inf for the continuous joints
    start = np.clip(seed, low + 1e-6, high - 1e-6)

    def miss(q: np.ndarray) -> np.ndarray:
        positions, rotations = forward_kinematics(q[None])
        return np.concatenate(
            [
                positions[0, HAND] - target,
                turn_weight * (rotations[0, HAND] - rotation).ravel(),
                stay * (q - start),
            ]
        )

    found = least_squares(miss, start, bounds=(low, high), xtol=1e-10, ftol=1e-10, max_nfev=400)
    return found.x, float(np.linalg.norm(found.fun[:3]))  # the position part of the residuals


@dataclass(frozen=True)
class RecordedMotion:
    """One demonstration as a recorder logs it: times (s) and joint angles (n, 7)."""

    time: np.ndarray
    q: np.ndarray


#: What the arm may do between two ticks of the recorder and still be following the person's
#: hand (rad): more is the controller jumping to another configuration, not a person's motion.
LARGEST_TICK_TURN = 0.5
#: How far (m) the hand may miss the path the person steers it along.
LARGEST_MISS = 0.01


def teleoperated(
    start_q: np.ndarray,
    goal: np.ndarray,
    preference: PersonPreference,
    workspace: Workspace,
    rng: np.random.Generator,
    duration: float = 6.0,
    rate: float = 10.0,
    attempts: int = 20,
    hold: float = 0.0,
) -> RecordedMotion:
    """A person's demonstration from the pose `start_q` to the hand position `goal`: a chosen
    hand path, walked in `duration` seconds (half the time with a pause midway, `paused`),
    logged about `rate` times a second by a clock that does not tick evenly, the joints found by
    inverse kinematics along the path from `start_q` (so each demonstration keeps the arm
    configuration it started in) and read with a little encoder noise. `hold` is how firmly
    the person keeps the hand's orientation as it was at the start (pose_for's turn_weight):
    0, the default, is a person guiding the arm by the hand (kinesthetic teaching), whose wrist
    goes where the joints take it; more is a teleoperator holding the cup. A route the arm cannot
    follow (out of reach, or only by jumping to another configuration) is not one the person
    could steer, and they choose again."""
    positions, rotations = forward_kinematics(start_q[None])
    start, held = positions[0, HAND], rotations[0, HAND]
    for _ in range(attempts):
        path = chosen_hand_path(start, goal, preference, workspace, rng)
        ticks = np.cumsum(rng.uniform(0.6, 1.4, int(duration * rate))) / rate
        clock = np.concatenate([[0.0], ticks])
        progress = paused(clock / clock[-1], rng) if rng.random() < 0.5 else clock / clock[-1]
        along = np.linspace(0.0, 1.0, len(path))
        hand = np.stack([np.interp(progress, along, path[:, i]) for i in range(3)], axis=1)
        angles = _followed(start_q, hand[1:], held, hold, workspace.floor)
        if angles is not None:
            angles[1:] += rng.normal(0.0, 0.002, angles[1:].shape)
            return RecordedMotion(clock, angles)
    raise ValueError(f"no route the arm can follow in {attempts} attempts")


def _followed(
    start_q: np.ndarray, targets: np.ndarray, held: np.ndarray, hold: float, floor: float
) -> np.ndarray | None:
    """The joint path from `start_q` through hand positions `targets`, or None where the arm
    misses one by more than LARGEST_MISS, turns a joint by more than LARGEST_TICK_TURN, or
    puts a link below `floor`."""
    q = [start_q]
    for target in targets:
        pose, off = pose_for(target, held, q[-1], turn_weight=hold)
        if (
            off > LARGEST_MISS
            or np.abs(pose - q[-1]).max() > LARGEST_TICK_TURN
            or not clear_of(pose, floor)
        ):
            return None
        q.append(pose)
    return np.array(q)


def paused(u: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """How far along its path the hand is at times u in [0, 1] when the person slows to a stop
    somewhere midway, waits, and goes on: the pace is 1 less a raised-cosine dip, flat at 0
    over its middle, so the hand neither jumps nor halts at full speed."""
    fine = np.linspace(0.0, 1.0, 2001)
    centre, width = rng.uniform(0.3, 0.7), rng.uniform(0.1, 0.25)
    dip = np.where(
        np.abs(fine - centre) < width, 0.5 * (1 + np.cos(np.pi * (fine - centre) / width)), 0.0
    )
    pace = 1.0 - np.minimum(1.0, 1.6 * dip)
    covered = np.concatenate([[0.0], np.cumsum((pace[1:] + pace[:-1]) / 2)])
    return np.interp(u, fine, covered / covered[-1])


def other_configuration(
    q: np.ndarray,
    rng: np.random.Generator,
    tries: int = 40,
    tolerance: float = 0.01,
    floor: float = -np.inf,
) -> np.ndarray:
    """A pose holding the hand where and as `q` does, in another arm configuration (some
    joint differing by over a radian) with every link above `floor`, as a controller's
    inverse kinematics started elsewhere lands in; `q` itself when none is found."""
    positions, rotations = forward_kinematics(q[None])
    free = ~np.isfinite(load_chain().lower)
    for _ in range(tries):
        seed = q + rng.normal(0.0, 1.2, q.shape)
        pose, off = pose_for(positions[0, HAND], rotations[0, HAND], seed, stay=0.0)
        apart = pose - q
        apart[free] = (apart[free] + np.pi) % (2 * np.pi) - np.pi  # whole turns are no change
        if off < tolerance and np.abs(apart).max() > 1.0 and clear_of(q + apart, floor):
            return q + apart  # its continuous joints wound as q's are
    return q
