"""The JACO scene in PyBullet agrees with what the arm domain assumes, and renders."""

from pathlib import Path

import numpy as np
import pytest

from algae.domains.arm import ArmDomain
from algae.domains.jaco_states import TABLE_TOP_Z

pybullet = pytest.importorskip("pybullet")
from algae.domains.jaco_world import jaco_world, link_positions, render, set_pose  # noqa: E402
from algae.user.benchmark import load_benchmark  # noqa: E402
from algae.user.oracle import sample_scenes  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def scene():
    scenario = load_benchmark(ROOT / "scenes" / "jaco_human.yaml")
    return sample_scenes(scenario, 0, 1, set_size=60)[2]  # an Object shift: the person moved


def test_the_table_top_and_the_objects_stand_where_the_state_says(scene):
    with jaco_world(scene) as world:
        _, high = pybullet.getAABB(world.bodies["table"], physicsClientId=world.client)
        assert high[2] == pytest.approx(TABLE_TOP_Z, abs=2e-3)  # AABB margin of 1 mm
        for name in ("laptop", "human"):
            position, _ = pybullet.getBasePositionAndOrientation(
                world.bodies[name], physicsClientId=world.client
            )
            np.testing.assert_allclose(position[:2], scene.positions_of(name)[0][:2], atol=1e-9)


def test_the_trajectory_set_states_are_pybullets_link_positions(scene):
    states = ArmDomain().trajectory_set(scene).states
    with jaco_world(scene) as world:
        for trajectory, step in ((0, 0), (7, 10), (31, 20)):
            state = states[trajectory, step]
            set_pose(world, state[:7])
            np.testing.assert_allclose(link_positions(world), state[70:91].reshape(7, 3), atol=1e-6)
            # and every link is above the table top, as the set promises
            assert link_positions(world)[1:, 2].min() >= TABLE_TOP_Z


def test_a_frame_shows_the_arm(scene):
    states = ArmDomain().trajectory_set(scene).states
    with jaco_world(scene) as world:
        set_pose(world, states[0, 0, :7])
        first = render(world, 96, 72)
        set_pose(world, states[0, -1, :7])
        last = render(world, 96, 72)
    assert first.shape == (72, 96, 3) and first.dtype == np.uint8
    assert (first != last).any(axis=-1).mean() > 0.002  # the arm moved between the frames
