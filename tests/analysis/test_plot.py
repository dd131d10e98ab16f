"""Every plot function runs (Agg) and writes non-empty PNG and SVG files."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from rrm_fast import plot  # noqa: E402
from rrm_fast.errors import RRMError  # noqa: E402
from synthetic_results import raises  # noqa: E402


def written(path):
    files = [path.with_name(path.name + ".png"), path.with_name(path.name + ".svg")]
    for f in files:
        assert f.is_file() and f.stat().st_size > 1000, f
    return files


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def test_crr_mpd(planted, tmp_path):
    measured = {"S1": 0.09, "S2": 0.095, "S3": 0.1}
    fig = plot.crr_mpd(planted, {"K": 3e8, "C": 1e4}, measured=measured,
                       measured_label="Crr_WS", path=tmp_path / "crr_mpd")
    assert len(fig.axes) == 2
    written(tmp_path / "crr_mpd")


def test_crr_measured(planted, tmp_path):
    measured = {p: 0.05 + 0.01 * i for i, p in enumerate(planted.profile.values)}
    plot.crr_measured(planted, measured, path=tmp_path / "crr_ws")
    written(tmp_path / "crr_ws")


def test_crr_parameters(planted, tmp_path):
    fig = plot.crr_parameters(planted, {"mu_loc": 1e-3}, path=tmp_path / "params")
    assert sum(ax.get_visible() for ax in fig.axes) == 3
    written(tmp_path / "params")


def test_contact_recomputes_from_stored_heights(simulated, tmp_path):
    plot.contact(simulated, "rough", {"K": 2e8, "C": 5e3}, step=400, path=tmp_path / "contact")
    written(tmp_path / "contact")


def test_crr_series(simulated, tmp_path):
    plot.crr_series(simulated, "medium", path=tmp_path / "crr_t")
    written(tmp_path / "crr_t")


def test_default_cell_picks_middle_values_and_mu_near_1e3(planted):
    cell = plot.default_cell(planted)
    assert cell == {"K": planted.K.values[3], "C": planted.C.values[3], "mu_loc": 1e-3}


def test_unknown_profile_is_an_error(simulated):
    with raises(RRMError, "not in the result"):
        plot.crr_series(simulated, "nowhere")


@pytest.mark.parametrize("measure", ["rsk", "rms_slope"])
def test_crr_texture(planted, tmp_path, measure):
    plot.crr_texture(planted, measure, path=tmp_path / measure)
    written(tmp_path / measure)
