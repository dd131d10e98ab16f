"""The temperature study (sweeps/temperature/run.py) runs end to end in its quick mode.

The study takes about a minute and a half on 2 cores; ``--quick`` runs every part of the
script on two short surrogates, a piece of one CAPTIF scan and five temperatures (about
10 s) and writes into a temporary folder, never over the tracked README.md, results.csv
and figures/.
"""

import csv
from pathlib import Path

from helpers import run_study_quick

REPO = Path(__file__).resolve().parents[1]
STUDY = REPO / "sweeps" / "temperature"
FIGURES = ("crr_temperature_ws_cone", "crr_temperature_car", "slope_temperature",
           "sensitivity_25C")


def test_temperature_study_quick_mode_writes_its_report_elsewhere(tmp_path):
    run_study_quick(STUDY, tmp_path)
    text = (tmp_path / "README.md").read_text()
    for heading in ("## Answer", "**Against ISO 28580.**", "not the same quantity",
                    "**Most temperature-sensitive surfaces**",
                    "## d ln Crr / dT at 25 degC", "## What was run", "Quick mode"):
        assert heading in text, heading
    assert "nan" not in text.split("## Answer")[1].split("## Figures")[0].lower()
    with open(tmp_path / "results.csv") as f:
        rows = list(csv.DictReader(f))
    # 3 profiles x 2 kinematics x 2 tires x 5 temperatures, every cell ran
    assert len(rows) == 60 and {r["tire"] for r in rows} == {"WS cone", "car"}
    patch = [r for r in rows if r["kinematics"] == "patch" and r["profile"] == "F"
             and r["temperature_degC"] == "25.00"]
    assert all(float(r["dlncrr_dT_per_K"]) < -0.008 for r in patch)  # steeper than ISO
    for name in FIGURES:
        assert (tmp_path / "figures" / f"{name}.png").stat().st_size > 1000, name
    assert (tmp_path / "work" / "temperature.nc").is_file()  # scratch output in work/
