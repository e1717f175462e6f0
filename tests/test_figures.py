"""The report's figures draw what they say: one panel per iteration, the arm also a frame."""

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
