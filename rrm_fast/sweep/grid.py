"""The grid of a sweep: its profiles, axes and cells, and the tasks that batch the cells.

A *cell* is one kernel call: one profile and one value of every parameter except
``mu_loc``, which the kernel evaluates for all its values in the same pass. Cells are
numbered in C order over the grid dims ``(profile, *axes)``; a *task* is a run of cells
of one profile, consecutive in the task order (:func:`task_order`: the axes a batch of the
kernel can mix, C and speed, innermost), batched until its estimated cost reaches a
target, and carries the profile heights themselves (no file paths), so a worker on another machine
needs no shared disk. :func:`compute_cells` is what a worker runs; it imports the
physics only.

Planning costs Python work per distinct step-1 window, not per cell: the windows are
solved once each over the sub-grid of the axes they depend on, and every other check of
:func:`rrm_fast.model.plan_cell` (grooves, warm-up, profile length) runs as numpy over
the cells, in chunks. Nothing holds a Python object per cell: the costs are one float
per cell, the rejected cells one byte (:class:`Rejected`, whose messages are made on
demand), and the keywords of a task's cells are built when the task is sent
(:meth:`Grid.cell_params`).
"""

from __future__ import annotations

import dataclasses
import functools
import glob
import math
import threading
import typing
import warnings
from dataclasses import dataclass

import numpy as np

from rrm_fast import metadata
from rrm_fast.errors import ConfigError, ProfileError, RRMError
from rrm_fast.profiles.clean import CleaningOptions

__all__ = ["THROUGHPUT", "Axis", "CellError", "Grid", "Rejected", "SweepProfile", "Task",
           "build_grid", "compute_cells", "estimate_costs", "make_tasks", "resolve_profiles"]

# Element-steps per second of one kernel call on one core (steps x window slots, three
# mu_loc values, WS cone, a CAPTIF profile, on a 2-core x86 VM); the fallback when the
# plan cannot time a probe cell.
THROUGHPUT = 5e8

# Scalar results over cells (without mu_loc) and over (cell, mu_loc).
CELL_FLOATS = ("crr_moment", "contact_fraction", "delta_mean")
CELL_INTS = ("half_slots", "n_warm", "n_avg", "sem_block")
MU_FLOATS = ("crr", "crr_std", "crr_sem", "crr_dissipation")

# Cost of an element-step of the coupled areal kernel (G > 0: one LCP per step) against
# the uncoupled one, for the plan's estimates: 10-12x (benchmarks/areal_results.md).
COUPLED_COST = 10.0
# Per-row results of areal profiles, over (cell, row, mu_loc) and (cell, row).
ROW_MU_FLOATS = ("crr_row",)
ROW_FLOATS = ("load_row",)

# Per-cell results of a self-heating sweep (rubber.self_heating; rrm_fast.heating): the
# tread temperature found [K], its dissipated power [W] and balance residual [K]; the
# simulations run and whether the balance met its tolerance (1, 0; -1 where it failed).
HEATING_FLOATS = ("tread_temperature", "self_heating_power", "self_heating_residual")
HEATING_INTS = ("self_heating_iterations", "self_heating_converged")
# Simulations the plan counts for one self-heating cell: the balance runs 2-7 on the WS
# cone with the generic tread for h_c 100..0.1 W/K (NOTES.md, "Self-heating in sweeps").
HEATING_RUNS = 5.0

# What step 1 depends on (besides dx): rrm_fast.model.window_key.
WINDOW_PARAMS = ("radius", "width", "load", "K", "K_static", "geometry", "contact_length")
PLAN_CHUNK = 1 << 18  # cells per numpy pass of estimate_costs (bounds its temporaries)


class CellError(typing.NamedTuple):
    """Why a cell failed: the exception's class name and its message."""

    kind: str
    message: str

    @classmethod
    def of(cls, exc: BaseException) -> "CellError":
        return cls(type(exc).__name__, str(exc))

    def __str__(self):
        return f"{self.kind}: {self.message}"


@dataclass(frozen=True)
class SweepProfile:
    """A resolved profile of the sweep and the set it belongs to.

    ``profile`` is a 1-D :class:`rrm_fast.profiles.Profile` or, for an areal entry, the
    :class:`rrm_fast.profiles.ArealProfile` of the strip under the tire (its rows are the
    tread rows). ``spacing`` is the entry's ISO 13473-1 interval [m] (None: from the data).
    """

    profile: object  # rrm_fast.profiles.Profile or ArealProfile
    set: str
    spike_alpha: float | None = CleaningOptions.spike_alpha  # the cleaning's, used for MPD
    spacing: float | None = None

    @property
    def areal(self) -> bool:
        """Whether the profile is an areal strip (heights of shape (rows, samples))."""
        return self.profile.z.ndim == 2

    @property
    def n_rows(self) -> int:
        """Tread rows: the strip's rows, 1 for a line."""
        return int(self.profile.z.shape[0]) if self.areal else 1

    @property
    def n_samples(self) -> int:
        """Samples along travel, M."""
        return int(self.profile.z.shape[-1])


@dataclass(frozen=True)
class Axis:
    """One grid dimension: ``dim`` and the values of each parameter along it.

    A sweep axis has one parameter named like the dim; the ``point`` axis of
    ``points:`` has one column per parameter.
    """

    dim: str
    params: dict

    def __len__(self):
        return len(next(iter(self.params.values())))


@dataclass(frozen=True)
class Task:
    """A batch of cells of one profile, consecutive in :func:`task_order` (``cells``
    ascending)."""

    task_id: int
    profile: int
    cells: np.ndarray
    cost: float


