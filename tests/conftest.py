"""Shared fixtures: the worked-example profile of MODEL.md and a compiled kernel."""

import numpy as np
import pytest

import rrm_fast

DX = 5e-5


def sine_profile(n=4000, dx=DX, amplitude=0.2e-3, wavelength=5e-3):
    """z_j = A sin(2 pi j dx / lambda), the worked example's road."""
    return amplitude * np.sin(2 * np.pi * np.arange(n) * dx / wavelength)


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
