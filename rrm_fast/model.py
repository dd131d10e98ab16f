"""validate -> step 1 -> kernel -> Dataset: the public entry point of the model.

:func:`simulate` checks every argument in Python before any compiled code runs, builds
the contact window (step 1, :mod:`rrm_fast.contact`), runs the time loop
(:mod:`rrm_fast.kernel`) and averages the steps as MODEL.md pins it. :func:`compute` does
the same and returns plain numbers; the sweep uses it, so a sweep cell equals
``simulate`` on the same inputs exactly.
"""

from __future__ import annotations

import math
import numbers
import warnings
from dataclasses import dataclass, field

import numpy as np

from . import metadata
from .contact import Window, contact_window
from .errors import ParameterError, ProfileError, RRMWarning
from .kernel import (BATCH, CELL_SUMS, MAX_BLOCKS, MU_STRIDE, delta_ends_at, run_arms_kernel,
                     run_batch_kernel, run_kernel, series_averages)
from .params import PARAMETERS, REQUIRED, check
from .reference import _phi1, _phi2, prony_step
from .rubber import RUBBERS, Arrhenius, Rubber, WLF, check_prony, shift_factor

KINEMATICS = PARAMETERS["kinematics"].choices
GEOMETRIES = PARAMETERS["geometry"].choices
MIN_HALF_SLOTS_WARN = 20
# Longest profile one call takes [samples]: with timeseries the per-step outputs cost about
# 100 bytes a sample (1 GB at the limit); 500 m at dx = 0.05 mm.
MAX_PROFILE_SAMPLES = 10_000_000


@dataclass
class Result:
    """One simulation reduced as MODEL.md "Averaging" says; arrays run over mu_loc."""

    mu_loc: np.ndarray
    crr: np.ndarray
    crr_std: np.ndarray
    locked_steps: np.ndarray
    status: np.ndarray
    crr_moment: float
    contact_fraction: float
    delta_mean: float
    half_slots: int
    n_warm: int
    n_avg: int
    delta0: float
    dx: float
    crr_dissipation: np.ndarray | None  # None: run without the energy audit
    crr_sem: np.ndarray
    sem_block: int
    steps: dict | None = field(default=None, repr=False)
    load_mean: float = math.nan  # mean sum F_k over the averaging steps [N] (= W to rounding)


@dataclass(frozen=True)
class Arms:
    """The Maxwell arms of the generalised element at the step dt (MODEL.md "Generalised
    tread rubber"), already shifted to the temperature.

    ``alpha``, ``gamma`` [N m-3] as :func:`rrm_fast.reference.prony_step` gives them;
    ``k_eff`` = K + C/dt + sum gamma [N m-3] (A = l dx k_eff); ``c_w`` = (C/dt + sum gamma)
    / k_eff, the factor of w_prev in w_free; ``phi1``, ``kphi2`` and ``half_inv_k`` the
    energy audit's constants per arm (the arm's work over a step, w linear in time, is
    dw (phi1 sigma_prev + kphi2 dw); its spring holds sigma^2 half_inv_k).
    """

    K: tuple  # K_i [N m-3]
    tau: tuple  # tau_i at the temperature [s]
    alpha: np.ndarray
    gamma: np.ndarray
    k_eff: float
    c_w: float
    phi1: np.ndarray
    kphi2: np.ndarray
    half_inv_k: np.ndarray

    @property
    def pairs(self) -> list:
        """The arms as (K_i, tau_i) pairs, for the numpy version."""
        return list(zip(self.K, self.tau))


def arms_for(prony, *, K, C, dx, speed):
    """The :class:`Arms` of shifted, checked (K_i, tau_i) pairs; None without arms."""
    if not prony:
        return None
    dt = dx / speed
    k_i, tau, alpha, gamma = prony_step(prony, dt)
    damping = C / dt + gamma.sum()
    k_eff = K + damping  # as reference.roll_reference: K + C/dt + sum gamma
    x = dt / tau
    return Arms(tuple(float(k) for k in k_i), tuple(float(t) for t in tau), alpha, gamma,
                float(k_eff), float(damping / k_eff), _phi1(x), k_i * _phi2(x),
                1.0 / (2.0 * k_i))


# The keywords of the generalised tread rubber (simulate, compute, prepare).
RUBBER_KEYS = ("prony", "temperature", "wlf", "arrhenius")


def _shift_law(wlf, arrhenius):
    """The time-temperature shift law from ``wlf`` / ``arrhenius``, or None."""
    if wlf is not None and arrhenius is not None:
        raise ParameterError("give one shift law, wlf=(C1, C2, T_ref) or arrhenius=(E_a, "
                             "T_ref), not both.")
    for name, law, parts in (("wlf", WLF, "(C1 [1], C2 [K], T_ref [K])"),
                             ("arrhenius", Arrhenius, "(E_a [J mol-1], T_ref [K])")):
        value = wlf if name == "wlf" else arrhenius
        if value is None:
            continue
        if isinstance(value, (WLF, Arrhenius)):
            if not isinstance(value, law):
                raise ParameterError(f"{name} = {value!r} is not a {law.__name__} law.")
            value = tuple(getattr(value, f) for f in law.__dataclass_fields__)
        n = len(law.__dataclass_fields__)
        try:
            numbers_ = tuple(float(v) for v in value)
        except (TypeError, ValueError):
            numbers_ = ()
        if (len(numbers_) != n or not all(math.isfinite(v) for v in numbers_)
                or numbers_[-1] <= 0.0 or any(isinstance(v, bool) for v in value)):
            raise ParameterError(f"{name} = {value!r}: give {n} finite numbers {parts}, "
                                 "T_ref > 0.")
        if name == "wlf" and numbers_[1] <= 0.0:
            raise ParameterError(f"wlf = {value!r}: C2 must be > 0 [K].")
        return law(*numbers_)
    return None


