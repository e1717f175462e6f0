from pathlib import Path

import numpy as np
import pytest

from algae.domains.base import Scene, SceneObject
from algae.features.spec import FeatureSpec
from algae.lm.prompts import (
    FAMILIES,
    QUERIES,
    load_template,
    propose_prompt,
    render,
    scene_fields,
    synthesize_prompt,
)
from algae.user.benchmark import load_benchmark
from algae.user.oracle import sample_scenes

ROOT = Path(__file__).resolve().parents[2]
PROMPTS = ROOT / "prompts"


def scene(kind="grid"):
    dim = 2 if kind == "grid" else 3
    return Scene(
        kind=kind,
        domain="D",
        scenario="S",
        scene_id="train",
        split="train",
        task="Walk to the goal.",
        start=(0.0,) * dim,
        goal=(4.0,) * dim,
        objects=(SceneObject("stove", "red", (2.0,) * dim),),
        layout={"width": 5, "height": 5} if kind == "grid" else {},
    )


@pytest.mark.parametrize("family", sorted(FAMILIES))
@pytest.mark.parametrize("query", QUERIES)
def test_every_template_renders_without_leftover_fields(family, query):
    s = scene(family)
    fields = scene_fields(s, 9) | {
        "known_features": "-",
        "demonstration": "-",
        "current_best": "-",
        "name": "n",
        "description": "d",
    }
    prompt = render(PROMPTS, family, query, **fields)
    assert "$" not in prompt.system + prompt.user
    assert load_template(PROMPTS, family, query)[0]


def test_propose_prompt_carries_the_paper_information():
    s = scene()
    demo = np.array([[0, 0], [0, 1], [1, 1]], dtype=float)
    best = np.array([[0, 0], [1, 0], [1, 1]], dtype=float)
    p = propose_prompt(
        PROMPTS, s, demo, best, [FeatureSpec("distance", "goal")], ["average distance to the goal"]
    )
    for expected in (
        "Walk to the goal.",
        "stove (red) at (2, 2)",
        "(0, 0) -> (0, 1) -> (1, 1)",
        "(0, 0) -> (1, 0) -> (1, 1)",
        "distance(goal): average distance to the goal",
        "ONE feature",
        "confidence",
    ):
        assert expected in p.user


def test_synthesize_prompt_gives_the_signature_and_scene():
    p = synthesize_prompt(PROMPTS, scene(), "stove_proximity", "closeness to the stove")
    assert "def feature(states, scene):" in p.user and '"type": "stove"' in p.user
    assert "stove_proximity: closeness to the stove" in p.user


def test_continuous_states_render_to_a_tenth_of_a_millimetre():
    from algae.lm.prompts import format_trajectory

    text = format_trajectory(np.array([[0.123456, 1.0, -2.5]]), scene("arm"))
    assert text == "0: [0.1235, 1, -2.5]"


@pytest.mark.parametrize(
    "spec",
    [
        "gridrobot_stove.yaml",
        "island_water_dinosaur.yaml",
        "jaco_laptop_orientation.yaml",
        "jaco_table.yaml",
        "spot_water_plant.yaml",
    ],
)
def test_nothing_the_model_or_its_code_sees_names_the_benchmark(spec):
    """The scenario's name says what the hidden preference is ("Laptop+Orientation"): no
    prompt, and no scene that generated code receives, may carry it. (The robot's name, such
    as JACO or Spot, is no secret: the prompts describe the robot.)"""
    import json

    from algae.domains import domain_for
    from algae.features.values import scene_for_code
    from algae.lm.prompts import QUERIES

    scenario = load_benchmark(ROOT / "scenes" / spec)
    for scene in sample_scenes(scenario, 0, 1, set_size=30):
        states = domain_for(scene.kind).trajectory_set(scene).states
        texts = [json.dumps(scene_for_code(scene))]
        prompts = [
            propose_prompt(PROMPTS, scene, states[0], states[1], [], []),
            synthesize_prompt(PROMPTS, scene, "f", "a feature"),
            *(render(PROMPTS, scene.kind, q, **scene_fields(scene, 0)) for q in QUERIES[2:]),
        ]
        texts += [p.system + p.user for p in prompts]
        for text in texts:
            for name in {scenario.world.scenario, *scenario.world.scenario.split("+")}:
                assert name not in text, f"'{name}' reaches the model or its code"
