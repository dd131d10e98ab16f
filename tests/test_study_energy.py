"""The energy study (sweeps/energy/run.py) runs end to end in its quick mode.

The study itself takes about 40 s; ``--quick`` runs every part of the script on small
profiles and grids (about 10 s) and writes into a temporary folder, never over the
tracked results.md and figures/.
"""

from pathlib import Path

from helpers import run_study_quick

REPO = Path(__file__).resolve().parents[1]
STUDY = REPO / "sweeps" / "energy"
FIGURES = ("crr_vs_dissipation", "rolling_bias", "rolling_crr_C", "resolution",
           "crr_mpd_patch")


def test_energy_study_quick_mode_writes_its_report_elsewhere(tmp_path):
    run_study_quick(STUDY, tmp_path)
    text = (tmp_path / "results.md").read_text()
    for heading in ("## Answer", "## (a) Energy consistency", "## (b) Why `rolling` goes",
                    "## (c) Profile resolution", "## (d) What to choose",
                    "## (e) Calibration of crr_sem", "## What was run", "Quick mode"):
        assert heading in text, heading
    assert "nan" not in text.split("## (a)")[1].split("## (c)")[0].lower()
    for name in FIGURES:
        assert (tmp_path / "figures" / f"{name}.png").stat().st_size > 1000, name
    assert (tmp_path / "work" / "energy.nc").is_file()  # scratch output stays in work/
