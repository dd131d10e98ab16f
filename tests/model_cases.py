"""Profiles shared by the core tests (MODEL.md's worked example road)."""

import numpy as np

DX = 5e-5


def sine_profile(n=4000, dx=DX, amplitude=0.2e-3, wavelength=5e-3):
    """z_j = A sin(2 pi j dx / lambda), the worked example's road."""
    return amplitude * np.sin(2 * np.pi * np.arange(n) * dx / wavelength)
