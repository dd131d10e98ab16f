"""Shared fixtures of the profile tests."""

import pytest

from rrm_fast.profiles import captif_paths, load_profile

@pytest.fixture(scope="session")
def captif_profiles():
    """The three bundled CAPTIF profiles, plates cut (default), alpha = 6."""
    return {k: load_profile(p, spike_alpha=6.0) for k, p in captif_paths().items()}
