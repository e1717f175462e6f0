"""The report's figures draw what they say: one panel per iteration, the arm also a frame."""

import itertools
from pathlib import Path

import pytest

from algae.domains import domain_for
from algae.figures import png_bytes, training_scene_figure
from algae.user.benchmark import load_benchmark
from algae.user.oracle import sample_scenes

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(
    ("spec", "extra_panels"),
    [("gridrobot_stove.yaml", 0), ("jaco_laptop.yaml", 1), ("spot_water_plant.yaml", 0)],
)
def test_training_figure_has_a_panel_per_iteration(tmp_path, spec, extra_panels):
    scenario = load_benchmark(ROOT / "scenes" / spec)
    train = sample_scenes(scenario, 0, 0, set_size=40)[0]
    states = domain_for(train.kind).trajectory_set(train).states
    figure = training_scene_figure(
        train, states[1], [states[0], states[2]], ["reward 0.30", "reward 1.00"]
    )
    titles = [axis.get_title() for axis in figure.axes]
    assert len(figure.axes) == 3 + extra_panels
    assert "iteration 1: reward 1.00" in titles and "demonstration" in titles
    image = png_bytes(figure)
    assert image.startswith(b"\x89PNG") and len(image) > 1000


def test_a_rows_panels_sit_apart_inside_the_figure():
    """The fixed margins of a row of panels (no tight_layout pass) keep every panel inside
    the figure, left to right, none over its neighbour, with room above for the titles."""
    scenario = load_benchmark(ROOT / "scenes" / "gridrobot_stove.yaml")
    train = sample_scenes(scenario, 0, 0, set_size=40)[0]
    states = domain_for(train.kind).trajectory_set(train).states
    figure = training_scene_figure(train, states[1], list(states[:4]), ["r"] * 4)
    boxes = [axis.get_position() for axis in figure.axes]
    assert all(0 < box.x0 < box.x1 < 1 and 0 < box.y0 < box.y1 < 1 for box in boxes)
    assert all(left.x1 < right.x0 for left, right in itertools.pairwise(boxes))
    _, height = figure.get_size_inches()
    assert max(box.y1 for box in boxes) <= 1 - 0.4 / height
    png_bytes(figure)
