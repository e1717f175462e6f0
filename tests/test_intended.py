"""A recording author's intended preference: read from its file, and found (or not) in the
rewards a loop fitted, iteration by iteration."""

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from algae.artifact_rows import LearnedReward
from algae.errors import AlgaeError
from algae.features.spec import CODE, GOAL_DISTANCE, FeatureSpec
from algae.intended import (
    SAME_MEANING,
    Finding,
    Intended,
    StandIn,
    closest_parameter,
    expresses,
    found_at,
    found_markdown,
    named_as,
    read_intended,
    require_intended,
    same_meaning,
)

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "examples" / "jaco_people" / "intended.yaml"

CLEAR = Intended(
    "keep the cup from passing over the laptop",
    (("xy_proximity", "laptop", -1), ("xy_distance", "laptop", 1)),
)
NEAR_LAPTOP = FeatureSpec("xy_proximity", "laptop", 0.3)
LAPTOP_DISTANCE = FeatureSpec("xy_distance", "laptop")


def code(label: str) -> FeatureSpec:
    return FeatureSpec(
        kind=CODE, label=label, description="a feature", code="def feature(s, c): return 0"
    )


def reward(*terms: tuple[FeatureSpec, float]) -> LearnedReward:
    specs = (GOAL_DISTANCE, *(s for s, _ in terms))
    weights = np.array([-1.0, *(w for _, w in terms)])
    return LearnedReward(specs, tuple(s.name for s in specs), weights, -3.0, True)


def write(tmp_path, data, name="intended.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data) if name.endswith(".yaml") else json.dumps(data))
    return path


# --- reading ------------------------------------------------------------------------------


def test_the_shipped_file_reads_as_each_scenarios_words_and_accepted_features():
    intended = read_intended(SHIPPED)
    assert set(intended) == {"Laptop", "Table", "Person"}
    assert intended["Laptop"] == CLEAR
    assert ("distance", "person", 1) in intended["Person"].found_by
    assert all(sign in (1, -1) for i in intended.values() for _, _, sign in i.found_by)


def test_a_json_file_reads_too(tmp_path):
    data = {"Candle": {"said": "away", "found_by": [{"kind": "k", "object": "o", "sign": -1}]}}
    assert read_intended(write(tmp_path, data, "intended.json")) == {
        "Candle": Intended("away", (("k", "o", -1),))
    }


GOOD = {"kind": "xy_proximity", "object": "laptop", "sign": -1}


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        ("keep away", "scenario 'Laptop': expected {said: text, found_by: [...]}"),
        ({"found_by": [GOOD]}, "scenario 'Laptop': expected {said: text, found_by: [...]}"),
        ({"said": 3, "found_by": [GOOD]}, "scenario 'Laptop': expected {said: text"),
        ({"said": "x"}, "scenario 'Laptop': field 'found_by' should be a non-empty list"),
        ({"said": "x", "found_by": []}, "field 'found_by' should be a non-empty list"),
        ({"said": "x", "found_by": GOOD}, "field 'found_by' should be a non-empty list"),
        ({"said": "x", "found_by": [GOOD, {**GOOD, "sign": 2}]}, "found_by[1] should be"),
        ({"said": "x", "found_by": [{**GOOD, "sign": True}]}, "found_by[0] should be"),
        ({"said": "x", "found_by": [{**GOOD, "sign": "-1"}]}, "found_by[0] should be"),
        ({"said": "x", "found_by": [{**GOOD, "sign": 0}]}, "found_by[0] should be"),
        ({"said": "x", "found_by": [{**GOOD, "radius": 0.3}]}, "found_by[0] should be"),
        ({"said": "x", "found_by": [{"kind": "k", "sign": 1}]}, "found_by[0] should be"),
        ({"said": "x", "found_by": [{**GOOD, "object": 5}]}, "found_by[0] should be"),
        ({"said": "x", "found_by": ["xy_proximity(laptop)"]}, "found_by[0] should be"),
    ],
)
def test_a_bad_entry_is_refused_naming_the_file_the_scenario_and_the_field(
    tmp_path, entry, message
):
    path = write(tmp_path, {"Table": {"said": "low", "found_by": [GOOD]}, "Laptop": entry})
    with pytest.raises(AlgaeError) as caught:
        read_intended(path)
    assert str(caught.value).startswith(f"{path}: scenario 'Laptop'")
    assert message in str(caught.value)