@dataclass
class Grid:
    """Profiles x axes; ``mu_loc`` is an axis of the kernel call, not of the cells.

    Attributes
    ----------
    profiles : list of SweepProfile
    axes : list of Axis
        The cell axes in config order (sweep axes, then ``point``), without mu_loc.
    mu : list of float or None
        The mu_loc axis [1] when swept; None when fixed or a points column.
    fixed : dict
        Parameters neither swept nor in points: name -> SI value (None: computed).
    rubber : dict
        The rubber model every cell shares, as keywords of :func:`rrm_fast.model.compute`
        (``prony``, ``wlf`` or ``arrhenius``; :meth:`SweepConfig.rubber_kwargs`); empty
        for the Kelvin-Voigt rubber.
    rubber_attrs : dict
        The result's attributes describing that rubber (:meth:`SweepConfig.rubber_attrs`).
    self_heating : rrm_fast.heating.SelfHeating or None
        The heat balance every cell solves (``rubber.self_heating``); None: off.
    audit : bool
        Whether the Kelvin-Voigt line cells compute the energy audit (``model.audit``).
    """

    profiles: list
    axes: list
    mu: list | None
    fixed: dict
    rubber: dict = dataclasses.field(default_factory=dict)
    rubber_attrs: dict = dataclasses.field(default_factory=dict)
    self_heating: object = None
    audit: bool = True

    @property
    def runs_per_cell(self) -> float:
        """Simulations the plan counts per cell: :data:`HEATING_RUNS` with self-heating."""
        return 1.0 if self.self_heating is None else HEATING_RUNS

    @property
    def dims(self) -> tuple:
        """Dims of the per-cell results, ``("profile", *axes)``."""
        return ("profile",) + tuple(a.dim for a in self.axes)

    @property
    def shape(self) -> tuple:
        return (len(self.profiles),) + tuple(len(a) for a in self.axes)

    @property
    def n_cells(self) -> int:
        return math.prod(self.shape)

    @property
    def n_mu(self) -> int:
        return len(self.mu) if self.mu is not None else 1

    @property
    def n_rows(self) -> int:
        """Length of the ``row`` dim of the per-row results: the most rows of an areal
        profile; 0 when every profile is a line (the results then have no ``row``)."""
        return max((sp.n_rows for sp in self.profiles if sp.areal), default=0)

    def cell(self, index: int) -> tuple[int, dict]:
        """Profile index and the :func:`rrm_fast.model.compute` keywords of a cell."""
        idx = np.unravel_index(index, self.shape)
        params = dict(self.fixed, **self.rubber)
        for axis, i in zip(self.axes, idx[1:]):
            for name, values in axis.params.items():
                params[name] = values[i]
        mu = params.get("mu_loc")
        params["mu_loc"] = list(self.mu) if self.mu is not None else [mu]
        return int(idx[0]), params

    def cell_params(self, cells) -> list[dict]:
        """The :meth:`cell` keywords of each of ``cells`` (flat indices), as a list.

        What a task carries; built when the task is sent, so the plan holds no Python
        object per cell.
        """
        cells = np.asarray(cells, dtype=np.int64)
        idx = np.unravel_index(cells, self.shape)
        columns = [(name, values, idx[a]) for a, axis in enumerate(self.axes, start=1)
                   for name, values in axis.params.items()]
        out = []
        for j in range(cells.size):
            params = dict(self.fixed, **self.rubber)
            for name, values, where in columns:
                params[name] = values[where[j]]
            mu = params.get("mu_loc")
            params["mu_loc"] = list(self.mu) if self.mu is not None else [mu]
            out.append(params)
        return out

    def axis_of(self) -> dict:
        """Parameter name -> the position of its axis in :attr:`shape` (1...)."""
        return {name: a for a, axis in enumerate(self.axes, start=1) for name in axis.params}


def resolve_profiles(config) -> list[SweepProfile]:
    """Load or synthesize every profile of ``config.profiles``, in order.

    Parameters
    ----------
    config : SweepConfig

    Returns
    -------
    list of SweepProfile
        One per surrogate, file or areal entry, one per matching file of a set (sorted by
        path). An areal entry's profile is its strip under the tire (:func:`areal_strip`).

    Raises
    ------
    rrm_fast.errors.ProfileError
        A missing, unreadable or uncleanable file, an unknown surrogate, a strip outside
        its surface.
    rrm_fast.errors.ConfigError
        A set whose glob matches nothing, two profiles with the same name, or a
        ``spacing`` the profile's spacing cannot use.
    """
    from rrm_fast.profiles import naming

    # the messages of the readers and the cleaning name YAML keys, as the user wrote them
    with naming.interface("config"):
        out = _resolve_profiles(config)
    seen = {}
    for sp in out:
        if sp.profile.name in seen:
            raise ConfigError(
                f"two profiles are named {sp.profile.name!r} ({seen[sp.profile.name]} and "
                f"{sp.profile.source or sp.set}): give one a 'name' so the profile "
                "coordinate is unique."
            )
        seen[sp.profile.name] = sp.profile.source or sp.set
    return out


