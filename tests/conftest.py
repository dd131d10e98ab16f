"""Shared fixtures: the worked-example profile of MODEL.md and a compiled kernel."""

import pytest

import rrm_fast

from model_cases import sine_profile


@pytest.fixture(scope="session")
def sine():
    return sine_profile()


@pytest.fixture(scope="session")
def ws():
    """The WS cone preset's simulate() keyword arguments."""
    return rrm_fast.WS_CONE.kwargs()


@pytest.fixture(scope="session", autouse=True)
def compiled():
    """Compile (or load from cache) the kernel once, outside any hypothesis deadline."""
    rrm_fast.simulate(sine_profile(800, dx=2e-4), 2e-4, **rrm_fast.WS_CONE.kwargs())
