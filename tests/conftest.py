"""What every test shares: a code-feature runner of its own (algae/features/values.py)."""

import pytest

from algae.features.values import CodeFeatureRunner, run_code_with


@pytest.fixture(autouse=True)
def fresh_runner():
    """A runner in charge for the test alone: values memoized within the test, none across."""
    with run_code_with(CodeFeatureRunner()) as runner:
        yield runner
