import dataclasses
import json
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
from tests.feature_source import body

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
        "allowed_api": "-",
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

    text = format_trajectory(np.array([[0.123456, 1.0, -2.5]]), scene("mobile"))
    assert text == "0: [0.1235, 1, -2.5]"


def test_an_arm_waypoint_shows_the_cup_its_axes_and_its_distances_not_97_numbers():
    """The arm's propose prompt shows what a person would look at: the cup's position (mm),
    how far each of its axes points up (the rotation's last row) and its distance to each
    object, numbered where several share a type."""
    from algae.domains.jaco_states import EE_POSITION, EE_ROTATION, STATE_SIZE
    from algae.lm.prompts import format_trajectory

    arm = dataclasses.replace(
        scene("arm"),
        objects=(
            SceneObject("cup_board", "red", (0.3, 0.4, 0.0)),
            SceneObject("vase", "blue", (0.0, 0.0, 1.0)),
            SceneObject("vase", "green", (0.0, 0.0, -1.0)),
        ),
    )
    state = np.zeros(STATE_SIZE)
    state[EE_POSITION] = (0.0, 0.0, 0.0004)
    tilted = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # z axis level
    state[EE_ROTATION] = tilted.reshape(-1)
    header, row = format_trajectory(state[None], arm).splitlines()
    assert "cup_board, vase 1, vase 2" in header
    assert row == "0: 0 0 0 | 0 1 0 | 0.5 1 1"


@pytest.mark.parametrize("spec_file", sorted(p.name for p in (ROOT / "scenes").glob("*.yaml")))
def test_every_propose_and_synthesize_prompt_fits_a_small_model(spec_file):
    """Under 3,000 tokens each, counted conservatively as one token per 2.5 characters (a
    number such as -0.253 takes four or five tokens): the arm's 97-number states made a propose
    prompt of ~8,500 tokens, which a local model with an 8,192-token window refused."""
    from algae.domains import domain_for

    train = sample_scenes(load_benchmark(ROOT / "scenes" / spec_file), 0, 1, set_size=30)[0]
    states = domain_for(train.kind).trajectory_set(train).states
    known = [FeatureSpec("distance", "goal")]
    for prompt in (
        propose_prompt(PROMPTS, train, states[0], states[1], known, ["distance to the goal"]),
        synthesize_prompt(PROMPTS, train, "some_feature", "a feature of the scene, in words"),
    ):
        assert len(prompt.system) + len(prompt.user) <= 3000 * 2.5


def test_the_synthesize_prompt_lists_what_the_checks_allow_and_nothing_they_refuse():
    """The list of what code may use is made from the checks' own allowlists: every name they
    allow is in every synthesize prompt, and what they refuse (np.vstack, np.sort,
    np.nonzero, found by re-asks before) is not."""
    from algae.features import codecheck

    for family in sorted(FAMILIES):
        text = synthesize_prompt(PROMPTS, scene(family), "f", "a feature").user
        assert codecheck.allowed_api() in text
    listed = codecheck.allowed_api()
    for name in codecheck.NUMPY_FUNCTIONS | codecheck.MATH_FUNCTIONS | codecheck.BUILTINS:
        assert f" {name}," in listed or f" {name}\n" in listed or listed.endswith(name)
    for refused in ("vstack", "sort", "nonzero"):
        assert codecheck.check_feature_code(body(f"return np.{refused}(states)[:, 0]")), refused
        assert f" {refused}," not in listed and f" {refused}\n" not in listed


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


# --- what a competent model can write from the synthesize prompt alone -----------------------


def _vocabulary_specs(scene):
    """One feature of every kind over every object type (or axis) of the scene, a parameter
    at a middle value of its span."""
    from algae.domains import domain_for
    from algae.features.candidates import families, parameter_span

    states = domain_for(scene.kind).trajectory_set(scene).states
    specs = []
    for family in families(scene):
        if family.parametric:
            lo, hi = parameter_span(scene, states, family)
            specs.append(family.spec(float(f"{(lo + hi) / 2:.3g}")))
        else:
            specs.append(family.spec())
    return specs


