"""The rules the learner and the simulated user share (algae/protocol.py)."""

from algae.protocol import chosen_iteration


def test_the_loop_hands_over_a_validated_reward_else_the_one_judged_closest():
    assert chosen_iteration([(False, 0.3), (True, 0.0), (True, 0.01)]) == 2  # kept since k=1
    assert chosen_iteration([(False, 0.3), (False, 0.05), (False, 0.2), (False, 0.1)]) == 1
    assert chosen_iteration([(False, 0.3), (False, 0.1), (False, 0.1)]) == 2  # equals: latest
    assert chosen_iteration([(False, 0.2)]) == 0
