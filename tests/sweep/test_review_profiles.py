"""User review items 3-5 in a sweep's profile entries: the MPD interval from the measured
spacing of a resampled file, a non-ISO ``spacing`` marked in ``texture_note``, and a
``lines:`` stack resampled to more rows than it has with the default strip. Profiles are
resolved only (no cells run): well under a second."""


import numpy as np

import rrm_fast.sweep as sweep
from rrm_fast.sweep import store
from rrm_fast.sweep.grid import resolve_profiles

from conftest import profiles_config as config
from helpers import assert_in


def write_csv(path, dx, length=0.6):
    x = np.arange(int(round(length / dx))) * dx
    z = 0.5e-3 * np.sin(2 * np.pi * x / 40e-3) + 0.2e-3 * np.sin(2 * np.pi * x / 13e-3)
    np.savetxt(path, np.column_stack([x, 1e3 * z]), delimiter=",",
               header="Distance_m,Profile_mm", comments="")
    return str(path)


def textures(tmp_path, profiles):
    resolved = resolve_profiles(sweep.load_config(config(tmp_path, profiles)))
    return {sp.profile.name: store._texture(sp) for sp in resolved}


def test_a_resampled_coarse_file_gets_no_iso_mpd_and_other_intervals_are_marked(tmp_path):
    coarse = write_csv(tmp_path / "coarse.csv", 2e-3)
    fine = write_csv(tmp_path / "fine.csv", 0.25e-3)
    t = textures(tmp_path, [
        {"name": "coarse", "file": coarse, "dx": 5.0e-5},
        {"name": "forced", "file": coarse, "dx": 5.0e-5, "spacing": "2 mm"},
        {"name": "odd", "file": fine, "spacing": 0.7e-3},
        {"name": "iso", "file": fine, "spacing": "1 mm"},
    ])
    assert np.isnan(t["coarse"]["mpd"]) and np.isnan(t["coarse"]["mpd_spacing"])
    assert_in(t["coarse"]["texture_note"], "measured at a spacing of 2 mm",
              "set spacing: 0.002 to compute it anyway (not ISO)")
    assert t["forced"]["mpd_spacing"] == 2e-3 and np.isfinite(t["forced"]["mpd"])
    assert_in(t["forced"]["texture_note"], "MPD not ISO 13473-1", "spacing: 0.002")
    assert t["odd"]["mpd_spacing"] == 0.7e-3
    assert_in(t["odd"]["texture_note"], "MPD not ISO 13473-1: computed at an interval of 0.7 mm")
    assert t["iso"]["mpd_spacing"] == 1e-3 and t["iso"]["texture_note"] == ""


def test_lines_stack_takes_more_rows_than_it_has(tmp_path):
    lines = tmp_path / "lines"
    lines.mkdir()
    for r in range(5):
        write_csv(lines / f"l{r}.csv", 0.5e-3, length=0.12)
    for rows in (4, 5, 8, 10):
        resolved = resolve_profiles(sweep.load_config(config(
            tmp_path, [{"name": "stack", "lines": str(lines / "*.csv"), "dy": 0.015,
                        "rows": rows}])))
        (sp,) = resolved
        assert sp.profile.n_rows == rows
        assert abs(sp.profile.dy * rows - 0.075) < 1e-12
