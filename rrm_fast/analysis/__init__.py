"""Analysis of sweep results: texture regressions, correlation with measurements,
calibration, sensitivity and grouping of profiles into surfaces.

Everything here works on the Dataset that :func:`rrm_fast.sweep.run` writes (dims
``profile``, the sweep axes in config order, ``mu_loc`` last, or ``profile, point,
mu_loc`` for a list of points) and on plain xarray objects of the same shape. Results
are xarray objects or small dataclasses whose ``repr`` reads as a table.

The questions of the paper (Kane, Riahi, Do 2021) map onto these functions:

- Figures 6-7, Crr against MPD: :func:`texture_regression` (MPD alone, or MPD with
  Rsk and RMS slope, the paper's "beyond the macrotexture").
- Figure 5, Crr_RRM against Crr_WS: :func:`correlate`.
- The unknown K, C, mu_loc of the paper: :func:`calibrate`.
- Which parameter matters: :func:`local_sensitivity`, :func:`sobol_indices`.
- Several profiles of one surface: :func:`by_surface`.
- Error bars: every result carries ``crr_sem``, the standard error of each mean Crr
  (MODEL.md "Energy audit and error bars"). The fits report standard errors; the
  regressions (``weights="sem"``), :func:`misfit` and :func:`calibrate` can weigh the
  profiles by it (off by default: see :func:`texture_regression` for why).

The modules: :mod:`~rrm_fast.analysis.results` (opening a result, selecting and
re-simulating a cell), :mod:`~rrm_fast.analysis.regression`,
:mod:`~rrm_fast.analysis.measured` (measured values and the correlation),
:mod:`~rrm_fast.analysis.calibration`, :mod:`~rrm_fast.analysis.sensitivity` and
:mod:`~rrm_fast.analysis.surfaces`. Every public name is available from here.
"""

from .calibration import Calibration, axis_transform, calibrate, misfit
from .measured import Correlation, align_measured, align_sem, correlate
from .regression import (MPD_ONLY, MPD_RSK_SLOPE, Regression, regress, texture_regression,
                         variance_explained)
from .results import (SIMULATE_PARAMETERS, cell_parameters, format_value, is_numeric,
                      open_result, parameter_dims, profile_heights, rubber_parameters,
                      scalar, select_cell, sem_variable, simulate_cell, snap_selection,
                      status_counts)
from .sensitivity import (MissingDependencyError, Sensitivity, local_sensitivity,
                          sobol_indices, sobol_points)
from .surfaces import by_surface, surface_labels, surface_sem

__all__ = [
    "MPD_ONLY", "MPD_RSK_SLOPE", "SIMULATE_PARAMETERS", "Regression", "Correlation",
    "Calibration", "Sensitivity", "MissingDependencyError", "open_result", "parameter_dims",
    "select_cell", "snap_selection", "cell_parameters", "rubber_parameters",
    "profile_heights", "simulate_cell", "regress",
    "texture_regression", "variance_explained", "correlate", "misfit", "calibrate",
    "local_sensitivity", "sobol_points", "sobol_indices", "by_surface", "status_counts",
    # helpers the plots and the report share
    "is_numeric", "scalar", "format_value", "surface_labels", "align_measured",
    "axis_transform", "sem_variable", "surface_sem", "align_sem",
]