def test_a_missing_or_malformed_file_is_refused_by_name(tmp_path):
    with pytest.raises(AlgaeError, match="intended preferences file not found"):
        read_intended(tmp_path / "nowhere.yaml")
    listed = tmp_path / "list.yaml"
    listed.write_text("- said: x\n")
    with pytest.raises(AlgaeError, match="expected a mapping"):
        read_intended(listed)


# --- naming and finding -------------------------------------------------------------------


def test_named_as_reads_a_vocabulary_feature_and_a_code_feature_named_like_one():
    assert named_as(NEAR_LAPTOP) == ("xy_proximity", "laptop")
    assert named_as(code("xy_proximity(laptop, r=0.287)")) == ("xy_proximity", "laptop")
    assert named_as(code("z_distance(fruit_bowl)")) == ("z_distance", "fruit_bowl")
    assert named_as(code("how close the cup passes over the laptop")) == (CODE, "")


def test_expresses_needs_an_accepted_feature_with_the_accepted_sign():
    assert expresses(reward((NEAR_LAPTOP, -2.0)), CLEAR)
    assert expresses(reward((LAPTOP_DISTANCE, 0.5)), CLEAR)
    assert not expresses(reward((NEAR_LAPTOP, 2.0)), CLEAR)  # drawn to the laptop: the opposite
    assert not expresses(reward((NEAR_LAPTOP, 0.0)), CLEAR)  # in the reward, but weighed nothing
    assert not expresses(reward((FeatureSpec("xy_proximity", "mug", 0.3), -2.0)), CLEAR)
    assert not expresses(reward((FeatureSpec("proximity", "laptop", 0.3), -2.0)), CLEAR)
    assert not expresses(reward(), CLEAR)


def test_a_code_feature_counts_by_a_vocabulary_style_label_and_not_by_free_words():
    assert expresses(reward((code("xy_proximity(laptop, r=0.3)"), -1.0)), CLEAR)
    assert not expresses(reward((code("xy_proximity(laptop, r=0.3)"), 1.0)), CLEAR)
    assert not expresses(reward((code("keeps the cup away from the laptop"), -1.0)), CLEAR)
    assert not expresses(reward((code("xy proximity to the laptop"), -1.0)), CLEAR)


def test_found_at_is_the_first_iteration_that_expresses_the_preference():
    wrong, right = reward((NEAR_LAPTOP, 3.0)), reward((NEAR_LAPTOP, -3.0))
    assert found_at([reward(), wrong, right, reward(), right], CLEAR) == Finding(2)
    assert found_at([right, reward()], CLEAR) == Finding(0)
    assert found_at([reward(), wrong, reward()], CLEAR) == Finding(None)
    assert found_at([], CLEAR) == Finding(None)


# --- stand-ins ------------------------------------------------------------------------------

#: the height above the bowl: on the scene of these tests, 0.07 m above the table
ABOVE_BOWL = FeatureSpec("z_distance", "fruit_bowl")
NEAR_TABLE_TOP = StandIn(FeatureSpec("height_above", "table", 0.07), 1)
LOW = Intended("keep the cup low over the table", (("height_above", "table", -1),))


def test_same_meaning_is_equality_up_to_scale_and_a_constant_and_gives_the_direction():
    accepted = np.random.default_rng(0).normal(size=500)
    assert same_meaning(3.0 * accepted - 2.0, accepted) == 1
    assert same_meaning(-0.5 * accepted + 7.0, accepted) == -1
    nearly = accepted.copy()
    nearly[0] += 0.05  # one trajectory of 500 differs
    assert same_meaning(nearly, accepted) == 0
    assert same_meaning(np.ones(500), accepted) == 0  # a constant means nothing
    assert 0 < SAME_MEANING < 1e-6


def test_closest_parameter_finds_the_height_at_which_two_features_coincide():
    heights = np.random.default_rng(1).uniform(0.0, 0.6, size=(300, 21))  # above a table top

    def above(r: float) -> np.ndarray:
        return np.abs(heights - r).sum(axis=1)

    found = closest_parameter(above(0.07), above, 0.0, 0.6)
    assert abs(found - 0.07) < 1e-6
    assert same_meaning(above(0.07), above(found)) == 1


