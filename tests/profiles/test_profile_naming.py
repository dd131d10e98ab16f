"""Messages speak the interface they reach: Python keywords, command-line flags, config keys."""

import re

import numpy as np
import pytest

from helpers import assert_in, raises
from rrm_fast.errors import ProfileError
from rrm_fast.profiles import CleaningOptions, load_profile, naming
from rrm_fast.profiles.__main__ import build_parser, main


def test_rendering_in_each_interface():
    assert naming.current() == "python"
    assert naming.setting("spacing", 1e-3) == "spacing=0.001"
    assert naming.setting("dx", 5e-5) == "dx=5e-5"
    assert naming.use("cut_plates", False) == "pass cut_plates=False"
    assert naming.arg("dx") == "dx="
    with naming.interface("cli"):
        assert naming.current() == "cli"
        assert naming.setting("spacing", 1e-3) == "--spacing 1"
        assert naming.setting("x_range", (0.01, 0.19)) == "--x-range 10 190"
        assert naming.setting("max_bytes", 3 * 2**30) == "--max-bytes 3221225472"
        assert naming.name("spike_alpha") == "--spike-alpha"
        assert naming.use("cut_plates", False) == "pass --no-cut-plates"
        assert naming.use("sort", True) == "leave out --no-sort"
        assert naming.length_unit() == "mm"
        assert naming.setting("texture_only_python", 1.0) == "texture_only_python=1"
    with naming.interface("config"):
        assert naming.setting("despike", False) == "despike: false"
        assert naming.use("spike_alpha", 6.0) == "set spike_alpha: 6"
        assert naming.setting("spacing", 1e-3) == "spacing: 0.001"  # a profile entry's key
        assert naming.setting("max_segment_spikes", 0.1) == "max_segment_spikes=0.1"
    assert naming.current() == "python"
    with pytest.raises(ValueError):
        with naming.interface("fortran"):
            pass


def test_every_flag_named_exists():
    flags = {opt for action in build_parser()._actions for opt in action.option_strings}
    for flag, kind in naming._FLAGS.values():
        for f in (flag.values() if kind == "bool" else [flag]):
            assert f is None or f in flags, f


@pytest.mark.parametrize("args, python, cli", [
    (dict(dx=-1e-4), "cleaning option dx = -0.0001 must be a positive spacing [m], or None",
     "--dx -0.1 must be a positive spacing [mm] (leave --dx out for the median spacing)"),
    (dict(x_range=(0.19, 0.01)), "cleaning option x_range = (0.19, 0.01) must be (start, end)",
     "--x-range 190 10 must be START END with START < END [mm]"),
    (dict(spike_alpha=0.0), "cleaning option spike_alpha = 0.0 must be a positive factor",
     "--spike-alpha 0 must be a positive factor"),
])
def test_option_errors_in_python_and_on_the_command_line(args, python, cli):
    with raises(ProfileError, match=re.escape(python)):
        CleaningOptions(**args)
    with naming.interface("cli"), pytest.raises(ProfileError) as info:
        CleaningOptions(**args)
    assert_in(str(info.value), cli)


def test_cleaning_errors_reach_the_command_line_as_flags(tmp_path, capsys):
    p = tmp_path / "uneven.csv"
    p.write_text("0,1\n1,2\n2.5,3\n3,1\n")
    with raises(ProfileError, match=r"resample=False; pass resample=True"):
        load_profile(p, resample=False)
    assert main([str(p), "--no-resample"]) == 1
    assert_in(capsys.readouterr().err, "and --no-resample; leave out --no-resample")
    q = tmp_path / "q.csv"
    q.write_text("\n".join(f"{i},{np.sin(i)}" for i in range(200)))
    assert main([str(q), "--x-range", "500", "600"]) == 1
    err = capsys.readouterr().err
    assert_in(err, "--x-range 500 600 keeps fewer than 2 samples of a profile spanning 0 mm to 199 mm",
              "(in mm)")
    assert main([str(q), "--cut-plates"]) == 1
    assert_in(capsys.readouterr().err, "--cut-plates needs --plate-threshold [mm]", "use --x-range")
