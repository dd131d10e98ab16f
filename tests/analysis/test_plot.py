"""Every plot function runs (Agg) and writes non-empty PNG and SVG files."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.container  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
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


def test_crr_parameters_panel_titles_stay_over_their_panels(ws_fixed):
    """A panel's title names every other parameter: on one line it ran into the next
    panel's title. It wraps at a comma; drawn, no two titles overlap."""
    from synthetic_results import PROFILES, layout

    axes = {"K": np.geomspace(1e8, 1e9, 3), "C": np.array([0.0, 1e4]),
            "load": np.array([100.0, 150.0]), "width": np.array([0.04, 0.06]),
            "speed": np.array([4.31, 10.0]), "mu_loc": np.array([1e-3])}
    shape = (len(PROFILES),) + tuple(v.size for v in axes.values())
    crr = 0.01 + np.linspace(0.0, 0.01, np.prod(shape)).reshape(shape)
    ds = layout(crr, axes, PROFILES, {"mpd": np.linspace(3e-4, 9e-4, len(PROFILES))},
                [np.zeros(10) for _ in PROFILES], 1e-4,
                fixed={k: v for k, v in ws_fixed.items() if k not in axes})
    fig = plot.crr_parameters(ds, {"mu_loc": 1e-3})
    fig.canvas.draw()
    shown = [ax for ax in fig.axes if ax.get_visible()]
    assert len(shown) == 5
    boxes = [ax.title.get_window_extent() for ax in shown]
    for i, a in enumerate(boxes):
        assert a.width <= shown[i].get_window_extent().width * 1.1, shown[i].get_title()
        for b in boxes[i + 1:]:
            assert not a.overlaps(b), (a, b)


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


def error_bars(fig):
    """The error-bar containers matplotlib keeps on the figure's axes."""
    return [c for ax in fig.axes for c in ax.containers
            if isinstance(c, matplotlib.container.ErrorbarContainer)]


def draw_all(ds):
    """The figures that plot model Crr against texture, parameters and measured values."""
    measured = {p: 0.05 + 0.01 * i for i, p in enumerate(ds.profile.values)}
    return [plot.crr_mpd(ds, {"K": 3e8, "C": 1e4}), plot.crr_texture(ds, "rsk"),
            plot.crr_parameters(ds, {"mu_loc": 1e-3}), plot.crr_measured(ds, measured)]


def test_error_bars_from_crr_sem(planted):
    for fig in draw_all(planted):
        bars = error_bars(fig)
        assert bars, fig
        # one standard error: the bar of the first point spans crr +- crr_sem
        segments = bars[0].lines[2][0].get_segments()
        lo, hi = segments[0][0][1], segments[0][1][1]
        assert hi - lo > 0


def test_crr_mpd_error_bars_are_crr_sem(planted):
    fig = plot.crr_mpd(planted, {"K": 3e8, "C": 1e4, "mu_loc": 1e-3})
    cell = planted.sel(K=3e8, C=1e4, mu_loc=1e-3, method="nearest")
    segments = error_bars(fig)[0].lines[2][0].get_segments()
    half = np.array([(s[1][1] - s[0][1]) / 2 for s in segments])
    np.testing.assert_allclose(half, cell["crr_sem"].values, rtol=1e-12)


def test_no_error_bars_without_crr_sem(planted):
    nan = planted.copy()
    nan["crr_sem"] = nan["crr_sem"] * np.nan
    for ds in (planted.drop_vars("crr_sem"), nan):
        for fig in draw_all(ds):
            assert not error_bars(fig)


def test_crr_series_shades_the_error_of_the_mean(simulated):
    fig = plot.crr_series(simulated, "medium", {"K": 2e8, "C": 5e3, "mu_loc": 1e-3})
    assert any("±" in t.get_text() or "pm" in t.get_text()
               for t in fig.axes[0].get_legend().get_texts())