@pytest.mark.parametrize(
    "spec_file", ["gridrobot_spill.yaml", "jaco_vase.yaml", "spot_sleeping_cat.yaml"]
)
@pytest.mark.parametrize("twice", [False, True])
def test_a_competent_model_writes_every_kinds_code_from_the_synthesize_prompt_alone(
    spec_file, twice
):
    """The stand-in (tests/lm/competent_standin.py) reads only the prompt: where the cup, body
    or hand is, how an axis's "up" is read, what several objects of a type mean and which
    numpy names may be used. Its code must pass the checks and give the vocabulary's own
    values on the scene's set, for every kind over every object type and axis; `twice` adds a
    second object of the last type (one cell, or 0.3 m, along x), where the average and the
    nearest differ."""
    from algae.domains import domain_for
    from algae.features.values import code_values_many
    from tests.lm.competent_standin import feature_code

    train = sample_scenes(load_benchmark(ROOT / "scenes" / spec_file), 0, 1, set_size=30)[0]
    if twice:
        first = train.objects[-1]
        step = 1.0 if train.kind == "grid" else 0.3
        moved = (first.position[0] + (step if first.position[0] < 1 else -step),)
        again = SceneObject(first.type, first.color, moved + tuple(first.position[1:]))
        train = dataclasses.replace(train, objects=(*train.objects, again))
    domain = domain_for(train.kind)
    states = domain.trajectory_set(train).states
    specs = _vocabulary_specs(train)
    codes = [
        feature_code(synthesize_prompt(PROMPTS, train, s.name, domain.describe(s)).user)
        for s in specs
    ]
    values = code_values_many([(code, [(train, states)]) for code in codes])
    for spec, got in zip(specs, values, strict=True):
        assert not isinstance(got, Exception), f"{spec.name}: {got}"
        expected = domain.state_features(train, states, spec)
        assert np.allclose(got[0], expected, atol=1e-9), spec.name


@pytest.mark.parametrize(
    ("spec_file", "feature", "documented"),
    [
        ("jaco_vase.yaml", "xy_proximity(vase, r=0.2)", "The end effector (the cup) is at [88:91]"),
        ("jaco_vase.yaml", "tilt(z)", "stored row by row"),
        ("jaco_vase.yaml", "distance(vase)", "a distance to a type is the distance to its nearest"),
        ("spot_sleeping_cat.yaml", "hand_tilt(x)", "the z components of its x, y and z axes"),
        ("spot_sleeping_cat.yaml", "hand_distance(cat)", "[3:6] the hand's xyz"),
        ("gridrobot_spill.yaml", "distance(oil_spill)", "a distance to a type means the average"),
        ("gridrobot_spill.yaml", "proximity(oil_spill, r=1.5)", " sqrt,"),
    ],
)
def test_a_prompt_that_stops_documenting_what_code_needs_is_caught(spec_file, feature, documented):
    """Each fact the stand-in needs, taken out of the prompt, leaves it unable to write the
    code: the test above then fails, as a real model would then guess."""
    from algae.domains import domain_for
    from algae.features.spec import parse_name
    from tests.lm.competent_standin import PromptGap, feature_code

    train = sample_scenes(load_benchmark(ROOT / "scenes" / spec_file), 0, 1, set_size=30)[0]
    spec = parse_name(feature, "test")
    user = synthesize_prompt(PROMPTS, train, spec.name, domain_for(train.kind).describe(spec)).user
    assert documented in user
    feature_code(user)  # as the prompt is, the code can be written
    with pytest.raises(PromptGap):
        feature_code(user.replace(documented, " ... "))


@pytest.mark.parametrize(
    "spec_file", ["gridrobot_spill.yaml", "jaco_vase.yaml", "spot_sleeping_cat.yaml"]
)
def test_a_competent_models_scene_only_answers_parse_and_can_be_coded(spec_file):
    """The stand-in's LM-Feature and LM-Reward answers read as the baselines read them, and
    each feature they name can be written from its synthesize prompt."""
    from algae.lm.parsing import parse_feature_list
    from tests.lm.competent_standin import feature_code, scene_only_answer

    train = sample_scenes(load_benchmark(ROOT / "scenes" / spec_file), 0, 1, set_size=30)[0]
    for query in ("lm_feature", "lm_reward"):
        user = render(PROMPTS, train.kind, query, **scene_fields(train, 0)).user
        answer = scene_only_answer(user, with_weights=query == "lm_reward")
        features = parse_feature_list(json.dumps(answer), query == "lm_reward")
        assert len(features) >= len(train.object_types())
        for f in features:
            if f["name"] != "distance(goal)":
                feature_code(synthesize_prompt(PROMPTS, train, f["name"], f["description"]).user)