def _resolve_profiles(config) -> list[SweepProfile]:
    from rrm_fast.profiles import iso_spacing, load_profile, surrogate

    out = []
    for i, entry in enumerate(config.profiles):
        where = f"profiles[{i}]"
        first = len(out)
        if entry.areal:
            p = areal_strip(config, entry, where)
            out.append(SweepProfile(p, entry.set or p.name,
                                    entry.options().texture_spike_alpha, entry.spacing))
        elif entry.kind == "surrogate":
            kwargs = {k: v for k, v in (("length", entry.length), ("dx", entry.dx),
                                        ("seed", entry.seed)) if v is not None}
            p = surrogate(entry.surrogate, **kwargs)
            name = entry.name or entry.surrogate
            if p.name != name:
                p = dataclasses.replace(p, name=name)
            out.append(SweepProfile(p, entry.set or name, spacing=entry.spacing))
        elif entry.kind == "file":
            path = config.path(entry.file)
            if not path.exists():
                raise ProfileError(
                    f"{where}: the profile file {str(path)!r} does not exist (paths are "
                    f"relative to the config file, {str(config.base_dir)!r}); fix 'file'."
                )
            p = load_profile(path, name=entry.name, **entry.cleaning())
            out.append(SweepProfile(p, entry.set or p.name,
                                    entry.options().texture_spike_alpha, entry.spacing))
        else:
            pattern = str(config.path(entry.files))
            paths = sorted(glob.glob(pattern))
            if not paths:
                raise ConfigError(
                    f"{where}: the set {entry.set!r} matches no file ({pattern!r}); fix "
                    "'files' (a glob relative to the config file)."
                )
            for path in paths:
                out.append(SweepProfile(load_profile(path, **entry.cleaning()), entry.set,
                                        entry.options().texture_spike_alpha, entry.spacing))
        if entry.spacing is not None:  # an interval this profile cannot use: say so now
            for sp in out[first:]:
                try:
                    iso_spacing(sp.profile, entry.spacing,  # its measured spacing
                                label=f"{where}.spacing ({sp.profile.name})")
                except ProfileError as exc:
                    raise ConfigError(str(exc)) from None
    return out


def areal_strip(config, entry, where):
    """The :class:`~rrm_fast.profiles.ArealProfile` of an areal entry: its strip.

    The surface is read (``surface``: :func:`~rrm_fast.profiles.load_areal`), stacked
    (``lines``: :func:`~rrm_fast.profiles.stack_lines`, files sorted by path) or generated
    (``generate``), then cut to ``y_range`` and resampled to ``rows`` tread rows
    (:func:`~rrm_fast.profiles.strip`; default: the surface's rows over the strip). A
    strip that does not span the tread of every tire width the grid takes warns
    (RRMWarning, :func:`~rrm_fast.profiles.areal.check_strip_width`).
    """
    from rrm_fast.model import MAX_PROFILE_SAMPLES
    from rrm_fast.profiles import areal
    from rrm_fast.profiles.io import MAX_FILE_BYTES

    options = {k: v for k, v in entry.cleaning().items()
               if k in CleaningOptions.fields() and k != "dx"}
    if entry.kind == "surface":
        path = config.path(entry.surface)
        if not path.is_file():
            raise ProfileError(
                f"{where}: the surface file {str(path)!r} does not exist (paths are relative "
                f"to the config file, {str(config.base_dir)!r}); fix 'surface'.")
        if path.stat().st_size > MAX_FILE_BYTES:
            raise ProfileError(f"{where}: the surface file {str(path)!r} has "
                               f"{path.stat().st_size:,} bytes, more than {MAX_FILE_BYTES:,}: "
                               "cut it to the strip under the tire first.")
        reader = {k: getattr(entry, k) for k in ("fmt", "units", "dx", "dy", "travel")
                  if getattr(entry, k) is not None}
        surface = areal.load_areal(path, name=entry.name, **reader, **options)
    elif entry.kind == "lines":
        pattern = str(config.path(entry.lines))
        paths = sorted(glob.glob(pattern))
        if not paths:
            raise ConfigError(f"{where}: 'lines' matches no file ({pattern!r}); fix the glob "
                              "(relative to the config file).")
        surface = areal.stack_lines(paths, entry.dy, name=entry.name, **entry.cleaning())
    else:
        func, spec = entry.generator()
        try:
            surface = func(**spec)
        except (TypeError, ValueError) as exc:  # ProfileError included
            raise ConfigError(f"{where}.generate: {exc}") from None
        if entry.name is not None:
            surface = dataclasses.replace(surface, name=entry.name)
    if entry.rows is not None:
        rows = entry.rows
    elif entry.y_range is None:
        rows = surface.n_rows
    else:
        rows = max(1, round((entry.y_range[1] - entry.y_range[0]) / surface.dy))
    if rows * surface.n_samples > MAX_PROFILE_SAMPLES:
        raise ProfileError(
            f"{where}: {rows} rows of {surface.n_samples} samples are "
            f"{rows * surface.n_samples:,} heights, more than the limit of "
            f"{MAX_PROFILE_SAMPLES:,}: use fewer rows, a shorter surface (x_range) or a "
            "coarser dx.")
    try:
        out = surface.strip(rows, y_range=entry.y_range)
    except ProfileError as exc:
        raise ProfileError(f"{where} (y_range, rows): {exc}") from None
    # The areal model lays the rows over the tread: a strip wider or narrower than the tire
    # would be squeezed or stretched into it (one warning per tire width that differs).
    centre = None if entry.y_range is None else 0.5 * (entry.y_range[0] + entry.y_range[1])
    for width in _tire_widths(config):
        areal.check_strip_width(out, width, surface=surface, centre=centre,
                                label=f"{where} ({out.name}, width {width:g} m)", stacklevel=3)
    return out


