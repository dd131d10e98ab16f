"""Fixtures of the sweep tests: small configs that run in a fraction of a second."""

import copy
import sys
from pathlib import Path

import numpy as np
import pytest

WS = {"radius": 0.029, "width": 0.060, "load": 130.67, "speed": 4.31}


def profiles_config(tmp_path, profiles, **changes):
    """A synchronous config of the WS tire on ``profiles`` (K 3e8, C 1e4, mu_loc 1e-3,
    no axes), the output in tmp_path; ``changes`` replace top-level sections."""
    c = {
        "output": str(tmp_path / "grid.nc"),
        "model": {"mu_loc": 1.0e-3},
        "tire": dict(WS),
        "rubber": {"K": 3.0e8, "C": 1.0e4},
        "profiles": copy.deepcopy(profiles),
        "execution": {"scheduler": "synchronous"},
    }
    c.update(copy.deepcopy(changes))
    return c


def write_text_profile(path, n=1600, dx=5e-5, amplitude=0.2e-3, wavelength=5e-3):
    """A sine profile as a two-column text file in mm (x, z)."""
    x = np.arange(n) * dx
    z = amplitude * np.sin(2 * np.pi * x / wavelength)
    np.savetxt(path, np.column_stack([x * 1e3, z * 1e3]), delimiter=",", header="x,z",
               comments="")
    return path


@pytest.fixture
def small_config(tmp_path):
    """A dict config: two surrogates and a text file, K x C x mu_loc, synchronous."""
    prof_dir = tmp_path / "profiles"
    prof_dir.mkdir()
    write_text_profile(prof_dir / "s0.csv")
    return {
        "output": "out/grid.nc",
        "model": {"kinematics": "patch", "geometry": "deformed", "mu_loc": 1.0e-3},
        "tire": dict(WS),
        "rubber": {"K": 3.0e8, "C": 1.0e4},
        "profiles": [
            {"surrogate": "E1", "length": 0.1, "dx": 1.0e-4, "seed": 1},
            {"name": "tile", "surrogate": "Tile", "length": 0.1, "dx": 1.0e-4, "seed": 2},
            {"name": "s0", "file": "profiles/s0.csv", "units": "mm"},
        ],
        "sweep": {"K": [2.0e8, 3.0e8], "C": {"start": 0.0, "stop": 1.0e4, "num": 2},
                  "mu_loc": [0.0, 1.0e-3, 5.0]},
        "execution": {"scheduler": "synchronous"},
    }


@pytest.fixture
def write_config(tmp_path):
    """Write a dict config as YAML in tmp_path and return its path."""
    import yaml

    def write(config, name="sweep.yaml"):
        path = tmp_path / name
        path.write_text(yaml.safe_dump(copy.deepcopy(config), sort_keys=False))
        return path

    return write


def run_cli(*args, timeout=300, **kwargs):
    """Run ``python -m rrm_fast.sweep ARGS`` in a subprocess; returns CompletedProcess."""
    import subprocess

    return subprocess.run([sys.executable, "-m", "rrm_fast.sweep", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, **kwargs)


@pytest.fixture
def cli():
    return run_cli


REPO = Path(__file__).resolve().parents[2]
