"""Loud cleaning: a step touching more than LOUD_FRACTION of the samples warns (#10)."""

import json
import warnings

import numpy as np
import pytest

from helpers import assert_in, squash, warns
from rrm_fast.errors import CleaningWarning, RRMWarning
from rrm_fast.profiles import CLEANING_STEPS, LOUD_FRACTION, Profile, captif_paths, load_profile
from rrm_fast.profiles.__main__ import main
from rrm_fast.profiles.clean import QUIET_STEPS, clean, loud_steps
from rrm_fast.profiles.profile import CleaningStep


def sine(n=2000, dx=1e-4):
    x = np.arange(n) * dx
    return x, 1e-4 * np.sin(2 * np.pi * x / 5e-3)


def cleaned_quietly(*args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("error", RRMWarning)
        return clean(*args, **kwargs)


def test_warning_class_is_in_the_family():
    assert issubclass(CleaningWarning, RRMWarning) and issubclass(CleaningWarning, UserWarning)
    assert LOUD_FRACTION == 0.10


@pytest.mark.parametrize("fraction, loud", [(0.09, False), (0.11, True)])
def test_dropouts_warn_above_the_threshold(fraction, loud):
    x, z = sine()
    z[: int(fraction * z.size)] = np.nan
    if loud:
        with warns(CleaningWarning, r"p\.csv: cleaning step dropouts: 220 of 2000 samples \(11\.0 %\) "
                                    r"were dropouts .* filled by interpolation"):
            clean(x, z, label="p.csv")
    else:
        report = cleaned_quietly(x, z, label="p.csv")[3]
        assert {s.name: s.touched for s in report}["dropouts"] == 180


def test_spikes_warn_and_name_the_units_options():
    x, z = sine()
    z[::4] += 5e-3  # a 5 mm spike every fourth sample
    with warns(CleaningWarning, r"cleaning step spikes: \d+ of 2000 samples .* wrong column units "
                                r"\(x_units, z_units\) .*pass spike_alpha=6 for chipseal"):
        clean(x, z)


def test_sort_and_duplicates_warn():
    x, z = sine(200)
    with warns(CleaningWarning, "cleaning step sort: 200 of 200 samples"):
        clean(x[::-1].copy(), z[::-1].copy())
    xd = np.repeat(x[:100], 2)
    with warns(CleaningWarning, r"cleaning step duplicates: 100 of 200 samples \(50\.0 %\) repeated a distance"):
        clean(xd, np.repeat(z[:100], 2))


def test_quiet_steps_never_warn():
    # Resampling an uneven profile touches every sample, detrending always does, and an
    # x_range removes what was asked: none of them warns.
    x, z = sine()
    x = x + np.where(np.arange(x.size) % 2, 1e-6, 0.0)
    report = cleaned_quietly(x, z + 0.3 * x, x_range=(0.0, 0.05))[3]
    counts = {s.name: s.touched for s in report}
    assert counts["cut_range"] > 0.7 * 2000 and counts["resample"] > 0 and counts["detrend"] > 0
    assert set(QUIET_STEPS) == {"cut_range", "resample", "detrend"}
    assert loud_steps(report) == []


def test_loud_steps_is_the_rule():
    steps = [CleaningStep("spikes", 11, "", 100), CleaningStep("dropouts", 10, "", 100),
             CleaningStep("detrend", 100, "", 100), CleaningStep("sort", 5, "", 0)]
    assert [s.name for s in loud_steps(steps)] == ["spikes"]
    assert [s.name for s in loud_steps(steps, fraction=0.05)] == ["spikes", "dropouts"]
    assert CleaningStep("x", 1, "", 4).fraction == 0.25 and np.isnan(CleaningStep("x", 1).fraction)


def test_bundled_captif_scans_are_quiet(captif_profiles):
    # Real laser scans: 5-7 % dropouts and 5-6 % plates, below the threshold.
    for path in captif_paths().values():
        with warnings.catch_warnings():
            warnings.simplefilter("error", RRMWarning)
            load_profile(path, spike_alpha=6.0)


def test_cleaning_counts_summary(captif_profiles):
    prof = captif_profiles["station_0"]
    counts = prof.cleaning_counts
    assert tuple(counts) == CLEANING_STEPS
    assert counts == {"sort": 0, "duplicates": 0, "cut_plates": 2839, "cut_range": 0,
                      "dropouts": 2328, "spikes": 686, "resample": 48865, "detrend": 48865}
    assert all(type(v) is int for v in counts.values())
    assert prof.samples_read == 51067
    assert {s.name: s.samples for s in prof.report}["cut_plates"] == 51067
    # A profile that was never cleaned has all steps at 0.
    synthetic = Profile(z=np.zeros(4), dx=1e-4)
    assert synthetic.cleaning_counts == dict.fromkeys(CLEANING_STEPS, 0) and synthetic.samples_read == 4


def test_cli_prints_each_warning_on_one_line(tmp_path, capsys):
    x = np.arange(4000) * 0.05  # mm
    z = 0.3 * np.sin(2 * np.pi * x / 10)
    z[::3] = np.nan  # a third of the heights are dropouts ...
    path = tmp_path / "holey.csv"
    np.savetxt(path, np.column_stack([x, z]), delimiter=",", header="x_mm,z_mm", comments="")
    args = [str(path), "--max-dropout", "0.5", "--max-segment-dropout", "0.5"]
    code = main(args)
    out, err = capsys.readouterr()
    assert code == 0  # ... which is a warning, not a failure
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("warning: ")
    assert_in(lines[0], "holey.csv: cleaning step dropouts: 1334 of 4000 samples (33.4 %)",
              "--max-dropout is the limit")
    assert "holey.csv" in out  # the file is still measured
    code = main(args + ["--json"])
    out, err = capsys.readouterr()
    (record,) = json.loads(out)
    assert len(record["warnings"]) == 1 and squash(record["warnings"][0]) in squash(err)
    assert record["cleaning_counts"]["dropouts"] == 1334