def test_a_stand_in_expresses_the_preference_with_its_direction_and_is_said_apart():
    stand_ins = {ABOVE_BOWL.name: (NEAR_TABLE_TOP,)}
    low = reward((ABOVE_BOWL, -2.0))
    assert found_at([reward(), low], LOW, stand_ins) == Finding(1, ABOVE_BOWL.name, NEAR_TABLE_TOP)
    assert found_at([reward((ABOVE_BOWL, 2.0))], LOW, stand_ins) == Finding(None)  # the opposite
    flipped = {ABOVE_BOWL.name: (StandIn(NEAR_TABLE_TOP.accepted, -1),)}
    assert found_at([reward((ABOVE_BOWL, 2.0))], LOW, flipped).iteration == 0
    assert found_at([low], LOW) == Finding(None)  # no stand-in known: names alone
    assert not expresses(low, LOW)  # by name, never
    page = found_markdown(
        {("JACO", "Table", 0): [reward(), low]},
        {"Table": LOW},
        1,
        {("JACO", "Table", 0): stand_ins},
    )
    assert "through `z_distance(fruit_bowl)`: on this scene `height_above(table, r=0.07)`" in page
    assert "- Table: 0 of 1 runs, and 1 more through a stand-in" in page


def test_require_intended_names_a_scenario_nobody_stated(tmp_path):
    path = tmp_path / "intended.yaml"
    keys = [("JACO", "Laptop", 0), ("JACO", "Table", 1), ("JACO", "Laptop", 1)]
    require_intended(keys, {"Laptop": CLEAR, "Table": CLEAR}, path)  # nothing missing
    with pytest.raises(AlgaeError, match=f"{path}: no intended preference for scenario 'Table'"):
        require_intended(keys, {"Laptop": CLEAR}, path)


def test_found_markdown_says_where_each_run_found_it_and_counts_by_the_iteration():
    found = reward((NEAR_LAPTOP, -3.0))
    runs = {
        ("JACO", "Laptop", 1): [reward(), reward(), reward()],  # never
        ("JACO", "Laptop", 0): [reward(), found, found],  # added at iteration 0
        ("JACO", "Laptop", 2): [reward(), reward(), found],  # added at iteration 1
        ("JACO", "Table", 0): [found, found, found],  # there from the start
    }
    intended = {"Laptop": CLEAR, "Table": CLEAR}
    page = found_markdown(runs, intended, by_iteration=0)
    rows = [line for line in page.splitlines() if line.startswith("| Laptop") or "| Table" in line]
    assert [row.split(" | ")[:4] for row in rows] == [
        ["| Laptop", "0", CLEAR.said, "added at iteration 0"],
        ["| Laptop", "1", CLEAR.said, "no"],
        ["| Laptop", "2", CLEAR.said, "added at iteration 1"],
        ["| Table", "0", CLEAR.said, "initial"],
    ]
    assert "`distance(goal)` -1, `xy_proximity(laptop, r=0.3)` -3 |" in rows[0]
    assert "Found by iteration 0:" in page
    assert "- Laptop: 1 of 3 runs" in page and "- Table: 1 of 1 runs" in page
    later = found_markdown(runs, intended, by_iteration=1)
    assert "- Laptop: 2 of 3 runs" in later


def test_of_two_accepted_features_a_stand_in_means_the_one_its_sign_expresses():
    """A height above the bowl may mean 'low over the table' one way and 'high above the
    shelf' the other: the weight's sign picks which."""
    wanted = Intended("keep the cup high", (("z_distance", "shelf", 1),))
    both = {
        ABOVE_BOWL.name: (NEAR_TABLE_TOP, StandIn(FeatureSpec("z_distance", "shelf"), -1)),
    }
    assert found_at([reward((ABOVE_BOWL, -2.0))], wanted, both).stand_in == both[ABOVE_BOWL.name][1]
    assert found_at([reward((ABOVE_BOWL, 2.0))], wanted, both) == Finding(None)
