"""The static checks' words to a model: what code may use, and what to use instead."""

import re

import pytest

from algae.features import codecheck
from tests.feature_source import body


def test_every_function_offered_instead_of_a_refused_one_is_allowed():
    """Each entry of NUMPY_INSTEAD names a function the allowlist leaves out, and offers only
    functions it allows: the hint cannot send a model to another refusal."""
    allowed = codecheck.NUMPY_FUNCTIONS | codecheck.NUMPY_TYPES
    for refused, instead in codecheck.NUMPY_INSTEAD.items():
        assert refused not in allowed, refused
        offered = re.findall(r"np\.(\w+)", instead)
        assert all(name in allowed for name in offered), (refused, offered)


@pytest.mark.parametrize(
    ("line", "hint"),
    [
        ("return np.vstack([states[:, 0]])[0]", "np.concatenate or np.stack would do"),
        ("return np.sort(states[:, 0])", "np.argsort with np.take would do"),
        ("return np.nonzero(states[:, 0])[0]", "np.where would do"),
    ],
)
def test_a_refused_numpy_function_is_answered_with_what_would_do(line, hint):
    (problem,) = codecheck.check_feature_code(body(line))
    assert "is not on the allowlist" in problem.reason and hint in problem.reason


def test_a_refusal_without_an_alternative_says_only_what_was_refused():
    (problem,) = codecheck.check_feature_code(body("return np.fromfile('x')"))
    assert problem.reason.endswith("'np.fromfile' is not on the allowlist")
