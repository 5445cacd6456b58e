"""Shared fixtures: one test body runs on every backend (NumPy reference and Numba)."""

import pytest


def pytest_addoption(parser):
    parser.addoption("--validate", action="store_true", default=False,
                     help="also run the long physical validations (marker: validation)")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--validate"):
        return
    skip = pytest.mark.skip(reason="long validation: run with --validate")
    for item in items:
        if "validation" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(params=["numpy", "numba"])
def backend(request):
    """The kernel backend: every physics test runs on both."""
    return request.param


@pytest.fixture(scope="session")
def stratum_cache(tmp_path_factory):
    """One stratum cache for the tests that build small impact scenes, so that each of their
    strata is pluviated once per session (the user's own cache is left alone)."""
    return tmp_path_factory.mktemp("strata")
