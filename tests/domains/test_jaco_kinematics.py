"""Batched numpy forward kinematics against PyBullet's link frames, on the same URDF."""

import numpy as np
import pytest

from algae.domains.jaco_kinematics import BASE_POSITION, URDF, forward_kinematics, load_chain

pybullet = pytest.importorskip("pybullet")


def random_angles(n: int, seed: int = 0) -> np.ndarray:
    chain = load_chain()
    rng = np.random.default_rng(seed)
    low = np.where(np.isfinite(chain.lower), chain.lower, -np.pi)
    high = np.where(np.isfinite(chain.upper), chain.upper, np.pi)
    return rng.uniform(low, high, size=(n, len(low)))


@pytest.fixture(scope="module")
def arm():
    client = pybullet.connect(pybullet.DIRECT)
    body = pybullet.loadURDF(
        str(URDF), basePosition=BASE_POSITION, useFixedBase=True, physicsClientId=client
    )
    yield client, body
    pybullet.disconnect(client)


def test_urdf_has_seven_movable_joints_and_the_end_effector(arm):
    client, body = arm
    chain = load_chain()
    assert pybullet.getNumJoints(body, physicsClientId=client) == len(chain.names) == 8
    assert chain.movable.sum() == 7
    np.testing.assert_allclose(chain.lower[[1, 3, 5]], 0.5236)
    assert np.all(np.isinf(chain.lower[[0, 2, 4, 6]]))


def test_link_frames_match_pybullet(arm):
    client, body = arm
    q = random_angles(40)
    positions, rotations = forward_kinematics(q)
    for i, angles in enumerate(q):
        for j, angle in enumerate(angles):
            pybullet.resetJointState(body, j, angle, physicsClientId=client)
        for link in range(8):
            state = pybullet.getLinkState(
                body, link, computeForwardKinematics=True, physicsClientId=client
            )
            frame_position, frame_orientation = state[4], state[5]
            matrix = np.array(pybullet.getMatrixFromQuaternion(frame_orientation)).reshape(3, 3)
            np.testing.assert_allclose(positions[i, link], frame_position, atol=1e-6)
            np.testing.assert_allclose(rotations[i, link], matrix, atol=1e-6)


def test_batched_shape_and_end_effector_offset():
    q = random_angles(6).reshape(2, 3, 7)
    positions, rotations = forward_kinematics(q)
    assert positions.shape == (2, 3, 8, 3) and rotations.shape == (2, 3, 8, 3, 3)
    # the end effector sits 0.16 m along link 7's -z axis
    offset = positions[..., 7, :] - positions[..., 6, :]
    np.testing.assert_allclose(offset, -0.16 * rotations[..., 6, :, 2], atol=1e-12)
