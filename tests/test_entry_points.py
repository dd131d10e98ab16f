"""The console scripts and ``python -m rrm_fast`` reach the same command-line tools."""

import subprocess
import sys
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent
DATA = Path(__file__).resolve().parent.parent / "rrm_fast" / "data" / "captif"


@pytest.mark.parametrize("script, module", [("rrm-sweep", "rrm_fast.sweep"),
                                            ("rrm-texture", "rrm_fast.profiles"),
                                            ("rrm-report", "rrm_fast.report")])
def test_console_scripts_are_the_modules(script, module):
    path = BIN / script
    assert path.exists(), f"{script} is not installed: pyproject.toml [project.scripts]"
    a = subprocess.run([str(path), "--help"], capture_output=True, text=True, timeout=120)
    b = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True,
                       text=True, timeout=120)
    assert a.returncode == 0 == b.returncode
    assert a.stdout == b.stdout


def test_python_m_rrm_fast_dispatches():
    out = subprocess.run([sys.executable, "-m", "rrm_fast"], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0 and "sweep" in out.stdout and "texture" in out.stdout
    bad = subprocess.run([sys.executable, "-m", "rrm_fast", "swep"], capture_output=True,
                         text=True, timeout=60)
    assert bad.returncode == 2 and "unknown command 'swep'" in bad.stderr
    tex = subprocess.run([sys.executable, "-m", "rrm_fast", "texture",
                          str(DATA / "station_0.dat"), "--spike-alpha", "6"],
                         capture_output=True, text=True, timeout=120)
    assert tex.returncode == 0 and "station_0" in tex.stdout
