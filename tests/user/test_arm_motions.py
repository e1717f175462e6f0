"""The simulated teleoperating person: their costs, their hand paths (through via points, by
minimum-jerk timing, with pauses), the controller's inverse kinematics and a recording."""

import numpy as np
import pytest

from algae.domains.jaco_kinematics import BASE_POSITION, forward_kinematics, load_chain
from algae.recordings import path_length
from algae.user.arm_motions import (
    HAND,
    LARGEST_TICK_TURN,
    PersonPreference,
    Workspace,
    chosen_hand_path,
    keep_away,
    keep_horizontally_clear,
    keep_low,
    other_configuration,
    paused,
    pose_for,
    smooth_path,
    teleoperated,
)

BASE = np.asarray(BASE_POSITION)
#: a pose the domain's sampler reaches, holding the cup upright (as the example's script does)
HOLD_FROM = np.array([-0.154, 1.494, -2.878, 3.559, 0.788, 2.552, -3.07])
START, GOAL = BASE + np.array([0.45, -0.35, 0.22]), BASE + np.array([0.45, 0.35, 0.22])
#: well inside the arm's reach, so every route's hand positions have an exact pose
REACHABLE = Workspace(BASE + np.array([0.25, -0.45, 0.05]), BASE + np.array([0.65, 0.45, 0.4]))
#: over the straight line from START to GOAL
OBSTACLE = BASE + np.array([0.45, 0.0, 0.0])
FREE = ~np.isfinite(load_chain().lower)


