"""The rules the learner and the simulated user share (algae/protocol.py)."""

from algae.protocol import contrast_scene


def test_the_contrast_is_shown_where_the_plan_first_failed_else_in_the_training_scene():
    assert contrast_scene([True, True]) == 0
    assert contrast_scene([False, False, True, True]) == 2
    assert contrast_scene([False, False]) == 0
    assert contrast_scene([]) == 0
