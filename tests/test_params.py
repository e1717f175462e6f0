"""params.yaml values: checked numbers, counts and seeds, or an error naming the field."""

from pathlib import Path

import pytest

from algae.errors import AlgaeError
from algae.lm.factory import make_session
from algae.params import number, seed_list, whole_number

WHERE = Path("params.yaml")


@pytest.mark.parametrize(
    ("value", "bounds", "expected"),
    [
        (float("nan"), {}, "should be a finite number, got nan"),
        (float("inf"), {}, "should be a finite number"),
        ("0.1", {}, "should be a finite number, got '0.1'"),
        (True, {}, "should be a finite number"),
        (-1.0, {"at_least": 0}, "is -1.0, expected at least 0"),
        (5, {"at_least": 0, "at_most": 1}, "is 5, expected at most 1"),
    ],
)
def test_a_bad_number_names_the_field(value, bounds, expected):
    with pytest.raises(AlgaeError, match=f"params.yaml: field 'irl.l2' {expected}"):
        number({"irl.l2": value}, "irl.l2", WHERE, **bounds)


@pytest.mark.parametrize(
    ("value", "expected"),
    [(2.7, "should be a whole number"), ("three", "should be a whole number"), (0, "at least 1")],
)
def test_a_bad_count_names_the_field(value, expected):
    with pytest.raises(AlgaeError, match=f"field 'demos.per_scene' .*{expected}"):
        whole_number({"demos.per_scene": value}, "demos.per_scene", WHERE, at_least=1)
    assert whole_number({"n": 3}, "n", WHERE, at_least=1) == 3


@pytest.mark.parametrize("seeds", [[0, 0], [], "abc", 3, [-1], [0.5], [True]])
def test_seeds_must_be_distinct_non_negative_integers(seeds):
    with pytest.raises(AlgaeError, match="field 'seeds' should list distinct"):
        seed_list({"seeds": seeds}, WHERE)
    assert seed_list({"seeds": [2, 0]}, WHERE) == [2, 0]


@pytest.mark.parametrize(
    ("lm", "expected"),
    [
        ({"cache": None}, "field 'lm.cache' should be a folder path, got None"),
        ({"max_reasks": "two"}, "params: lm: field 'max_reasks' should be a whole number"),
        ({"backend": "anthropic", "anthropic": {"model": "m", "max_tokens": "many"}}, "max_tokens"),
        (
            {"backend": "anthropic", "anthropic": {"model": "m", "max_tokens": 9, "timeout": -1}},
            "field 'timeout' is -1, expected at least 0.1",
        ),
    ],
)
def test_bad_lm_params_are_named(tmp_path, lm, expected):
    section = {"backend": "offline", "offline": {"prior": "none"}, "cache": str(tmp_path), **lm}
    with pytest.raises(AlgaeError, match=expected):
        make_session(section, "propose")