def _tire_widths(config) -> list:
    """The distinct tire widths [m] the cells of ``config`` take: fixed, swept or points."""
    values = []
    for source in (config.fixed(), config.axes(), config.points_table() or {}):
        value = source.get("width")
        if value is not None:
            values.extend(np.atleast_1d(np.asarray(value, dtype=float)).tolist())
    return sorted(set(values))


def build_grid(config, profiles) -> Grid:
    """The grid of ``config`` over the resolved ``profiles``."""
    axes_cfg = config.axes()
    mu = axes_cfg.pop("mu_loc", None)
    axes = [Axis(name, {name: values}) for name, values in axes_cfg.items()]
    table = config.points_table()
    if table is not None:
        axes.append(Axis("point", {k: list(v) for k, v in table.items()}))
    fixed = config.fixed()
    if fixed.get("temperature", 0.0) is None:  # not an input: no coordinate, no keyword
        del fixed["temperature"]
    return Grid(profiles=list(profiles), axes=axes, mu=mu, fixed=fixed,
                rubber=config.rubber_kwargs(), rubber_attrs=config.rubber_attrs(),
                self_heating=config.heating(), audit=config.model.audit)


class Rejected:
    """The cells :func:`rrm_fast.model.plan_cell` rejects: one byte per cell.

    ``kind`` holds 0 for a valid cell, else the code of the exception class
    (:data:`KINDS`); :meth:`get` makes a cell's :class:`CellError` (message included) on
    demand by checking that cell alone, so the messages are exactly ``plan_cell``'s.
    """

    KINDS = ("", "ParameterError", "ProfileError", "RRMError")

    def __init__(self, grid: Grid, kind: np.ndarray):
        self.grid, self.kind = grid, kind

    def __len__(self) -> int:
        return int(np.count_nonzero(self.kind))

    def __bool__(self) -> bool:
        return bool(self.kind.any())

    def __contains__(self, cell) -> bool:
        return bool(self.kind[int(cell)])

    def indices(self) -> np.ndarray:
        return np.flatnonzero(self.kind)

    def get(self, cell, default=None):
        """The :class:`CellError` of ``cell``, or ``default`` if it is valid."""
        cell = int(cell)
        if not self.kind[cell]:
            return default
        p, params = self.grid.cell(cell)
        sp = self.grid.profiles[p]
        params = {k: v for k, v in params.items() if k != "mu_loc"}
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                plan_one(sp.n_samples, sp.profile.dx, params)
        except RRMError as exc:
            return CellError.of(exc)
        return CellError(self.KINDS[self.kind[cell]], "rejected by the plan")

    def first(self):
        """The :class:`CellError` of the first rejected cell, or None."""
        found = np.flatnonzero(self.kind)
        return self.get(found[0]) if found.size else None

    def values(self):
        """The CellErrors of the rejected cells, in order (made one by one)."""
        return (self.get(c) for c in self.indices())


def _kind_code(exc) -> int:
    name = type(exc).__name__
    return Rejected.KINDS.index(name) if name in Rejected.KINDS else len(Rejected.KINDS) - 1


def plan_one(n_samples, dx, params):
    """:func:`rrm_fast.model.plan_cell` of one cell, as :func:`rrm_fast.model.prepare`
    plans it: the rubber shifted to the cell's temperature first (C and every tau_i times
    a_T, :func:`rrm_fast.model.shifted_rubber`). :func:`estimate_costs` vectorises it."""
    from rrm_fast.model import RUBBER_KEYS, plan_cell, shifted_rubber

    taus = ()
    if any(params.get(k) is not None for k in RUBBER_KEYS):
        C, arms, _, _ = shifted_rubber(params["C"], *(params.get(k) for k in RUBBER_KEYS))
        params, taus = dict(params, C=C), [t for _, t in arms]
    return plan_cell(n_samples, dx, params, taus=taus)


def _shift_factors(values, rubber: dict) -> np.ndarray:
    """a_T of each temperature in ``values`` [K] (None: no temperature, a_T = 1) under the
    shift law of ``rubber`` (:attr:`Grid.rubber`); NaN where the model refuses it."""
    from rrm_fast.model import shifted_rubber

    law = {k: rubber.get(k) for k in ("wlf", "arrhenius")}
    known = {}
    out = np.empty(len(values))
    for i, value in enumerate(values):
        if value not in known:
            try:
                known[value] = shifted_rubber(0.0, None, value, **law)[2]
            except RRMError:
                known[value] = np.nan
        out[i] = known[value]
    return out


def _numeric(values) -> np.ndarray:
    """Parameter values as float64, NaN for None (a nullable parameter left to the model)."""
    return np.array([np.nan if v is None else float(v) for v in values], dtype=np.float64)


