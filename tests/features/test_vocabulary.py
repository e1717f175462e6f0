"""The vocabulary's kinds: the values a stage computes are those of the code a model is shown."""

from pathlib import Path

import numpy as np
import pytest

from algae.domains import domain_for
from algae.features.spec import FeatureSpec
from algae.features.vocabulary import AXES, AXIS, feature_code, kind_values, our_code_values
from algae.user.benchmark import load_benchmark
from algae.user.oracle import sample_scenes

ROOT = Path(__file__).resolve().parents[2]
SCENES = ("gridrobot_stove.yaml", "jaco_laptop.yaml", "spot_get_watering_can.yaml")


@pytest.mark.parametrize("spec_file", SCENES)
def test_kind_values_are_bit_for_bit_those_of_the_written_out_code(spec_file):
    """kind_values compiles a kind once with its parameter as an argument; feature_code writes
    the parameter into the source. Both must give the same numbers, to the last bit, for
    every kind, object and parameter (a profile asks for arbitrary ones)."""
    scene = sample_scenes(load_benchmark(ROOT / "scenes" / spec_file), 0, 1)[0]
    domain = domain_for(scene.kind)
    states = domain.trajectory_set(scene).states[:16]
    objects = [*scene.object_types(), "goal"]
    checked = 0
    for kind in domain.kinds.values():
        for name in AXES if kind.takes == AXIS else objects:
            for radius in (None,) if kind.parameter is None else (0.05, 0.3, 1.2345678901234):
                spec = FeatureSpec(kind.name, name, radius=radius)
                code = feature_code(kind, spec, kind.name)
                written = our_code_values(code, scene.public_dict(), states)
                np.testing.assert_array_equal(
                    kind_values(kind, scene.public_dict(), states, spec), written
                )
                checked += 1
    assert checked >= len(domain.kinds)
