import numpy as np

from algae.domains.jaco_kinematics import forward_kinematics, link_frames, load_chain
from algae.domains.jaco_states import (
    STATE_SIZE,
    WAYPOINTS,
    kept_state_vectors,
    sample_joint_trajectories,
    state_vectors,
)

HUMAN, LAPTOP = np.array([-0.4, 0.7, 0.9]), np.array([-0.1, 0.0, 0.635])


def test_state_layout_follows_the_paper():
    q = np.random.default_rng(1).uniform(1.0, 5.0, size=(4, 7))
    states = state_vectors(q, HUMAN, LAPTOP)
    positions, rotations = forward_kinematics(q)
    assert states.shape == (4, STATE_SIZE)
    np.testing.assert_array_equal(states[:, 0:7], q)
    np.testing.assert_allclose(states[:, 61:70].reshape(4, 3, 3), rotations[:, 6])
    np.testing.assert_allclose(states[:, 88:91], positions[:, 6])  # link 7
    np.testing.assert_array_equal(states[:, 91:94], np.tile(HUMAN, (4, 1)))
    np.testing.assert_array_equal(states[:, 94:97], np.tile(LAPTOP, (4, 1)))


def test_sampled_trajectories_keep_their_ends_and_the_joint_limits():
    chain = load_chain()
    start = np.array([0.0, 2.0, 0.5, 2.5, 1.0, 3.0, 0.2])
    goal = np.array([1.0, 3.0, -0.5, 3.5, 0.0, 2.5, 1.2])
    trajectories = sample_joint_trajectories(start, goal, 200, np.random.default_rng(0))
    assert trajectories.shape == (200, WAYPOINTS, 7)
    np.testing.assert_allclose(trajectories[:, 0], np.tile(start, (200, 1)))
    np.testing.assert_allclose(trajectories[:, -1], np.tile(goal, (200, 1)))
    np.testing.assert_allclose(trajectories[0, 10], (start + goal) / 2)  # the straight line
    assert np.all(trajectories >= chain.lower) and np.all(trajectories <= chain.upper)
    assert np.unique(trajectories.round(6), axis=0).shape[0] == 200  # all different
    steps = np.abs(np.diff(trajectories, axis=1)).max()
    assert steps < 1.0  # smooth: no jump of a radian between neighbouring waypoints


def test_arm_features_on_known_poses():
    """The arm's vocabulary against the authors' FERL definitions, on hand-placed states."""
    import pytest

    from algae.domains import domain_for
    from algae.domains.base import Scene, SceneObject
    from algae.domains.jaco_states import TABLE_TOP_Z
    from algae.errors import AlgaeError
    from algae.features.spec import FeatureSpec

    scene = Scene(
        "arm", "JACO", "Test", "train", "train", "carry", (-0.1, 0.05, TABLE_TOP_Z), (0, 0, 1),
        (
            SceneObject("table", "brown", (0.0, 0.0, TABLE_TOP_Z)),
            SceneObject("laptop", "gray", tuple(LAPTOP)),
            SceneObject("human", "tan", tuple(HUMAN)),
        ),
    )  # fmt: skip
    arm = domain_for("arm")
    state = np.zeros(STATE_SIZE)
    state[88:91] = [-0.1, 0.05, TABLE_TOP_Z + 0.2]  # end effector 5 cm beside the laptop's xy
    state[61:70] = np.eye(3).ravel()  # upright cup
    state[91:94] = HUMAN
    state[94:97] = LAPTOP

    def value(states, kind, target, r=None):
        return float(arm.state_features(scene, states[None], FeatureSpec(kind, target, r))[0])

    assert value(state, "z_distance", "table") == pytest.approx(0.2)
    assert value(state, "height_above", "table", 0.15) == pytest.approx(0.05)
    assert value(state, "tilt", "z") == pytest.approx(0.0)
    assert value(state, "xy_proximity", "laptop", 0.3) == pytest.approx(0.25)
    assert value(state, "xy_proximity", "human", 0.4) == 0.0  # 0.78 m away in xy
    tipped = state.copy()
    tipped[61:70] = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=float).ravel()
    assert value(tipped, "tilt", "z") == pytest.approx(1.0)
    assert value(tipped, "tilt", "y") == pytest.approx(0.0)  # the y axis now points up
    assert value(state, "distance", "start") == pytest.approx(0.2)
    with pytest.raises(AlgaeError, match="unknown feature 'warmth'"):
        value(state, "warmth", "laptop")


def test_arm_tilt_on_fk_states_is_one_minus_the_up_component():
    from algae.domains import domain_for
    from algae.domains.base import Scene, SceneObject
    from algae.features.spec import FeatureSpec

    scene = Scene(
        "arm", "JACO", "Test", "train", "train", "carry", (0, 0, 1), (0, 0, 1),
        (SceneObject("laptop", "gray", tuple(LAPTOP)), SceneObject("human", "tan", tuple(HUMAN))),
    )  # fmt: skip
    q = np.random.default_rng(3).uniform(1.0, 5.0, size=(50, 7))
    states = state_vectors(q, HUMAN, LAPTOP)
    _, rotations = forward_kinematics(q)
    for axis, column in (("x", 0), ("y", 1), ("z", 2)):
        tilt = domain_for("arm").state_features(scene, states, FeatureSpec("tilt", axis))
        np.testing.assert_allclose(tilt, 1.0 - rotations[:, 6, 2, column])
        assert np.all((tilt >= 0.0) & (tilt <= 2.0))


def test_kept_states_are_the_kept_draws_states_of_every_round_in_order():
    """kept_state_vectors writes the kept draws' states straight into one array: the same
    numbers as state_vectors of each round's kept draws, concatenated and cut to `wanted`,
    and an array that owns its memory."""
    rng = np.random.default_rng(3)
    start, goal = np.zeros(7) + 1.0, np.zeros(7) + 2.0
    rounds, expected = [], []
    for count in (30, 25):
        q = sample_joint_trajectories(start, goal, count, rng)
        kept = rng.random(count) < 0.7
        rounds.append((q, *link_frames(q), kept))
        expected.append(state_vectors(q[kept], HUMAN, LAPTOP))
    wanted = len(expected[0]) + 5
    states = kept_state_vectors(rounds, wanted, HUMAN, LAPTOP)
    np.testing.assert_array_equal(states, np.concatenate(expected)[:wanted])
    assert states.base is None
