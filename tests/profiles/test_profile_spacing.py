"""The ISO interval chosen from the data, undefined MPD explained, the 1 mm road profile (#10)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers import assert_in, raises, squash
from rrm_fast.errors import ProfileError
from rrm_fast.profiles import (
    Profile,
    iso_spacing,
    load_profile,
    sine_profile,
    synthetic_profile,
    texture_measures,
)
from rrm_fast.profiles.__main__ import EXIT_NO_MPD, main
from rrm_fast.profiles.texture import mean_profile_depth

ROOT = Path(__file__).resolve().parents[2]


def run_cli(*args, cwd):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "rrm_fast.profiles", *map(str, args)],
                          capture_output=True, text=True, env=env, cwd=cwd, timeout=120)


@pytest.fixture(scope="module")
def road(tmp_path_factory):
    """A 20 m road profile at 1 mm, written as a laser would: header Distance_m,Profile_mm."""
    truth = synthetic_profile(20.0, 1e-3, mpd=0.8e-3, band=(4e-3, 50e-3), seed=11, name="road")
    x = np.arange(truth.n) * 1e-3
    z = truth.z + 2e-3 + 1e-3 * x  # an offset and a 0.1 % grade, as on a road
    path = tmp_path_factory.mktemp("road") / "ProfileData.csv"
    np.savetxt(path, np.column_stack([x, z * 1e3]), delimiter=",", fmt=("%.3f", "%.4f"),
               header="Distance_m,Profile_mm", comments="")
    return truth, path


def test_a_raw_1_mm_road_profile_read_with_no_options(road, tmp_path):
    truth, path = road
    direct = texture_measures(truth, spacing=1e-3)  # the ISO chain at 1.0 mm, on the heights
    assert direct.spacing == 1e-3 and direct.valid_segments == 200
    prof = load_profile(path)
    assert prof.length == pytest.approx(20.0) and prof.dx == pytest.approx(1e-3)
    t = texture_measures(prof)
    assert t.spacing == 1e-3 and t.note == ""
    assert t.mpd == pytest.approx(direct.mpd, rel=0.01)
    assert t.rsk == pytest.approx(direct.rsk, abs=0.01)
    res = run_cli(path, "--json", cwd=tmp_path)
    assert res.returncode == 0 and res.stderr == ""
    (record,) = json.loads(res.stdout)
    assert record["mpd_mm"] == pytest.approx(direct.mpd * 1e3, rel=0.01)
    assert record["spacing_mm"] == 1.0 and record["valid_segments"] == record["n_segments"] == 200
    assert record["length_mm"] == pytest.approx(20000.0)
    table = run_cli(path, cwd=tmp_path)
    head, row = table.stdout.splitlines()
    assert "ISO mm" in head and row.split()[4] == "1.0"


def test_the_interval_is_chosen_from_the_spacing():
    assert iso_spacing(5e-5) == 0.5e-3 and iso_spacing(0.5e-3) == 0.5e-3
    assert iso_spacing(0.7e-3) == 1e-3 and iso_spacing(1e-3 * (1 + 1e-12)) == 1e-3
    assert iso_spacing(2e-3, 2e-3) == 2e-3  # given: used as it is
    with raises(ProfileError, match="measured at a spacing of 2 mm, coarser than ISO 13473-1 allows .* spacing=0.002"):
        iso_spacing(2e-3)
    with raises(ProfileError, match=r"spacing=-1: the MPD interval must be a positive length"):
        iso_spacing(1e-4, -1.0)
    p = sine_profile(0.3, 0.7e-3, amplitude=1e-4, wavelength=20e-3)
    assert texture_measures(p).spacing == 1e-3
    assert mean_profile_depth(p)[0] == texture_measures(p).mpd


def test_coarser_than_1_mm_keeps_the_other_measures():
    p = sine_profile(0.6, 2e-3, amplitude=1e-3, wavelength=40e-3)
    t = texture_measures(p)
    assert np.isnan(t.mpd) and np.isnan(t.spacing) and t.n_segments == 0
    assert_in(t.note, "MPD undefined: the profile was measured at a spacing of 2 mm, coarser than ISO 13473-1 allows")
    assert t.rq == pytest.approx(1e-3 / np.sqrt(2), rel=1e-3) and np.isfinite(t.rsk)
    assert np.isfinite(t.rms_slope) and np.isfinite(t.rku)
    with raises(ProfileError, match="coarser than ISO 13473-1 allows"):
        mean_profile_depth(p)
    forced = texture_measures(p, spacing=2e-3)
    assert forced.spacing == 2e-3 and forced.n_segments == 6 and np.isfinite(forced.mpd)


def test_undefined_mpd_keeps_rsk_and_rms_slope():
    """What the sweep calls: texture_measures(profile, spike_alpha=...)."""
    short = sine_profile(0.02, 1e-3, amplitude=1e-4, wavelength=5e-3)
    t = texture_measures(short, spike_alpha=6.0)
    assert np.isnan(t.mpd) and np.isnan(t.etd)
    assert np.isfinite(t.rsk) and np.isfinite(t.rms_slope) and t.rq > 0
    assert_in(t.note, "MPD undefined: 0 of 0 segments valid: the profile is 20 mm long, shorter than "
                      "one 100 mm segment of ISO 13473-1")
    # Every segment spiky: MPD undefined with the count of each reason, roughness kept.
    spiky = sine_profile(0.2, 5e-5, amplitude=1e-4, wavelength=5e-3)
    z = spiky.z.copy()
    for k in range(0, z.size, 200):  # a 3 mm spike, 0.5 mm wide, every 10 mm
        z[k:k + 10] += 3e-3
    t = texture_measures(Profile(z=z, dx=spiky.dx))
    assert np.isnan(t.mpd) and np.isfinite(t.rsk)
    assert_in(t.note, "0 of 2 segments valid: 2 have more than 5 % spikes (alpha = 3)",
              "raise spike_alpha (spike_alpha=6 for chipseal)")


def test_every_value_a_spike_is_an_undefined_mpd_not_an_error():
    p = Profile(z=np.where(np.arange(400) % 2, 1e-3, -1e-3), dx=0.5e-3)
    t = texture_measures(p)
    assert np.isnan(t.mpd) and t.valid_segments == 0 and t.spike_fraction == 1.0
    assert_in(t.note, "0 of 2 segments valid: 2 have more than 5 % spikes")


def test_a_20_mm_profile_exits_non_zero_naming_the_segments(tmp_path):
    x = np.arange(20001) * 1e-3  # 20 mm at 1 um
    path = tmp_path / "short.csv"
    np.savetxt(path, np.column_stack([x, 0.2 * np.sin(2 * np.pi * x / 5)]), delimiter=",",
               header="x_mm,z_mm", comments="")
    res = run_cli(path, cwd=tmp_path)
    assert res.returncode == EXIT_NO_MPD == 3
    assert "Traceback" not in res.stderr and len(res.stderr.splitlines()) == 1
    assert res.stderr.startswith("error: ")
    assert_in(res.stderr, "short.csv: MPD undefined: 0 of 0 segments valid: the profile is 20 mm "
                          "long, shorter than one 100 mm segment", "check --x-units")
    row = res.stdout.splitlines()[1].split()
    assert Path(row[0]).name == "short.csv" and row[1] == "-" and row[3] == "0/0"
    assert row[6] != "-" and row[7] != "-"  # Rq and Rsk are still printed
    res = run_cli(path, "--json", cwd=tmp_path)
    (record,) = json.loads(res.stdout)
    assert res.returncode == 3 and record["mpd_mm"] is None and record["rsk"] is not None
    assert squash(record["note"]) in squash(res.stderr)


def test_exit_status_of_a_mix(tmp_path, capsys):
    good = tmp_path / "good.npy"
    np.save(good, 1e3 * sine_profile(0.2, 5e-5, amplitude=1e-4, wavelength=5e-3).z)
    short = tmp_path / "short.npy"
    np.save(short, 1e3 * sine_profile(0.05, 5e-5, amplitude=1e-4, wavelength=5e-3).z)
    assert main([str(good), "--dx", "0.05"]) == 0
    assert main([str(good), str(short), "--dx", "0.05"]) == 3
    assert main([str(good), str(short), str(tmp_path / "missing.csv"), "--dx", "0.05"]) == 1
    capsys.readouterr()


def test_spacing_errors_speak_the_interface(tmp_path, capsys):
    p = sine_profile(0.3, 1e-3, amplitude=1e-4, wavelength=20e-3)
    with raises(ProfileError, match=r"coarser than the interval spacing=0\.0005; pass spacing=0\.001 "
                                    r"\(ISO allows 0\.5 or 1\.0 mm\), pass spacing=None"):
        texture_measures(p, spacing=0.5e-3)
    path = tmp_path / "p.npy"
    np.save(path, p.z * 1e3)
    assert main([str(path), "--dx", "1", "--spacing", "0.5"]) == 2  # a bad option value
    err = capsys.readouterr().err
    assert err.startswith("error: ")
    assert_in(err, "p: the profile was measured at a spacing of 1 mm, coarser than the interval "
                   "--spacing 0.5; pass --spacing 1", "leave out --spacing")
    assert "spacing=" not in err


def test_help_documents_the_exit_statuses():
    res = run_cli("--help", cwd=ROOT)
    text = squash(res.stdout)
    assert_in(text, "3 if every file was read but some has no valid ISO 13473-1 segment",
              "1 if a file could not be read", "'warning:' line", "ISO mm")