def hand_of(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    positions, rotations = forward_kinematics(np.atleast_2d(q))
    return positions[:, HAND], rotations[:, HAND]


def wrapped(delta: np.ndarray) -> np.ndarray:
    """Joint differences with whole turns of the continuous joints taken out."""
    out = np.array(delta, dtype=float)
    out[..., FREE] = (out[..., FREE] + np.pi) % (2 * np.pi) - np.pi
    return out


def distance_to_polyline(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.einsum("pkd,kd->pk", points[:, None] - a[None], ab) / np.maximum(
        np.einsum("kd,kd->k", ab, ab), 1e-18
    )
    nearest = a[None] + np.clip(t, 0.0, 1.0)[..., None] * ab[None]
    return np.linalg.norm(points[:, None] - nearest, axis=2).min(axis=1)


# --- the person's costs -------------------------------------------------------------------


def test_keep_horizontally_clear_reads_only_the_horizontal_distance():
    cost = keep_horizontally_clear(np.array([0.0, 0.0, 0.0]), 0.5)
    over = np.array([[0.0, 0.0, 3.0], [0.0, 0.0, 9.0]])  # high above the centre: still over it
    assert cost(over) == pytest.approx(0.5)
    assert cost(np.array([[0.3, 0.0, 0.0], [0.0, 0.6, 0.0]])) == pytest.approx(0.1)  # (0.2 + 0)/2
    assert cost(np.array([[0.6, 0.0, 0.0], [0.0, -0.7, 5.0]])) == 0.0


def test_keep_away_reads_the_distance_in_3d():
    cost = keep_away(np.array([0.0, 0.0, 0.0]), 0.5)
    assert cost(np.array([[0.0, 0.0, 3.0]])) == 0.0  # above, out of reach: no matter
    assert cost(np.array([[0.0, 0.0, 0.2], [0.0, 0.4, 0.0]])) == pytest.approx((0.3 + 0.1) / 2)


def test_keep_low_is_the_mean_height_over_the_surface():
    cost = keep_low(0.5)
    assert cost(np.array([[9.0, 9.0, 0.7], [-9.0, 0.0, 0.9]])) == pytest.approx(0.3)
    assert cost(np.array([[0.0, 0.0, 0.6]])) < cost(np.array([[0.0, 0.0, 0.8]]))


# --- hand paths ---------------------------------------------------------------------------


def test_smooth_path_runs_from_the_first_point_to_the_last_through_the_via_points():
    points = np.array([[0.0, 0.0, 0.0], [0.3, 0.4, 0.1], [0.6, 0.0, 0.2], [1.0, 0.1, 0.0]])
    path = smooth_path(points, 200)
    assert path.shape == (200, 3)
    np.testing.assert_allclose(path[0], points[0], atol=1e-12)
    np.testing.assert_allclose(path[-1], points[-1], atol=1e-12)
    # the samples are spaced along the curve, so they come within a step of each via point
    step = np.linalg.norm(np.diff(path, axis=0), axis=1).max()
    for via in points[1:-1]:
        assert np.linalg.norm(path - via, axis=1).min() < step


@pytest.mark.parametrize("k", [2, 3, 4])
def test_smooth_path_is_at_rest_at_both_ends_and_fastest_midway(k):
    rng = np.random.default_rng(k)
    points = np.cumsum(rng.uniform(0.1, 0.3, (k, 3)), axis=0)
    speed = np.linalg.norm(np.diff(smooth_path(points, 61), axis=0), axis=1)
    middle = speed[len(speed) // 3 : 2 * len(speed) // 3].mean()
    assert speed[0] < 0.01 * middle and speed[-1] < 0.01 * middle
    assert speed.argmax() not in (0, len(speed) - 1)


def test_smooth_path_between_two_points_is_the_straight_line():
    a, b = np.array([0.1, 0.2, 0.3]), np.array([0.7, -0.1, 0.5])
    path = smooth_path(np.stack([a, b]), 30)
    assert distance_to_polyline(path, np.stack([a, b])).max() < 1e-12
    assert path_length(path)[-1] == pytest.approx(np.linalg.norm(b - a))


def test_paused_stops_for_a_while_midway_without_jumping():
    u = np.linspace(0.0, 1.0, 1001)
    for seed in range(5):
        progress = paused(u, np.random.default_rng(seed))
        assert progress[0] == 0.0 and progress[-1] == pytest.approx(1.0)
        pace = np.diff(progress) / np.diff(u)
        assert pace.min() >= -1e-12  # never back
        assert pace[:50].mean() > 0.9 and pace[-50:].mean() > 0.9  # on the move at both ends
        still = np.flatnonzero(pace < 1e-6)
        assert still.min() > 150 and still.max() < 850  # the halt is midway ...
        assert len(still) >= 50 and np.all(np.diff(still) == 1)  # ... one, and a while long
        assert np.abs(np.diff(pace)).max() < 0.2  # the pace changes gradually


def test_paused_is_the_identity_nowhere_but_at_its_ends():
    u = np.linspace(0.0, 1.0, 101)
    progress = paused(u, np.random.default_rng(0))
    assert np.abs(progress - u).max() > 0.05


def chosen(preference, seed, workspace=REACHABLE, **options):
    return chosen_hand_path(
        START, GOAL, preference, workspace, np.random.default_rng(seed), **options
    )


def test_a_chosen_path_starts_and_ends_where_asked_and_stays_in_the_workspace():
    preference = PersonPreference("anything", keep_low(BASE[2]))
    path = chosen(preference, 0, samples=40)
    assert path.shape == (40, 3)
    np.testing.assert_allclose(path[0], START, atol=1e-12)
    np.testing.assert_allclose(path[-1], GOAL, atol=1e-12)
    assert np.all(path >= REACHABLE.low - 1e-9) and np.all(path <= REACHABLE.high + 1e-9)
    np.testing.assert_array_equal(path, chosen(preference, 0, samples=40))  # rng decides


def test_a_person_who_keeps_clear_of_an_object_routes_around_it():
    cost = keep_horizontally_clear(OBSTACLE, 0.2)
    preference = PersonPreference("keep clear of the obstacle", cost)
    straight = cost(smooth_path(np.stack([START, GOAL]), 60))
    assert straight > 0.02
    mine = [cost(chosen(preference, seed, candidates=200)) for seed in range(4)]
    careless = [cost(chosen(preference, seed, candidates=200, care=0.0)) for seed in range(4)]
    assert np.mean(mine) < 0.5 * straight
    assert np.mean(mine) < np.mean(careless)


def test_a_person_who_keeps_the_cup_low_takes_lower_routes_than_one_who_does_not():
    low = PersonPreference("keep it low", keep_low(BASE[2]))
    height = [chosen(low, seed, candidates=200)[:, 2].mean() for seed in range(4)]
    careless = [chosen(low, seed, candidates=200, care=0.0)[:, 2].mean() for seed in range(4)]
    assert np.mean(height) < np.mean(careless) - 0.01
    assert np.mean(height) < START[2]  # below the straight line at the start's height


def test_no_route_when_the_start_is_outside_the_workspace():
    above = Workspace(
        REACHABLE.low + np.array([0.0, 0.0, START[2] + 0.05 - REACHABLE.low[2]]), REACHABLE.high
    )
    preference = PersonPreference("anything", keep_low(BASE[2]))
    with pytest.raises(ValueError, match="no route stays within the workspace"):
        chosen(preference, 0, above, candidates=50)


def test_a_narrow_workspace_still_gives_a_route():
    narrow = Workspace(np.minimum(START, GOAL) - 0.02, np.maximum(START, GOAL) + 0.02)
    path = chosen(PersonPreference("anything", keep_low(BASE[2])), 0, narrow)
    assert np.all(path >= narrow.low - 1e-9) and np.all(path <= narrow.high + 1e-9)


# --- inverse kinematics -------------------------------------------------------------------


def test_pose_for_reaches_a_reachable_target_holding_the_hand_as_asked():
    wanted = HOLD_FROM + np.array([0.2, -0.1, 0.1, 0.2, -0.2, 0.1, 0.3])
    (target,), (rotation,) = hand_of(wanted)
    q, miss = pose_for(target, rotation, HOLD_FROM, stay=0.0)
    (reached,), (turned,) = hand_of(q)
    assert miss < 1e-3
    assert np.linalg.norm(reached - target) == pytest.approx(miss, abs=1e-12)
    assert np.abs(turned - rotation).max() < 1e-3


def test_pose_for_keeps_the_bounded_joints_within_their_limits():
    chain = load_chain()
    bounded = np.isfinite(chain.lower)
    seed = HOLD_FROM.copy()
    seed[bounded] = chain.upper[bounded] + 0.5  # a seed past the limits
    (target,), (rotation,) = hand_of(HOLD_FROM)
    q, _ = pose_for(target, rotation, seed)
    assert np.all(q[bounded] >= chain.lower[bounded]) and np.all(q[bounded] <= chain.upper[bounded])


@pytest.mark.parametrize("seed", [0, 1])
def test_other_configuration_holds_the_hand_in_another_arm_configuration(seed):
    other = other_configuration(HOLD_FROM, np.random.default_rng(seed))
    (here, there), (held, holding) = hand_of(np.stack([HOLD_FROM, other]))
    assert np.linalg.norm(there - here) < 0.01
    assert np.abs(holding - held).max() < 0.05
    apart = wrapped(other - HOLD_FROM)
    assert np.abs(apart).max() > 1.0  # not a whole turn of a continuous joint: a new pose
    # its continuous joints are wound as HOLD_FROM's are (within half a turn of them)
    assert np.all(np.abs(other[FREE] - HOLD_FROM[FREE]) <= np.pi + 1e-9)


def test_other_configuration_gives_q_itself_when_it_finds_none():
    assert other_configuration(HOLD_FROM, np.random.default_rng(0), tries=0) is HOLD_FROM


# --- a recording --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def recording():
    """One demonstration (about 2 s of inverse kinematics) and the path its person chose."""
    (_, held) = hand_of(HOLD_FROM)
    start_q, miss = pose_for(START, held[0], HOLD_FROM, stay=0.0)
    assert miss < 1e-6
    preference = PersonPreference("keep clear", keep_horizontally_clear(OBSTACLE, 0.2))
    motion = teleoperated(start_q, GOAL, preference, REACHABLE, np.random.default_rng(1))
    # teleoperated draws its path first, from the same rng: the same path
    path = chosen_hand_path(START, GOAL, preference, REACHABLE, np.random.default_rng(1))
    return start_q, motion, path


def test_a_recording_starts_at_its_pose_and_ends_at_the_goal(recording):
    start_q, motion, _ = recording
    assert motion.q.shape == (len(motion.time), 7)
    np.testing.assert_array_equal(motion.q[0], start_q)
    (end,), _ = hand_of(motion.q[-1])
    assert np.linalg.norm(end - GOAL) < 0.005


def test_a_recordings_clock_ticks_unevenly_but_always_forward(recording):
    _, motion, _ = recording
    ticks = np.diff(motion.time)
    assert motion.time[0] == 0.0 and len(motion.time) == 6 * 10 + 1
    assert np.all(ticks > 0)
    assert ticks.std() > 0.01
    assert motion.time[-1] == pytest.approx(6.0, rel=0.25)


def test_a_recordings_hand_follows_the_chosen_path_in_small_joint_steps(recording):
    start_q, motion, path = recording
    hand, _ = hand_of(motion.q)
    assert distance_to_polyline(hand, path).max() < 0.01  # encoder noise is ~mm
    # no jump to another configuration between two ticks (encoder noise is 0.002 rad)
    assert np.abs(np.diff(motion.q, axis=0)).max() < LARGEST_TICK_TURN + 0.02
    # it keeps the configuration it started in: no continuous joint winds a turn away
    assert np.all(np.abs(motion.q[:, FREE] - start_q[FREE]) < 2 * np.pi)