def estimate_costs(grid: Grid) -> tuple[np.ndarray, Rejected]:
    """Element-steps (steps x window slots x rows) of every cell, without running it.

    An areal profile's cell costs its rows times a line's, and :data:`COUPLED_COST` times
    more with a shear layer (G > 0, more than one row). A self-heating cell costs
    :data:`HEATING_RUNS` simulations (:attr:`Grid.runs_per_cell`), planned at its ambient
    temperature (every evaluation of the balance keeps the ambient warm-up).

    Step 1 (:func:`rrm_fast.model.window_for`) runs once per distinct window, over the
    sub-grid of the profiles and the axes that hold a window parameter; the other checks
    of :func:`rrm_fast.model.plan_cell` are the same arithmetic done with numpy over the
    cells, in chunks of :data:`PLAN_CHUNK`, in plan_cell's order (profile length, step 1,
    grooves, warm-up, profile long enough).

    Returns
    -------
    costs : numpy.ndarray
        Per cell [1]; 0 where the cell is rejected (it will fail fast).
    rejected : Rejected
        The cells the model rejects, with the reason of each on demand.
    """
    from rrm_fast.areal import check_areal_heights
    from rrm_fast.model import MAX_PROFILE_SAMPLES, check_heights, window_for, window_key

    for sp in grid.profiles:  # once here, so that the workers need not
        (check_areal_heights if sp.areal else check_heights)(sp.profile.z)
    shape = grid.shape
    where = grid.axis_of()
    costs = np.zeros(grid.n_cells)
    kind = np.zeros(grid.n_cells, dtype=np.int8)
    parameter, profile_error = (Rejected.KINDS.index("ParameterError"),
                                Rejected.KINDS.index("ProfileError"))

    # step 1, once per distinct window
    w_axes = sorted({where[n] for n in WINDOW_PARAMS if n in where})
    sub_shape = (len(grid.profiles),) + tuple(shape[a] for a in w_axes)
    half = np.full(sub_shape, -1, dtype=np.int64)
    wkind = np.zeros(sub_shape, dtype=np.int8)
    windows = {}
    for idx in np.ndindex(*sub_shape):
        dx = grid.profiles[idx[0]].profile.dx
        params = {n: (grid.axes[where[n] - 1].params[n][idx[1 + w_axes.index(where[n])]]
                      if n in where else grid.fixed[n]) for n in WINDOW_PARAMS}
        key = window_key(dx, params)
        if key not in windows:
            try:
                windows[key] = (window_for(dx, **params).half_slots, 0)
            except RRMError as exc:
                windows[key] = (-1, _kind_code(exc))
        half[idx], wkind[idx] = windows[key]

    numeric = ("C", "speed", "K", "groove_pitch", "groove_width", "G")
    axis_values = {n: _numeric(grid.axes[where[n] - 1].params[n]) for n in numeric
                   if n in where}
    fixed = {n: (np.nan if grid.fixed[n] is None else float(grid.fixed[n])) for n in numeric
             if n not in where}
    # the rubber at each cell's temperature (plan_one): C and the slowest arm times a_T
    t_axis = where.get("temperature")
    a_values = _shift_factors(grid.axes[t_axis - 1].params["temperature"] if t_axis else
                              [grid.fixed.get("temperature")], grid.rubber)
    tau_max = max((t for _, t in grid.rubber.get("prony", ())), default=None)
    per_profile = math.prod(shape[1:])
    for p, sp in enumerate(grid.profiles):
        m, dx = sp.n_samples, sp.profile.dx
        first = p * per_profile
        if m > MAX_PROFILE_SAMPLES:
            kind[first:first + per_profile] = profile_error
            continue
        for start in range(0, per_profile, PLAN_CHUNK):
            stop = min(start + PLAN_CHUNK, per_profile)
            local = np.arange(start, stop)
            idx = np.unravel_index(local, shape[1:]) if len(shape) > 1 else ()

            def col(name):
                if name in where:
                    return axis_values[name][idx[where[name] - 1]]
                return np.full(local.size, fixed[name])

            sub = (np.full(local.size, p),) + tuple(idx[a - 1] for a in w_axes)
            k_a = half[sub]
            a_t = a_values[idx[t_axis - 1]] if t_axis else np.full(local.size, a_values[0])
            # a temperature the shift law refuses fails before step 1 (prepare's order)
            code = np.where(np.isnan(a_t), parameter, wkind[sub]).astype(np.int8)
            ok = code == 0
            n_slots = 2 * k_a + 1
            with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
                # grooves (model._grooves)
                pitch, width = col("groove_pitch"), col("groove_width")
                none = np.isnan(pitch)
                g_p, g_w = np.floor(pitch / dx + 0.5), np.floor(width / dx + 0.5)
                bad = np.where(none, width > 0.0,
                               (g_p < 1) | (g_w >= g_p) | (g_w >= n_slots))
                code[ok & bad] = parameter
                ok &= ~bad
                # warm-up (model.warm_steps) and the profile length
                K = col("K")
                relax = 5.0 * (col("C") * a_t) * col("speed") / (K * dx)
                if tau_max is not None:  # the slowest arm at the temperature
                    relax_arm = 5.0 * (tau_max * a_t) * col("speed") / dx
                    bad = ~(relax_arm < MAX_PROFILE_SAMPLES)
                    code[ok & bad] = profile_error
                    ok &= ~bad
                    relax = np.maximum(relax, relax_arm)
                bad = ~(relax < MAX_PROFILE_SAMPLES) | ~(K * dx > 0.0)
                code[ok & bad] = profile_error
                ok &= ~bad
                n_warm = n_slots + np.ceil(np.where(ok, relax, 0.0) - 1e-9)
                n_steps = m - 2 * k_a - 2
                bad = n_steps - n_warm < n_slots
                code[ok & bad] = profile_error
                ok &= ~bad
            kind[first + start:first + stop] = code
            rows = sp.n_rows * np.where((col("G") > 0.0) & (sp.n_rows > 1), COUPLED_COST, 1.0)
            costs[first + start:first + stop] = np.where(
                ok, n_steps.astype(np.float64) * n_slots * rows * grid.runs_per_cell, 0.0)
    return costs, Rejected(grid, kind)