def shifted_rubber(C, prony=None, temperature=None, wlf=None, arrhenius=None):
    """The rubber at ``temperature``: (C [N s m-3], arms ((K_i, tau_i), ...), a_T, attrs).

    MODEL.md "Generalised tread rubber": with a shift law (WLF or Arrhenius), C and every
    tau_i are multiplied by a_T (1 exactly at T_ref); stiffnesses are not. ``temperature``
    [K] needs a shift law; a shift law without a temperature is the reference state.
    ``attrs`` describe the rubber for a result (values at the temperature).
    """
    arms = check_prony(prony)
    law = _shift_law(wlf, arrhenius)
    attrs = {}
    a_t = 1.0
    if temperature is not None:
        if law is None:
            raise ParameterError(
                f"temperature = {temperature!r} K needs a shift law: give wlf=(C1, C2, T_ref) "
                "or arrhenius=(E_a, T_ref) (temperature moves C and every tau_i by a_T), or "
                "leave temperature out.")
        a_t = shift_factor(law, temperature)
        attrs.update(temperature=float(temperature), shift_factor=a_t)
    if isinstance(law, WLF):
        attrs["wlf"] = [law.C1, law.C2, law.T_ref]
    elif isinstance(law, Arrhenius):
        attrs["arrhenius"] = [law.E_a, law.T_ref]
    if a_t != 1.0:
        C = C * a_t
        arms = tuple((k, t * a_t) for k, t in arms)
    if arms:
        attrs.update(prony_K=[k for k, _ in arms], prony_tau=[t for _, t in arms])
    return C, arms, a_t, attrs


def _with_rubber(rubber, params, given):
    """Fill K, C, prony and the shift law of ``params``/``given`` from a Rubber not given."""
    if rubber is None:
        return
    if isinstance(rubber, str):
        if rubber not in RUBBERS:
            raise ParameterError(f"rubber = {rubber!r} is not a preset: choose one of "
                                 f"{', '.join(sorted(RUBBERS))} or pass an rrm_fast.Rubber.")
        rubber = RUBBERS[rubber]
    if not isinstance(rubber, Rubber):
        raise ParameterError(f"rubber = {rubber!r}: give an rrm_fast.Rubber or a preset name "
                             f"({', '.join(sorted(RUBBERS))}).")
    params.setdefault("K", rubber.K)
    params.setdefault("C", rubber.C)
    if given.get("prony") is None:
        given["prony"] = rubber.prony
    if (given.get("wlf") is None and given.get("arrhenius") is None
            and rubber.shift is not None):
        given["wlf" if isinstance(rubber.shift, WLF) else "arrhenius"] = rubber.shift


@dataclass(frozen=True)
class Setup:
    """Validated inputs of one simulation and the derived step-2 quantities.

    ``arms`` holds the Maxwell arms of the generalised element (None: the Kelvin-Voigt
    element, today's code path); ``params["C"]`` is the dashpot at the temperature;
    ``rubber_attrs`` describe the rubber (temperature, a_T, arms) for a result.
    """

    z: np.ndarray
    dx: float
    mu: np.ndarray
    window: Window
    void: np.ndarray  # 0 on rubber road samples, +inf on voids
    rolling: bool
    beta: float
    area: float
    load: float
    n_warm: int
    params: dict
    arms: Arms | None = None
    rubber_attrs: dict = field(default_factory=dict)

    @property
    def n_steps(self) -> int:
        """N_s, the time steps of this profile under this window."""
        return self.window.n_steps(self.z.size)


def _positive_dx(dx):
    """The profile spacing: a property of the profile, not a model parameter."""
    if isinstance(dx, bool) or not isinstance(dx, numbers.Real):
        raise ParameterError(f"dx = {dx!r} is not a number: dx is the profile spacing "
                             "[m], e.g. 5e-5 for 0.05 mm.")
    dx = float(dx)
    if not math.isfinite(dx) or dx <= 0.0:
        raise ParameterError(f"dx = {dx!r} m is not allowed: dx must be finite and > 0 "
                             "(the profile spacing, e.g. 5e-5 for 0.05 mm).")
    return dx


# Heights beyond these look like a unit slip (mm read as m, say), not like a road.
PLAUSIBLE_HEIGHT = 0.05  # [m] largest |z - mean z|
PLAUSIBLE_SLOPE = 5.0  # [1] RMS of the sample-to-sample slope
PLAUSIBLE_CRR = 1.0  # [1]


def _plausible_heights(z, dx):
    """Warn (RRMWarning) when the profile looks like the wrong unit; it is still used."""
    span = float(np.max(np.abs(z - z.mean())))
    slope = float(np.sqrt(np.mean(np.square(np.diff(z) / dx))))
    if span > PLAUSIBLE_HEIGHT or slope > PLAUSIBLE_SLOPE:
        warnings.warn(
            f"the profile does not look like a road in metres: heights reach {span:.3g} m "
            f"from their mean (plausible: < {PLAUSIBLE_HEIGHT} m) and the RMS slope is "
            f"{slope:.3g} (plausible: < {PLAUSIBLE_SLOPE:g}). z and dx are in metres: "
            "convert millimetres (z * 1e-3).", RRMWarning, stacklevel=4)


