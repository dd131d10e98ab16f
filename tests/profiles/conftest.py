"""Shared fixtures of the profile tests."""

import pytest

from rrm_fast.profiles import captif_paths, load_profile

#: captif-slp 0.22 MPD [mm] (0.5 mm resampling, its plate detection, alpha = 6).
CAPTIF_REFERENCE_MPD_MM = {"station_0": 3.2778, "station_1": 3.0332, "station_10": 3.4202}


@pytest.fixture(scope="session")
def captif_profiles():
    """The three bundled CAPTIF profiles, plates cut (default), alpha = 6."""
    return {k: load_profile(p, spike_alpha=6.0) for k, p in captif_paths().items()}