# Axes whose values the lanes of one batched kernel call may differ in (per-lane beta, A,
# W/A and warm start) and that enter no window: cells that differ only in them can share
# a batch (model.batch_groups). K, K_static, the load and the width join them where no
# cell's step 1 reads them (_lane_axes, model.window_inputs).
LANE_AXES = ("C", "speed")


def _lane_axes(grid: Grid) -> set:
    """:data:`LANE_AXES`, and the window parameters (:data:`WINDOW_PARAMS`) that no cell's
    window reads: K under a K_static given in every cell; K, K_static, the load and the
    width under a contact_length given in every cell."""
    from rrm_fast.model import window_inputs

    where = grid.axis_of()

    def values(name):
        return set(grid.axes[where[name] - 1].params[name]) if name in where else {
            grid.fixed.get(name)}

    read = {n for k_static in values("K_static") for length in values("contact_length")
            for n in window_inputs(k_static, length)}
    return set(LANE_AXES) | {n for n in WINDOW_PARAMS if n not in read}


def task_order(grid: Grid, cells) -> np.ndarray:
    """``cells`` (sorted flat indices) in the order tasks take them: by profile, then the
    axes that change the window in grid order, then those that do not (:data:`LANE_AXES`,
    and the window parameters no cell's step 1 reads: :func:`_lane_axes`).

    Cells that can share a batch of the kernel are then neighbours, whatever the order of
    the config's sweep axes: with ``C`` outside ``K``, consecutive cells change K, hence
    the window, every step, and each task's cells of one window were too few to fill the
    batch's lanes (the benchmark suite's grid, C before K: 1522 batches' worth of kernel
    work for its 10,080 cells in grid order, 1296 in this one, 1260 if every lane were
    used). Already in that order (the lane axes innermost, or none swept) ``cells`` is
    returned as it is.
    """
    cells = np.asarray(cells, dtype=np.int64)
    dims = grid.dims
    lane_names = _lane_axes(grid)
    lane = [i for i, d in enumerate(dims) if d in lane_names]
    if not lane or lane == list(range(len(dims) - len(lane), len(dims))):
        return cells
    index = np.unravel_index(cells, grid.shape)
    outer = [i for i in range(len(dims)) if i not in lane]
    # np.lexsort sorts by its last key first: profile, the other axes, then the lane axes
    return cells[np.lexsort([index[i] for i in reversed(outer + lane)])]


def make_tasks(grid: Grid, cells, costs, target: float, overhead: float = 0.0) -> list[Task]:
    """Batch ``cells`` (sorted flat indices) into tasks of about ``target`` element-steps.

    A task holds cells of one profile that are consecutive in :func:`task_order`, as many
    as fit in ``target`` (at least one: a cell costing more than ``target`` is a task
    alone), its ``cells`` ascending. ``overhead`` is the per-cell cost outside the
    kernel, in element-steps. Task ids number the tasks of this call from 0. The work is
    one search per task, not a loop per cell.
    """
    cells = task_order(grid, cells)
    tasks = []
    if cells.size == 0:
        return tasks
    per_profile = math.prod(grid.shape[1:])
    # one array the size of ``cells`` (in place): the running cost after each cell;
    # failing cells still cost a round trip, counted as a small fixed amount
    run = np.asarray(costs, dtype=np.float64)[cells]
    failing = run <= 0.0
    run += overhead
    run[failing] = max(0.01 * target, overhead)
    del failing
    np.cumsum(run, out=run)
    # (task_order keeps the profiles in order: their runs are found as in sorted cells)
    bounds = np.searchsorted(cells // per_profile, np.arange(grid.shape[0] + 1))
    for p, (s0, s1) in enumerate(zip(bounds[:-1], bounds[1:])):
        s = int(s0)
        while s < s1:
            before = float(run[s - 1]) if s else 0.0
            # the longest run from s whose cost stays within target (at least one cell)
            e = int(np.searchsorted(run, before + target, side="right"))
            e = min(max(e, s + 1), int(s1))
            tasks.append(Task(len(tasks), p, np.sort(cells[s:e]), float(run[e - 1]) - before))
            s = e
    return tasks


def warm_up(like=None) -> float:
    """Compile (or load from the numba cache) the line kernels in this process; seconds.

    Both the one-cell and the batched loop: a sweep's cells of one window go through the
    batched one (model.batch_steps), whose compilation would otherwise count as the
    first task's kernel time (about 10 s on a cold cache). numba compiles a read-only
    array (a Profile's heights) apart from a writeable one (heights sent to a worker):
    ``like``, the heights the cells will use, says which.
    """
    import time

    from rrm_fast.model import MIN_BATCH, prepare, run, run_batch

    t0 = time.perf_counter()
    z = np.zeros(64)
    z.flags.writeable = like is None or like.flags.writeable
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        setup = prepare(z, 1e-3, radius=0.3, width=0.1, load=100.0, speed=1.0,
                        K=1e8, C=0.0, mu_loc=[0.0], contact_length=6e-3)
        run(setup)
        run_batch([setup] * MIN_BATCH)
    return time.perf_counter() - t0


# warnings.catch_warnings swaps process-wide state: cells run in threads of one process
# (a small local sweep) take turns recording theirs; the kernels run outside it
_WARNINGS = threading.Lock()


def prepare_cell(z, dx, params, window=None):
    """The setup of one cell whose values the client checked (config and plan).

    :func:`rrm_fast.model.prepare` for a line (1-D ``z``), :func:`rrm_fast.areal.
    prepare_areal` for an areal strip (2-D ``z``, ``params["G"]`` its shear layer).
    """
    if np.ndim(z) == 2:
        from rrm_fast.areal import prepare_areal

        params = dict(params)
        return prepare_areal(z, dx, G=params.pop("G", 0.0), checked=True, window=window,
                             **params)
    from rrm_fast.model import prepare

    return prepare(z, dx, checked=True, window=window, **params)


def run_cell(setup):
    """Run and reduce a :func:`prepare_cell` setup (``rrm_fast.model.run`` or ``run_areal``)."""
    from rrm_fast.areal import ArealSetup, run_areal
    from rrm_fast.model import run

    return run_areal(setup) if isinstance(setup, ArealSetup) else run(setup)


@functools.cache
def retain_freed_memory() -> None:
    """Let this process reuse the memory it frees instead of returning it to the system.

    A batch's per-step outputs are tens of MB, which glibc's malloc maps afresh for each
    batch and unmaps after it: every page is then faulted in again, and in a virtual
    machine the faults cost more than the kernel that fills them (measured on the
    24,000-value grid: 5.7 s of system time in 18.6 s, two workers 1.2x slower per cell
    than one). Raising the mmap and trim thresholds (glibc's mallopt) keeps the pages.
    Once per process; nothing where the C library is not glibc.
    """
    import ctypes
    import ctypes.util

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError, TypeError):
        return
    m_trim_threshold, m_top_pad, m_mmap_threshold = -1, -2, -3
    mallopt(m_mmap_threshold, 32 << 20)  # glibc's largest: 32 MiB
    mallopt(m_trim_threshold, 1 << 30)
    mallopt(m_top_pad, 64 << 20)


