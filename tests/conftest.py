"""What every test shares: a code-feature runner of its own (algae/features/values.py), and no
set store left behind by a stage a test ran (algae/domains/set_store.py)."""

import pytest

from algae.domains.set_store import use_set_store
from algae.features.values import CodeFeatureRunner, run_code_with


@pytest.fixture(autouse=True)
def fresh_runner():
    """A runner in charge for the test alone: values memoized within the test, none across."""
    with run_code_with(CodeFeatureRunner()) as runner:
        yield runner


@pytest.fixture(autouse=True)
def no_set_store():
    """A stage a test runs puts its params' set store in charge; the next test starts without."""
    yield
    use_set_store(None)