def check_heights(z):
    """``z`` as a contiguous float64 1-D array of finite heights, or ProfileError."""
    try:
        z = np.asarray(z, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ProfileError(f"z cannot be read as an array of heights [m]: {exc}") from None
    if z.ndim != 1:
        raise ProfileError(
            f"z has shape {z.shape}: the profile must be a 1-D array of heights [m] (or, "
            "for rrm_fast.simulate, a 2-D areal surface of shape (n_rows, M))."
        )
    if z.size < 3:
        raise ProfileError(
            f"z has {z.size} samples: a profile needs far more than 3 (see the message for "
            "the needed length once it has some)."
        )
    bad = np.flatnonzero(~np.isfinite(z))
    if bad.size:
        raise ProfileError(
            f"z has {bad.size} non-finite heights (first at index {bad[0]}, value {z[bad[0]]!r}): "
            "clean the profile first (rrm_fast.profiles.load_profile interpolates dropouts)."
        )
    return np.ascontiguousarray(z)


def _mu_values(mu_loc):
    values = np.atleast_1d(np.asarray(mu_loc, dtype=object))
    if values.ndim != 1 or values.size == 0:
        raise ParameterError(
            f"mu_loc = {mu_loc!r}: give a float or a non-empty 1-D sequence of floats >= 0."
        )
    return np.array([check("mu_loc", v) for v in values], dtype=np.float64)


def check_parameters(params: dict) -> dict:
    """Every model parameter checked against :data:`rrm_fast.params.PARAMETERS`.

    Returns the parameters normalised (floats, categories, None where nullable, mu_loc an
    array), with registry defaults for those not given; raises ParameterError otherwise.
    """
    unknown = set(params) - set(PARAMETERS)
    if unknown:
        raise ParameterError(f"unknown parameter(s) {', '.join(sorted(unknown))}: the model "
                             f"takes {', '.join(PARAMETERS)}.")
    out = {}
    for name, p in PARAMETERS.items():
        if name not in params and p.default is REQUIRED:
            raise ParameterError(f"{name} is missing: give {name} [{p.unit}], e.g. "
                                 f"{name}={p.example}.")
        value = params.get(name, p.default)
        out[name] = _mu_values(value) if name == "mu_loc" else check(name, value)
    return out


def warm_steps(n_slots: int, dx: float, *, K, C, speed, taus=()) -> int:
    """n_warm = N_w + ceil(5 C V / (K dx) - 1e-9) (MODEL.md "Averaging").

    With Maxwell arms (their relaxation times ``taus`` [s]) the longest relaxation time
    counts: N_w + ceil(5 max(C/K, tau_i) V / dx - 1e-9) ("Generalised tread rubber").
    """
    relax = 5.0 * C * speed / (K * dx)
    if len(taus):
        relax = max(relax, 5.0 * max(taus) * speed / dx)
    return n_slots + math.ceil(relax - 1e-9)


def window_for(dx, *, radius, width, load, K, K_static, geometry, contact_length) -> Window:
    """Step 1 and the checks of its window (MODEL.md "Step 1"); parameters already checked."""
    K_s = K if K_static is None else K_static
    window = contact_window(radius, width, load, K_s, dx, geometry, contact_length)
    k_a = window.half_slots
    if k_a < 1:
        raise ParameterError(
            f"the contact window is {2 * k_a + 1} sample(s) long (k_a = {k_a} at dx = {dx!r} m): "
            "a contact needs at least 3 samples. Use a finer profile spacing dx"
            + (" or a longer contact_length." if contact_length is not None
               else ", a softer K_static or a larger load.")
        )
    return window


def window_inputs(K_static, contact_length) -> tuple:
    """The parameters step 1 reads besides dx (:func:`window_for`): not the load, width,
    K or K_static under a given contact_length, not K under a given K_static."""
    if contact_length is not None:
        return ("radius", "geometry", "contact_length")
    return ("radius", "width", "load", "K" if K_static is None else "K_static", "geometry")


def window_key(dx, params):
    """What the window depends on, and nothing else: cells with one key share step 1
    (its window, or its error), and cells that differ in a parameter it does not read
    share it. K_static = K and K_static not given have one key."""
    names = window_inputs(params["K_static"], params["contact_length"])
    return (dx,) + tuple(params[n] for n in names)


def plan_cell(n_samples, dx, params, window=None, taus=()):
    """Every check of a cell that needs no heights: step 1, grooves, profile length.

    Parameters
    ----------
    n_samples : int
        Profile length M [samples].
    dx : float
        Profile spacing [m].
    params : dict
        Checked parameters (:func:`check_parameters`).
    window : Window, optional
        The cell's step-1 window when the caller has it already (cells that share
        :func:`window_key` share it).
    taus : sequence of float, optional
        Relaxation times tau_i [s] of the Maxwell arms at the temperature (the longest
        sets the warm-up); ``params["C"]`` is then the dashpot at the temperature.

    Returns
    -------
    window : Window
    n_warm : int
    grooves : tuple of int or None
        (P, G) in samples, or None without a tread pattern.
    """
    if n_samples > MAX_PROFILE_SAMPLES:
        raise ProfileError(
            f"the profile has {n_samples} samples ({n_samples * dx:.6g} m at dx = {dx!r} m), "
            f"more than the limit of {MAX_PROFILE_SAMPLES}: cut it into shorter profiles "
            "(x_range) or resample it to a coarser dx."
        )
    if window is None:
        window = window_for(dx, **{k: params[k] for k in (
            "radius", "width", "load", "K", "K_static", "geometry", "contact_length")})
    k_a = window.half_slots
    if k_a < MIN_HALF_SLOTS_WARN:
        warnings.warn(
            f"the contact half window has only k_a = {k_a} slots (dx = {dx!r} m); results "
            "converge once k_a >= ~80. Use a finer profile spacing for trustworthy numbers.",
            RRMWarning, stacklevel=4,
        )
    grooves = _grooves(dx, params["groove_pitch"], params["groove_width"], window.n_slots)
    k_dx = params["K"] * dx
    relax = 5.0 * params["C"] * params["speed"] / k_dx if k_dx > 0.0 else math.inf
    if len(taus) and not 5.0 * max(taus) * params["speed"] / dx < MAX_PROFILE_SAMPLES:
        slowest = MAX_PROFILE_SAMPLES * dx / (5.0 * params["speed"])  # [s]
        raise ProfileError(
            f"the warm-up needs 5 tau V / dx = {5.0 * max(taus) * params['speed'] / dx:.3g} "
            f"steps for the slowest Maxwell arm (tau = {max(taus):.3g} s at this "
            f"temperature, speed = {params['speed']:.6g} m s-1, dx = {dx:.6g} m), more than "
            f"the {MAX_PROFILE_SAMPLES} samples any profile may have (this one has "
            f"{n_samples}): drop the arms with tau above {slowest:.3g} s (too slow to relax "
            "within the warm-up; a spring added to K acts the same), raise the temperature "
            "or roll faster.")
    if not relax < MAX_PROFILE_SAMPLES:  # the warm-up alone outgrows any profile
        raise ProfileError(
            f"the warm-up needs 5 C V / (K dx) = {relax:.3g} steps (C = {params['C']:.6g} "
            f"N s m-3, speed = {params['speed']:.6g} m s-1, K = {params['K']:.6g} N m-3, "
            f"dx = {dx:.6g} m), more than the {MAX_PROFILE_SAMPLES} samples any profile may "
            f"have (this one has {n_samples}): lower C or the speed, or raise K."
        )
    n_warm = warm_steps(window.n_slots, dx, K=params["K"], C=params["C"],
                        speed=params["speed"], taus=taus)
    if window.n_steps(n_samples) - n_warm < window.n_slots:
        need = 2 * k_a + 2 + n_warm + window.n_slots
        raise ProfileError(
            f"the profile has {n_samples} samples ({n_samples * dx:.6g} m at dx = {dx!r} m) "
            f"but this tire needs at least {need} ({need * dx:.6g} m): {2 * k_a + 2} for the "
            f"window (N_w = {window.n_slots}), {n_warm} warm-up steps and {window.n_slots} "
            "averaging steps. Use a longer profile (or a smaller contact, or less damping "
            "C V / K)."
        )
    return window, n_warm, grooves


def prepare(z, dx, *, checked=False, window=None, prony=None, temperature=None, wlf=None,
            arrhenius=None, rubber=None, **params):
    """Validate every argument, run step 1 and derive the step-2 constants (a :class:`Setup`).

    ``checked=True`` skips the per-value checks of the heights and the parameters (the
    sweep has made them once, in the client); the checks that combine values always run.
    ``prony``, ``temperature``, ``wlf``, ``arrhenius`` and ``rubber`` are those of
    :func:`simulate` (always checked); without arms and temperature the Setup is today's.
    """
    given = {"prony": prony, "wlf": wlf, "arrhenius": arrhenius}
    _with_rubber(rubber, params, given)
    if temperature is not None:  # the registry's bounds and units ("20 degC"), as configs
        temperature = check("temperature", temperature)
    if checked:
        z = np.ascontiguousarray(z, dtype=np.float64)
        dx = float(dx)
        params = {**{n: p.default for n, p in PARAMETERS.items()}, **params}
        params["mu_loc"] = np.asarray(params["mu_loc"], dtype=np.float64).reshape(-1)
    else:
        dx = _positive_dx(dx)
        params = check_parameters(params)
        z = check_heights(z)
    if params.get("G"):  # a shear layer couples rows: a profile has one (MODEL.md, areal)
        raise ParameterError(f"G = {params['G']!r} N m-1 couples the rows of an areal "
                             "surface; this is a 1-D profile: use G = 0 (or an areal z).")
    _plausible_heights(z, dx)
    rubber_attrs = {}
    arms = ()
    if (given["prony"] is not None or temperature is not None or given["wlf"] is not None
            or given["arrhenius"] is not None):
        params["C"], arms, _, rubber_attrs = shifted_rubber(
            params["C"], given["prony"], temperature, given["wlf"], given["arrhenius"])
    window, n_warm, grooves = plan_cell(z.size, dx, params, window,
                                        taus=[t for _, t in arms])
    void = np.zeros(z.size)
    if grooves is not None:
        pitch, groove = grooves
        void[np.arange(z.size) % pitch < groove] = np.inf
    K, C, speed = params["K"], params["C"], params["speed"]
    dt = dx / speed
    beta = C / (C + K * dt)
    area = params["width"] * dx * (K + C / dt)
    mu = params.pop("mu_loc")
    if params["K_static"] is None:
        params["K_static"] = K
    arm_setup = arms_for(arms, K=K, C=C, dx=dx, speed=speed)
    if arm_setup is not None:
        area = params["width"] * dx * arm_setup.k_eff
    return Setup(z, dx, mu, window, void, params["kinematics"] == "rolling", beta, area,
                 params["load"], n_warm, params, arm_setup, rubber_attrs)


def _grooves(dx, groove_pitch, groove_width, n_slots):
    """(P, G) in samples: road sample j meets rubber iff (j mod P) >= G (MODEL.md "Tread")."""
    width = groove_width
    if groove_pitch is None:
        if width > 0.0:
            raise ParameterError(
                f"groove_width = {width!r} m needs a groove_pitch: give groove_pitch [m] "
                "(e.g. 4e-3) or set groove_width=0."
            )
        return None
    pitch = groove_pitch
    p = math.floor(pitch / dx + 0.5)
    g = math.floor(width / dx + 0.5)
    if p < 1:
        raise ParameterError(
            f"groove_pitch = {pitch!r} m is below half the profile spacing dx = {dx!r} m: "
            "give a pitch of at least one sample."
        )
    if g >= p:
        raise ParameterError(
            f"groove_width = {width!r} m ({g} samples) >= groove_pitch = {pitch!r} m "
            f"({p} samples) leaves no rubber: make the groove narrower than the pitch."
        )
    if g >= n_slots:
        raise ParameterError(
            f"groove_width = {width!r} m ({g} samples) is not narrower than the contact "
            f"window ({n_slots} samples): some steps would have no rubber in contact. "
            "Make the groove narrower or the contact longer."
        )
    return p, g


def energy_steps(setup: Setup, steps: dict) -> tuple[np.ndarray, np.ndarray]:
    """Energy dissipated in each step and elastic energy stored after it [J].

    MODEL.md "Energy audit": the dampers dissipate l dx C (w - w_prev)^2 / dt per rubber
    element and step; a state that leaves the rubber (the element leaving the window in
    ``rolling``, a state reset over a void) takes l dx K C / (2 C + K dt) w^2 with it, the
    damper's share of its free relaxation. The stored energy is l dx K w^2 / 2 summed
    over the window.

    With Maxwell arms ("Generalised tread rubber") their dissipation and spring energy per
    unit area (``steps["arms"]``, ``steps["arms_stored"]``) add l dx times themselves, and
    a released state takes its whole elastic energy l dx K w^2 / 2 (with its arms'
    sigma_i^2 / (2 K_i), in ``steps["arms"]``): out of contact the element relaxes at zero
    force, so its free relaxation dissipates all it stores (the continuous-time sum; the
    Kelvin-Voigt factor K C / (2 C + K dt) holds for w <- beta w only, and with C = 0 it
    would drop the spring energy the arms hold compressed: crr_dissipation on a flat
    rolling + circle road then fell 3-8 % short of crr_moment).
    """
    damper, released, arms = _energy_factors(setup, "arms" in steps)
    patch = setup.params["width"] * setup.dx
    stored = 0.5 * patch * setup.params["K"] * steps["stored"]
    dissipated = damper * steps["damped"] + released * steps["released"]
    if "arms" in steps:
        return dissipated + arms * steps["arms"], stored + patch * steps["arms_stored"]
    return dissipated, stored


def _energy_factors(setup: Setup, with_arms: bool) -> tuple[float, float, float]:
    """The factors of the damper sum, the released sum and the arms' loss in D_n [J]."""
    p = setup.params
    dt = setup.dx / p["speed"]
    patch = p["width"] * setup.dx
    if with_arms:
        return patch * p["C"] / dt, 0.5 * patch * p["K"], patch
    return patch * p["C"] / dt, patch * p["K"] * p["C"] / (2.0 * p["C"] + p["K"] * dt), 0.0


SEM_BLOCKS = 16  # batch means: the number of blocks once the profile is long enough


def averaging_range(n_warm: int, n_steps: int) -> tuple[int, int, int]:
    """(n_warm, block, n_blocks) of MODEL.md "Averaging" and the batch means.

    Sixteen blocks, none shorter than the memory of a step (one window plus five
    relaxation lengths, the warm-up): blocks that grow with the profile keep the
    estimate honest where Crr_n is correlated beyond one block (MODEL.md).
    """
    block = max(n_warm, (n_steps - n_warm) // SEM_BLOCKS, 1)
    return n_warm, block, (n_steps - n_warm) // block


def averages_of(averages, n_mu, n_avg, block, n_blocks, dx) -> tuple:
    """Mean, population std and standard error (MODEL.md "Energy audit and error bars") of
    Crr_n per mu, the locked element-steps per mu and the means of the CELL_SUMS and of
    S_n / W ("slope"), from a row of averaging sums."""
    per_mu = averages[:(n_mu + 1) * MU_STRIDE].reshape(n_mu + 1, MU_STRIDE)
    blocks = per_mu[:, :n_blocks]
    crr = (blocks.sum(axis=1) + per_mu[:, MAX_BLOCKS]) / n_avg
    dev = per_mu[:, MAX_BLOCKS + 1] / n_avg  # Crr_n - c, c = Crr_{n_warm}
    with np.errstate(invalid="ignore"):
        crr_std = np.sqrt(np.maximum(per_mu[:, MAX_BLOCKS + 2] / n_avg - dev * dev, 0.0))
    crr_sem = np.full(n_mu + 1, np.nan)
    if n_blocks >= 2:
        crr_sem = batch_sem(blocks, averages[delta_ends_at(n_mu):][:n_blocks + 1], n_avg,
                            block, dx)
    locked = per_mu[:, MAX_BLOCKS + 3].astype(np.int64)
    cells = averages[(n_mu + 1) * MU_STRIDE:delta_ends_at(n_mu)]
    mean = dict(zip(CELL_SUMS, cells / n_avg), slope=crr[n_mu])
    return crr[:n_mu], crr_std[:n_mu], crr_sem[:n_mu], locked[:n_mu], mean


def batch_sem(blocks, delta_ends, n_avg, block, dx):
    """crr_sem from the block sums of Crr_n [mu, block] and delta at the block ends.

    Batch means of X_n = Crr_n + (delta_n - delta_(n-1)) / dx, the step's energy balance
    without the load's work on the tire's vertical motion (which telescopes, so that
    batch means of Crr_n itself overstate the error, 4x in ``rolling``), and the part of
    mean Crr that this work leaves, -(delta_end - delta_start) / (n_avg dx), in
    quadrature (MODEL.md "Energy audit and error bars").
    """
    n_blocks = blocks.shape[1]
    x = (blocks + np.diff(delta_ends) / dx) / block
    dev = x - x.mean(axis=1)[:, None]
    var_x = (dev * dev).sum(axis=1) / ((n_blocks - 1) * n_blocks)  # std^2 (ddof 1) / n
    d = delta_ends - delta_ends.mean()
    var_ends = 2.0 * float(d @ d) / (d.size - 1) / (n_avg * dx) ** 2
    return np.sqrt(var_x + var_ends)


def _reduce(setup: Setup, steps: dict, keep_steps: bool) -> Result:
    """MODEL.md "Averaging": drop n_warm steps, average the rest, flag wedge locks.

    From the averaging sums the time loops form (``steps["averages"]``), or, for the loops
    that store per-step values only, the same sums formed from those.
    """
    n0 = setup.n_warm
    averages = steps.get("averages")
    n_steps = setup.n_steps if averages is not None else steps["crr"].shape[1]
    _, block, n_blocks = averaging_range(n0, n_steps)
    if averages is None:
        averages = series_averages(steps, (n0, block, n_blocks))
    n_avg = n_steps - n0
    crr, crr_std, crr_sem, locked, mean = averages_of(averages, setup.mu.size, n_avg, block,
                                                      n_blocks, setup.dx)
    wedge = locked > 0
    crr, crr_std, crr_sem = (np.where(wedge, np.nan, x) for x in (crr, crr_std, crr_sem))
    audited = steps.get("audited", "damped" in steps)  # audit=False leaves its sums 0
    if audited:
        damper, released, arms = _energy_factors(setup, "arms" in steps)
        dissipated = damper * mean["damped"] + released * mean["released"]
        if "arms" in steps:
            dissipated += arms * float(steps["arms"][n0:].mean())
        damping = dissipated / (setup.load * setup.dx)
    # friction work per step = (Crr_n W - sum F s) dx: Eq. 2 is s F plus the friction
    friction = crr - mean["slope"] if audited else None
    if n_blocks < 2:
        warnings.warn(
            f"crr_sem is undefined: the {n_avg} averaging steps hold fewer than "
            f"two blocks of {block} steps (the warm-up: one window plus five relaxation "
            "lengths). Use a "
            f"profile at least {(2 * block - n_avg) * setup.dx:.3g} m longer for "
            "an error bar.", RRMWarning, stacklevel=4)
    if np.nanmax(np.abs(crr), initial=0.0) > PLAUSIBLE_CRR:
        warnings.warn(
            f"|Crr| = {float(np.nanmax(np.abs(crr))):.3g} is above {PLAUSIBLE_CRR:g}, beyond any "
            "measured tire: check the units of z, dx and the rubber (SI: m, N m-3, N s m-3); "
            "with them right, steep slopes under a damped tread make Eq. 2 large.",
            RRMWarning, stacklevel=4)
    status = np.where(wedge, metadata.STATUS_WEDGE_LOCKED, metadata.STATUS_OK).astype(np.int8)
    return Result(
        mu_loc=setup.mu, crr=crr, crr_std=crr_std, locked_steps=locked.astype(np.int64),
        status=status, crr_moment=float(mean["moment"]),
        contact_fraction=float(mean["contact"]), delta_mean=float(mean["delta"]),
        half_slots=setup.window.half_slots, n_warm=n0, n_avg=int(n_avg),
        delta0=setup.window.delta0, dx=setup.dx,
        crr_dissipation=damping + friction if audited else None, crr_sem=crr_sem,
        sem_block=block, steps=_kept_steps(setup, steps) if keep_steps else None,
        load_mean=float(mean["load"]),
    )


def _kept_steps(setup: Setup, steps: dict) -> dict:
    """The per-step outputs a Result keeps (``keep_steps``), with the energy series."""
    if "crr" not in steps or steps["crr"].shape[-1] == 0:
        raise ValueError("keep_steps needs the per-step outputs: run the kernel with "
                         "series=True.")
    kept = {k: v for k, v in steps.items() if k not in ("averages", "audited")}
    if "damped" in kept:
        dissipated, stored = energy_steps(setup, kept)
        kept.update(dissipated=dissipated, stored_energy=stored)
    return kept


def _start(setup: Setup) -> float:
    """Warm start of the first load-balance solve: delta0 (0 when L_c replaced step 1)."""
    delta0 = setup.window.delta0
    return delta0 if math.isfinite(delta0) else 0.0


def _averaging(setup: Setup) -> tuple[int, int, int]:
    return averaging_range(setup.n_warm, setup.n_steps)


def _kernel_steps(setup: Setup, audit=True, series=True) -> dict:
    """The one-cell kernel's outputs for ``setup``: its averaging sums, with ``series``
    its per-step values (the arms' loop always audits and keeps them)."""
    w = setup.window
    arms = setup.arms
    if arms is not None:
        return run_arms_kernel(setup.z, w.h, w.h_slope, setup.void, setup.mu, setup.dx,
                               setup.rolling, arms.c_w, setup.area, setup.load, _start(setup),
                               setup.n_steps, arms.alpha, arms.gamma, arms.k_eff, arms.phi1,
                               arms.kphi2, arms.half_inv_k)
    return dict(run_kernel(setup.z, w.h, w.h_slope, setup.void, setup.mu, setup.dx,
                           setup.rolling, setup.beta, setup.area, setup.load, _start(setup),
                           setup.n_steps, audit=audit, averaging=_averaging(setup),
                           series=series), audited=audit)


def run(setup: Setup, keep_steps=False, engine="kernel", audit=True) -> Result:
    """Run step 2 on a prepared :class:`Setup` (``engine="numpy"`` runs the slow reference).

    ``audit=False`` skips the energy audit's sums in the Kelvin-Voigt kernel (MODEL.md
    "Energy audit"; faster, see the README's performance section): the Result's
    ``crr_dissipation`` is then None. Every other output keeps its bits.
    """
    w = setup.window
    if engine == "kernel":
        steps = _kernel_steps(setup, audit, series=keep_steps)
    elif engine == "numpy":
        from .reference import roll_reference

        p = setup.params
        steps = roll_reference(setup.z, setup.dx, h=w.h, h_slope=w.h_slope,
                               rubber=setup.void == 0.0, mu=setup.mu, rolling=setup.rolling,
                               K=p["K"], C=p["C"], width=p["width"], load=p["load"],
                               speed=p["speed"], n_steps=setup.n_steps,
                               prony=setup.arms.pairs if setup.arms is not None else ())
    else:
        raise ParameterError(f"engine = {engine!r} is not 'kernel' or 'numpy'.")
    return _reduce(setup, steps, keep_steps)


# --- many cells of one profile: the batched kernel -------------------------------------
# A batch gives each cell the bits run() gives it (rrm_fast/kernel.py: both time loops
# sum in one fixed order), so a sweep may batch freely.

MIN_BATCH = 5  # fewer compatible cells than this run one by one: a batch costs as much
#                as BATCH cells, about 5 one-cell runs (NOTES.md, "Batched kernel")
BATCH_BYTES = 1 << 30  # at most this much memory for the per-step outputs of one batch


class _Contents:
    """A small integer per distinct array content: identity first, then equality."""

    def __init__(self):
        self._by_id = {}
        self._by_probe = {}
        self._count = 0

    def __call__(self, arr) -> int:
        hit = self._by_id.get(id(arr))
        if hit is not None and hit[0] is arr:
            return hit[1]
        probe = (arr.shape, arr.dtype.str, arr[::max(1, arr.size // 32)].tobytes())
        same = self._by_probe.setdefault(probe, [])
        for other, index in same:
            if np.array_equal(other, arr):
                break
        else:
            index = self._count
            self._count += 1
            same.append((arr, index))
        self._by_id[id(arr)] = (arr, index)
        return index


def _batch_key(setup: Setup, contents: _Contents) -> tuple:
    """What the cells of one batch share: road, window, tread, kinematics, mu_loc."""
    w = setup.window
    return (contents(setup.z), setup.dx, setup.rolling, w.half_slots, w.h.tobytes(),
            w.h_slope.tobytes(), contents(setup.void), setup.mu.tobytes(), setup.n_steps,
            setup.arms is None)


def batch_groups(setups, width=BATCH) -> list:
    """Indices of ``setups`` in batches that the batched kernel can run together.

    Cells share a batch when they share the profile (heights and dx), the window (k_a,
    h_k, h'(xi_k)), the tread (void samples), the kinematics and the mu_loc list; their
    K, C, speed and load may differ (each lane has its own beta, A, W/A and warm start;
    n_warm only enters the reduction). A different window means a different batch:
    padding the smaller window with slots never in contact would move its slots to
    other partial sums (and its steps to other tire centres), so its bits would change.
    A compatible set larger than ``width`` is cut into consecutive batches of ``width``.
    Batches come in the order of their first cell, cells in their order in ``setups``.

    Returns
    -------
    list of list of int
    """
    if not 1 <= width <= BATCH:
        raise ParameterError(f"width = {width!r}: a batch holds 1 to {BATCH} cells.")
    contents = _Contents()
    open_batches = {}
    groups = []
    for i, setup in enumerate(setups):
        key = _batch_key(setup, contents)
        group = open_batches.get(key)
        if group is None or len(group) == width:
            group = open_batches[key] = []
            groups.append(group)
        group.append(i)
    return groups


def _batch_bytes(setup: Setup) -> int:
    """Memory of a batch's per-step outputs (BATCH lanes, padding ones included) [bytes]."""
    return BATCH * setup.n_steps * 8 * (8 + 2 * setup.mu.size)


def batch_steps(setups, audit=True, series=True) -> list:
    """Outputs of compatible setups (one batch of :func:`batch_groups`).

    Runs the batched kernel when it pays (at least ``MIN_BATCH`` cells, and with
    ``series`` per-step outputs within ``BATCH_BYTES``), otherwise the one-cell kernel
    cell by cell: either way each dict is the one :func:`run` reduces for that setup, bit
    for bit. Pass each to :func:`reduce_steps`. ``audit=False``: without the energy audit
    (see :func:`run`); ``series=False``: the averaging sums only, no per-step values
    (much faster in a sweep, which keeps none; then ``reduce_steps(..., keep_steps=False)``).
    """
    setups = list(setups)
    if not 1 <= len(setups) <= BATCH:
        raise ParameterError(f"{len(setups)} setups: a batch holds 1 to {BATCH} cells "
                             "(group them with batch_groups).")
    contents = _Contents()
    key = _batch_key(setups[0], contents)
    for i, s in enumerate(setups[1:], 1):
        if _batch_key(s, contents) != key:
            raise ParameterError(
                f"setups[{i}] cannot share a batch with setups[0]: a batch needs one profile, "
                "window, tread, kinematics and mu_loc list (group them with batch_groups).")
    # Cells with Maxwell arms run one by one (the batched loop has no arms yet); they
    # never share a batch with Kelvin-Voigt cells (_batch_key).
    if (len(setups) < MIN_BATCH or (series and _batch_bytes(setups[0]) > BATCH_BYTES)
            or setups[0].arms is not None):
        return [_kernel_steps(s, audit, series) for s in setups]
    s0 = setups[0]
    w = s0.window
    return [dict(st, audited=audit) for st in run_batch_kernel(
        s0.z, w.h, w.h_slope, s0.void, s0.mu, s0.dx, s0.rolling, [s.beta for s in setups],
        [s.area for s in setups], [s.load for s in setups], [_start(s) for s in setups],
        s0.n_steps, audit=audit, averaging=[_averaging(s) for s in setups], series=series)]


def reduce_steps(setup: Setup, steps: dict, keep_steps=False) -> Result:
    """MODEL.md "Averaging" of one cell's kernel outputs (:func:`batch_steps`): the
    :class:`Result` of run(); ``keep_steps`` needs the per-step series."""
    return _reduce(setup, steps, keep_steps)


def run_batch(setups, keep_steps=False, width=BATCH, audit=True) -> list:
    """``[run(s, keep_steps, audit=audit) for s in setups]``, bit for bit, batched.

    The setups are grouped by :func:`batch_groups`; each group runs through
    :func:`batch_steps` and each cell is reduced as soon as its group is done (warnings
    of the reduction come group by group). Returns the Results in the order of
    ``setups``.
    """
    setups = list(setups)
    results = [None] * len(setups)
    for group in batch_groups(setups, width):
        for i, steps in zip(group, batch_steps([setups[i] for i in group], audit,
                                               series=keep_steps)):
            results[i] = _reduce(setups[i], steps, keep_steps)
    return results


def compute(z, dx, *, timeseries=False, engine="kernel", audit=True, **params) -> Result:
    """Validate, run and reduce one simulation; returns a :class:`Result` of plain numbers."""
    return run(prepare(z, dx, **params), keep_steps=timeseries, engine=engine, audit=audit)


def to_dataset(result: Result, params: dict | None = None):
    """Wrap a :class:`Result` in the annotated xarray Dataset that :func:`simulate` returns."""
    import xarray as xr

    mu = ("mu_loc",)
    ds = xr.Dataset(
        {
            "crr": (mu, result.crr),
            "crr_std": (mu, result.crr_std),
            "crr_sem": (mu, result.crr_sem),
            "locked_steps": (mu, result.locked_steps),
            "status": (mu, result.status),
            "crr_moment": ((), result.crr_moment),
            "contact_fraction": ((), result.contact_fraction),
            "delta_mean": ((), result.delta_mean),
        },
        coords={"mu_loc": result.mu_loc},
        attrs={"half_slots": result.half_slots, "n_warm": result.n_warm,
               "n_avg": result.n_avg, "delta0": result.delta0,
               "sem_block": result.sem_block},
    )
    if result.crr_dissipation is not None:
        ds["crr_dissipation"] = (mu, result.crr_dissipation)
    if result.steps is not None:
        s = result.steps
        n_steps = s["delta"].shape[0]
        x = (result.half_slots + 1 + np.arange(n_steps)) * result.dx
        ds = ds.assign(
            crr_t=(("step", "mu_loc"), s["crr"].T),
            delta_t=(("step",), s["delta"]),
            load_t=(("step",), s["load"]),
        ).assign_coords(step=np.arange(n_steps), x=("step", x))
        if "dissipated" in s:
            ds = ds.assign(dissipation_t=(("step",), s["dissipated"]),
                           energy_t=(("step",), s["stored_energy"]))
    if params:
        for key, value in params.items():
            if value is not None:
                ds.attrs[key] = value
    return metadata.annotate(ds)


def simulate(z, dx, *, radius, width, load, speed, K=None, C=None, mu_loc,
             kinematics="patch", geometry="deformed", K_static=None, contact_length=None,
             groove_pitch=None, groove_width=0.0, timeseries=False, prony=None,
             temperature=None, wlf=None, arrhenius=None, rubber=None, G=0.0, audit=True,
             self_heating=None):
    """Roll a tire over a road profile and return its rolling resistance (the RRM).

    A 2-D ``z`` of shape (n_rows, M) runs the areal model (:func:`rrm_fast.areal.
    simulate_areal`, MODEL.md "Areal (3-D) model"); a 1-D ``z`` the model of the paper.

    Parameters
    ----------
    z : array_like
        Road heights [m], uniform spacing, positive up; taken as given (no detrending).
    dx : float
        Profile spacing [m]; the tire advances one sample per time step.
    radius, width : float
        Tire radius R and width l [m].
    load : float
        Normal load W [N].
    speed : float
        Rolling speed V [m s-1].
    K : float
        Rubber stiffness per unit area and compression [N m-3] (the long-time stiffness
        with Maxwell arms). Required unless ``rubber`` gives it.
    C : float
        Rubber viscosity, Kelvin-Voigt dashpot [N s m-3]; 0 for an elastic tread.
        Required unless ``rubber`` gives it; at ``temperature`` it is multiplied by a_T.
    mu_loc : float or sequence of float
        Local friction coefficients [1]; all are evaluated in the same pass.
    kinematics : {"patch", "rolling"}
        Tread elements fixed in the contact patch, or each staying on its road sample.
    geometry : {"deformed", "circle"}
        Flattened carcass (h_k = 0) or the undeformed circle in the window.
    K_static : float, optional
        Stiffness of the static contact of step 1 [N m-3]; default K.
    contact_length : float, optional
        Apparent contact length L_c [m]; replaces step 1 (delta0 is then NaN).
    groove_pitch, groove_width : float, optional
        Tread pattern [m]; road sample j meets rubber iff (j mod P) >= G.
    timeseries : bool
        Also return the per-step ``crr_t``, ``delta_t`` and ``load_t`` over all steps.
    prony : sequence of (float, float), optional
        Maxwell arms (K_i [N m-3], tau_i [s]) in parallel with (K, C): the generalised
        element of MODEL.md "Generalised tread rubber". None or empty: Kelvin-Voigt.
    temperature : float or str, optional
        Rubber temperature [K], or a string with units (``"20 degC"``); needs ``wlf`` or
        ``arrhenius``. C and every tau_i are
        multiplied by the shift factor a_T (1 exactly at T_ref).
    wlf : (C1, C2, T_ref), optional
        WLF shift: log10 a_T = -C1 (T - T_ref) / (C2 + T - T_ref), C2 and T_ref in K.
    arrhenius : (E_a, T_ref), optional
        Arrhenius shift: ln a_T = (E_a / R) (1/T - 1/T_ref), E_a [J mol-1], T_ref [K].
    rubber : rrm_fast.Rubber or str, optional
        A compound (or the name of one in ``rrm_fast.RUBBERS``) that fills K, C, prony and
        the shift law where they are not given.
    G : float
        Transverse shear stiffness of the tread layer [N m-1] coupling the rows of an
        areal ``z``; must be 0 for a 1-D ``z``.
    audit : bool
        Compute the energy audit (``crr_dissipation``, and ``dissipation_t``/``energy_t``
        with ``timeseries``; MODEL.md "Energy audit"). False leaves those variables out
        and runs the Kelvin-Voigt kernel faster (the README's performance section says by
        how much); every other output is bit for bit the same.
    self_heating : dict, optional
        ``{"h_c": W K-1, "tol": K, "max_iter": n}``: the tread heats above the ambient
        ``temperature`` until the dissipated power crr_dissipation W V equals
        h_c (T - T_a) (MODEL.md "Self-heating"; needs a shift law and one mu_loc value).
        None (the default): the rubber is at ``temperature``.

    Returns
    -------
    xarray.Dataset
        ``crr``, ``crr_std``, ``locked_steps``, ``status`` over ``mu_loc``; the 0-d
        ``crr_moment``, ``contact_fraction``, ``delta_mean``; attributes ``half_slots``,
        ``n_warm``, ``n_avg``, ``delta0`` and the inputs (every parameter but mu_loc, the
        coordinate; K_static filled in, None values left out; C at the temperature);
        with a rubber model also ``temperature``, ``shift_factor``, ``wlf`` or
        ``arrhenius``, and ``prony_K``, ``prony_tau`` (tau_i at the temperature); with
        ``self_heating`` ``temperature`` is the one found and ``ambient_temperature``,
        ``self_heating_power``, ``_residual``, ``_iterations``, ``_converged`` say how.

    Raises
    ------
    rrm_fast.RRMError
        For any invalid argument, before compiled code runs.
    """
    if not isinstance(audit, (bool, np.bool_)):  # "no" would be truthy
        raise ParameterError(f"audit = {audit!r}: give True or False.")
    if np.ndim(z) == 2:
        given = [k for k, v in (("prony", prony), ("temperature", temperature), ("wlf", wlf),
                                ("arrhenius", arrhenius), ("rubber", rubber),
                                ("self_heating", self_heating)) if v]
        if given:
            raise ParameterError(f"{', '.join(given)}: the areal model takes the Kelvin-Voigt "
                                 "rubber (K, C) only; give a 1-D z for Prony arms.")
        from .areal import simulate_areal

        return simulate_areal(z, dx, radius=radius, width=width, load=load, speed=speed,
                              K=K, C=C, mu_loc=mu_loc, kinematics=kinematics,
                              geometry=geometry, K_static=K_static,
                              contact_length=contact_length, groove_pitch=groove_pitch,
                              groove_width=groove_width, G=G, timeseries=timeseries,
                              audit=audit)
    if check("G", G) != 0.0:
        raise ParameterError(f"G = {G!r} N m-1 couples the rows of an areal surface: give a "
                             "2-D z of shape (n_rows, M), or G=0 for a profile.")
    rubber_kw = {k: v for k, v in (("K", K), ("C", C)) if v is not None}
    kw = dict(radius=radius, width=width, load=load, speed=speed, mu_loc=mu_loc,
              kinematics=kinematics, geometry=geometry, K_static=K_static,
              contact_length=contact_length, groove_pitch=groove_pitch,
              groove_width=groove_width, prony=prony, temperature=temperature, wlf=wlf,
              arrhenius=arrhenius, rubber=rubber, **rubber_kw)
    if self_heating is not None:
        from .heating import simulate_self_heating

        return simulate_self_heating(z, dx, self_heating, timeseries=timeseries,
                                     audit=audit, **kw)
    setup = prepare(z, dx, **kw)
    return to_dataset(run(setup, keep_steps=timeseries, audit=audit),
                      dict(setup.params, **setup.rubber_attrs))


def contact_forces(z, dx, step=None, **params):
    """The element forces under the tire at one step, for plots of the contact.

    Runs the numpy reference up to ``step`` (only the profile it needs), so it is slow
    but independent of the kernel. ``step`` defaults to the middle step; ``params`` are
    those of :func:`simulate`.

    Returns
    -------
    dict
        ``xi`` slot positions from the tire centre [m], ``x`` their road positions [m],
        ``force`` F_k [N], ``pressure`` F_k / (l dx) [Pa], ``road`` z under the slots [m],
        ``delta`` [m], ``tire``, the undeformed tire surface h_k - delta in road heights
        [m], and ``step``.
    """
    from .reference import roll_reference

    setup = prepare(z, dx, **params)
    w = setup.window
    k_a = w.half_slots
    n_steps = setup.n_steps
    step = n_steps // 2 if step is None else int(step)
    if not 0 <= step < n_steps:
        raise ParameterError(f"step = {step} is outside 0..{n_steps - 1} for this profile.")
    stop = step + 2 * k_a + 3
    p = setup.params
    out = roll_reference(setup.z[:stop], setup.dx, h=w.h, h_slope=w.h_slope,
                         rubber=setup.void[:stop] == 0.0, mu=setup.mu, rolling=setup.rolling,
                         K=p["K"], C=p["C"], width=p["width"], load=p["load"],
                         speed=p["speed"], n_steps=step + 1, record_step=step,
                         prony=setup.arms.pairs if setup.arms is not None else ())
    j = np.arange(step + 1, step + 2 * k_a + 2)
    delta = float(out["delta"][step])
    return {
        "xi": np.arange(-k_a, k_a + 1) * setup.dx,
        "x": j * setup.dx,
        "force": out["forces"],
        "pressure": out["forces"] / (p["width"] * setup.dx),
        "road": setup.z[j],
        "delta": delta,
        "tire": w.h - delta,
        "step": step,
    }