def compute_cells(z, dx, params_list, cells, self_heating=None, audit=True) -> dict:
    """Run :func:`rrm_fast.model.compute` on each cell of a task (a worker's job).

    Parameters
    ----------
    z : numpy.ndarray
        Profile heights [m]: a line (M,) or an areal strip (rows, M).
    dx : float
        Profile spacing [m].
    params_list : list of dict
        The compute keywords of each cell (``mu_loc`` a list).
    cells : numpy.ndarray of int
        The flat indices of the cells, returned with the results.
    self_heating : rrm_fast.heating.SelfHeating or dict, optional
        Solve each cell's steady tread temperature (:func:`rrm_fast.heating.heat_balance`,
        what ``rrm_fast.simulate(..., self_heating=...)`` runs), the cell's
        ``temperature`` being the ambient one; the cells then run one by one.
    audit : bool
        False: the Kelvin-Voigt line cells skip the energy audit (``model.audit``), and
        their ``crr_dissipation`` is NaN (the sweep's result leaves the variable out).
        Cells with Maxwell arms, areal cells and self-heating ones audit anyway.

    Returns
    -------
    dict of numpy.ndarray
        ``cells``; ``crr``, ``crr_std``, ``crr_sem``, ``crr_dissipation``, ``locked_steps``,
        ``status`` over (cell, mu_loc);
        ``crr_moment``, ``contact_fraction``, ``delta_mean``, ``half_slots``, ``n_avg``,
        ``crr_row`` (cell, row, mu_loc) and ``load_row`` (cell, row) [N] (a line: one row,
        crr and its mean load), ``error`` (``"Class: message"``, empty when the cell ran) and ``error_type`` (the
        class name) over cells; ``warning`` (every distinct warning of the cell, in
        the order raised, joined with "; "; empty if none); ``seconds`` (compute time
        of the task [s]),
        ``started``, ``finished`` (wall clock [s]) and ``worker`` (host:pid), from which
        the client measures the scheduling gaps between a worker's tasks. With
        ``self_heating`` also ``tread_temperature`` [K], ``self_heating_power`` [W],
        ``self_heating_residual`` [K], ``self_heating_iterations`` and
        ``self_heating_converged`` over cells; a balance that did not converge is the
        first of the cell's ``warning``.
        A cell that raises has status failed (2), NaN floats, -1 integers.
    """
    import os
    import socket
    import time

    from rrm_fast.areal import areal_steps, reduce_areal_steps
    from rrm_fast.heating import check_self_heating
    from rrm_fast.model import batch_groups, batch_steps, reduce_steps, window_key

    retain_freed_memory()
    started = time.time()
    t0 = time.perf_counter()
    n = len(params_list)
    n_mu = len(params_list[0]["mu_loc"]) if n else 0
    out = {k: np.full((n, n_mu), np.nan) for k in MU_FLOATS}
    out["locked_steps"] = np.full((n, n_mu), -1, dtype=np.int64)
    out["status"] = np.full((n, n_mu), metadata.STATUS_FAILED, dtype=np.int8)
    out.update({k: np.full(n, np.nan) for k in CELL_FLOATS})
    out.update({k: np.full(n, -1, dtype=np.int64) for k in CELL_INTS})
    areal = np.ndim(z) == 2
    n_rows = int(np.shape(z)[0]) if areal else 1  # a line is one row
    out.update({k: np.full((n, n_rows, n_mu), np.nan) for k in ROW_MU_FLOATS})
    out.update({k: np.full((n, n_rows), np.nan) for k in ROW_FLOATS})
    heat = None if self_heating is None else check_self_heating(self_heating)
    if heat is not None:
        out.update({k: np.full(n, np.nan) for k in HEATING_FLOATS})
        out.update({k: np.full(n, -1, dtype=np.int64) for k in HEATING_INTS})
    errors, kinds = [""] * n, [""] * n
    warns = [[] for _ in range(n)]  # each cell's distinct warnings, in order

    def failed(i, exc):  # any failure is the cell's, recorded, never fatal
        err = CellError.of(exc)
        errors[i], kinds[i] = str(err), err.kind

    def record(i, r):  # a cell's reduced Result into the task's arrays
        for k in MU_FLOATS + ("locked_steps", "status"):
            value = getattr(r, k)
            if value is not None:  # (crr_dissipation without the audit: left NaN)
                out[k][i] = value
        for k in CELL_FLOATS + CELL_INTS:
            out[k][i] = getattr(r, k)
        if areal:
            out["crr_row"][i], out["load_row"][i] = r.crr_row, r.load_row
        else:  # the line's one row: all of Crr and the mean load (as the areal kernel)
            out["crr_row"][i, 0] = r.crr
            out["load_row"][i, 0] = r.load_mean

    windows = {}  # cells of a task often share step 1
    setups = {}
    for i, params in enumerate(params_list):
        if heat is not None:
            _heat_cell(z, dx, params, heat, windows, i, out, record, failed, warns)
            continue
        try:
            with _WARNINGS, warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                key = window_key(dx, params)
                # the client checked the heights and every value (config, plan)
                setup = prepare_cell(z, dx, params, windows.get(key))
                windows[key] = (setup.line if areal else setup).window
            setups[i] = setup
            _keep_warnings(warns[i], caught)
        except Exception as exc:
            failed(i, exc)
    # cells that share a window, kinematics, tread and mu list step together as the lanes
    # of the batched kernel (identical to one at a time, bit for bit); areal cells run one
    # by one through the areal kernel
    ready = list(setups)
    groups = ([[k] for k in range(len(ready))] if areal
              else batch_groups([setups[i] for i in ready]))
    for group in groups:
        cells_ = [ready[k] for k in group]
        try:
            steps = ([areal_steps(setups[cells_[0]])] if areal
                     else batch_steps([setups[i] for i in cells_], audit=audit, series=False))
        except Exception as exc:
            for i in cells_:
                failed(i, exc)
            continue
        for i, st in zip(cells_, steps):
            try:
                with _WARNINGS, warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always")
                    r = (reduce_areal_steps if areal else reduce_steps)(setups[i], st)
                _keep_warnings(warns[i], caught)
            except Exception as exc:
                failed(i, exc)
                continue
            record(i, r)
    out["error"] = np.array(errors, dtype=str)
    out["error_type"] = np.array(kinds, dtype=str)
    out["warning"] = np.array(["; ".join(w) for w in warns], dtype=str)
    out["cells"] = np.asarray(cells, dtype=np.int64)
    out["seconds"] = np.array(time.perf_counter() - t0)
    out["started"], out["finished"] = np.array(started), np.array(time.time())
    out["worker"] = np.array(f"{socket.gethostname()}:{os.getpid()}")
    return out


