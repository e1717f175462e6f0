"""The vocabulary's kinds: the values a stage computes are those of the code a model is shown."""

from pathlib import Path
from unittest import mock

import numpy as np
import pytest

from algae.domains import domain_for
from algae.features import vocabulary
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
    view = domain.trajectory_set(scene).states[:16]
    kept = np.array(view)  # owns its memory and is read-only: what comes before r is kept
    kept.setflags(write=False)
    objects = [*scene.object_types(), "goal"]
    checked = 0
    for kind in domain.kinds.values():
        for name in AXES if kind.takes == AXIS else objects:
            radii = (None,) if kind.parameter is None else (0.05, 0.3, 1.2345678901234, 0.05)
            for radius in radii:
                spec = FeatureSpec(kind.name, name, radius=radius)
                code = feature_code(kind, spec, kind.name)
                written = our_code_values(code, scene.public_dict(), view)
                for states in (view, kept):
                    np.testing.assert_array_equal(
                        kind_values(kind, scene.public_dict(), states, spec, scene.public_json),
                        written,
                    )
                checked += 1
    assert checked >= len(domain.kinds)


def test_a_parametric_kind_keeps_what_it_computes_before_reading_r():
    """Over a trajectory set, a profile asks for many values of r: the part of a kind's code
    before r runs once per set and scene; another array, even with equal numbers, or a
    writable one, runs it again."""
    scene = sample_scenes(load_benchmark(ROOT / "scenes" / "jaco_laptop.yaml"), 0, 1)[0]
    domain = domain_for(scene.kind)
    kind = domain.kinds["proximity"]
    states = np.array(domain.trajectory_set(scene).states[:8])
    states.setflags(write=False)
    calls = []

    def proximity(r: float) -> FeatureSpec:
        return FeatureSpec("proximity", "laptop", radius=r)

    parts = vocabulary._kind_parts(kind, "laptop")
    counting = vocabulary._KindParts(
        lambda *a: calls.append(1) or parts.before_r(*a), parts.after_r
    )
    with mock.patch.object(vocabulary, "_kind_parts", return_value=counting):
        vocabulary._BEFORE_R.clear()
        for r in (0.1, 0.2, 0.3):
            kind_values(kind, scene.public_dict(), states, proximity(r), scene.public_json)
        assert len(calls) == 1
        twin = np.array(states)
        twin.setflags(write=False)
        kind_values(kind, scene.public_dict(), twin, proximity(0.1), scene.public_json)
        writable = np.array(states)
        kind_values(kind, scene.public_dict(), writable, proximity(0.1), scene.public_json)
        kind_values(kind, scene.public_dict(), writable, proximity(0.2), scene.public_json)
        assert len(calls) == 2  # the twin once; the writable array takes the whole code


def test_kept_values_before_r_are_read_only():
    """Code after r that changed a kept value in place would change every later r's values:
    it fails instead."""
    kind = vocabulary.FeatureKind(
        "shrunk", "", "", "    d = states[:, 0] * 1.0\n    d -= r\n    return d\n", parameter="r"
    )
    states = np.arange(6.0).reshape(3, 2).copy()  # owns its memory
    states.setflags(write=False)
    vocabulary._BEFORE_R.clear()
    with pytest.raises(ValueError, match="read-only"):
        kind_values(kind, {"goal": [0, 0]}, states, FeatureSpec("shrunk", "goal", 0.5), "{}")