def _heat_cell(z, dx, params, heat, windows, i, out, record, failed, warns):
    """One cell of :func:`compute_cells` through the heat balance (a line, one mu_loc).

    Each evaluation prepares the cell at its T (step 1 shared through ``windows``) and
    runs the one-cell kernel outside the warnings lock, as the batched path does; the
    Result of the T found is recorded with the balance.
    """
    from rrm_fast.heating import heat_balance, not_converged_message
    from rrm_fast.model import batch_steps, reduce_steps, window_key

    key = window_key(dx, params)
    caught = []

    def prepare_at(T):
        with _WARNINGS, warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always")
            setup = prepare_cell(z, dx, dict(params, temperature=T), windows.get(key))
        windows[key] = setup.window
        caught.extend(seen)
        return setup

    def run_at(setup):
        # one cell: the one-cell kernel, run()'s bits (the averaging sums, no series)
        steps = batch_steps([setup], series=False)[0]
        with _WARNINGS, warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always")
            r = reduce_steps(setup, steps)
        caught.extend(seen)
        return r

    try:
        balance = heat_balance(prepare_at, heat, params["temperature"], run_at)
        _, r = balance.payload
        record(i, r)
    except Exception as exc:
        failed(i, exc)
        return
    out["tread_temperature"][i] = balance.temperature
    out["self_heating_power"][i] = balance.power
    out["self_heating_residual"][i] = balance.residual
    out["self_heating_iterations"][i] = balance.iterations
    out["self_heating_converged"][i] = int(balance.converged)
    if not balance.converged:  # what matters most about this cell comes first
        warns[i].append(not_converged_message(balance, heat))
    _keep_warnings(warns[i], caught)


def _keep_warnings(kept, caught):
    """Append to ``kept`` the text of each warning in ``caught`` it does not hold yet."""
    for w in caught:
        text = str(w.message)
        if text not in kept:
            kept.append(text)


def profile_length_check(grid: Grid, invalid: Rejected) -> None:
    """Raise if a profile is rejected by ``prepare`` for every one of its cells.

    A profile that no cell can use (too short for the tire, usually) is bad input, not a
    failed cell: the sweep stops before computing, naming the profile and the reason.
    """
    per_profile = math.prod(grid.shape[1:])
    code = Rejected.KINDS.index("ProfileError")
    for p, sp in enumerate(grid.profiles):
        first = p * per_profile
        if np.all(invalid.kind[first:first + per_profile] == code):
            raise ProfileError(
                f"profile {sp.profile.name!r} ({sp.profile.length:.6g} m) cannot be used by "
                f"any cell of the grid: {invalid.get(first).message}"
            )
