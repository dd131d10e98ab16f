"""Self-heating: the steady tread temperature of a lumped heat balance (MODEL.md
"Generalised tread rubber", "Self-heating").

The tread dissipates P(T) = crr_dissipation(T) W V [W] and gives off h_c (T - T_a); the
temperature T where the two balance is found by a bracketed root search on
f(T) = T - T_a - P(T) / h_c (:func:`solve_balance`), each evaluation of P one simulation
at T (:func:`simulate_self_heating`, what ``simulate(..., self_heating=...)`` runs).
A simplification: one uniform tread temperature, no heat into the road, steady state.
"""

from __future__ import annotations

import math
import numbers
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace

from .errors import ParameterError, RRMWarning
from .params import check
from .rubber import RUBBERS

__all__ = ["SelfHeating", "Balance", "check_self_heating", "solve_balance",
           "heat_balance", "not_converged_message", "simulate_self_heating"]


@dataclass(frozen=True)
class SelfHeating:
    """The options of the balance.

    Attributes
    ----------
    h_c : float
        Heat-transfer conductance of the tread to ambient [W K-1]; ``math.inf``: an
        isothermal tread (T = T_a).
    tol : float
        Tolerance on the balance, |T - T_a - P(T) / h_c| <= tol [K].
    max_iter : int
        Most simulations (evaluations of P) run.
    """

    h_c: float
    tol: float = 0.01
    max_iter: int = 20


EXAMPLE = 'self_heating={"h_c": 2.0} (h_c [W K-1]; optional "tol" [K], "max_iter")'
MAX_ITER = 1000  # most simulations one balance may run (max_iter)


def check_self_heating(spec) -> SelfHeating:
    """``spec`` (a dict with key ``h_c`` and optional ``tol``, ``max_iter``) as a
    :class:`SelfHeating`, or ParameterError."""
    if isinstance(spec, SelfHeating):
        spec = {"h_c": spec.h_c, "tol": spec.tol, "max_iter": spec.max_iter}
    if not isinstance(spec, Mapping):
        raise ParameterError(f"self_heating = {spec!r}: give a dict, e.g. {EXAMPLE}; None "
                             "(the default) turns self-heating off.")
    unknown = sorted(set(spec) - set(SelfHeating.__dataclass_fields__))
    if unknown:
        raise ParameterError(f"self_heating has unknown key(s) {', '.join(map(str, unknown))}: "
                             "it takes h_c, tol and max_iter.")
    if "h_c" not in spec:
        raise ParameterError(f"self_heating needs h_c, the tread's heat-transfer conductance "
                             f"to ambient [W K-1]: e.g. {EXAMPLE}.")
    h_c = spec["h_c"]
    if (isinstance(h_c, bool) or not isinstance(h_c, numbers.Real) or math.isnan(h_c)
            or h_c <= 0.0):
        raise ParameterError(f'self_heating["h_c"] = {h_c!r}: give a conductance > 0 '
                             "[W K-1] (math.inf for an isothermal tread).")
    tol = spec.get("tol", SelfHeating.tol)
    if (isinstance(tol, bool) or not isinstance(tol, numbers.Real) or not math.isfinite(tol)
            or tol <= 0.0):
        raise ParameterError(f'self_heating["tol"] = {tol!r}: give a tolerance > 0 [K] '
                             "(default 0.01).")
    max_iter = spec.get("max_iter", SelfHeating.max_iter)
    if (isinstance(max_iter, bool) or not isinstance(max_iter, numbers.Integral)
            or not 1 <= max_iter <= MAX_ITER):
        raise ParameterError(f'self_heating["max_iter"] = {max_iter!r}: give a whole number '
                             f"of simulations from 1 to {MAX_ITER} (default 20).")
    return SelfHeating(float(h_c), float(tol), int(max_iter))


@dataclass(frozen=True)
class Balance:
    """The outcome of :func:`solve_balance`.

    Attributes
    ----------
    temperature : float
        T [K]: the root found, or (not converged) the evaluated T with the smallest |f|.
    power : float
        P(T) [W].
    residual : float
        f(T) = T - T_a - P(T) / h_c [K].
    iterations : int
        Evaluations of P.
    converged : bool
        |residual| <= tol.
    payload : object
        What ``power`` returned with P at that T.
    """

    temperature: float
    power: float
    residual: float
    iterations: int
    converged: bool
    payload: object


def solve_balance(power: Callable, ambient: float, h_c: float, tol: float = 0.01,
                  max_iter: int = 20) -> Balance:
    """The T where P(T) = h_c (T - T_a), by fixed-point steps to a bracket, then Illinois.

    MODEL.md "Self-heating": from T_0 = T_a, steps T_{k+1} = g(T_k) = T_a + P(T_k) / h_c
    until f(T) = T - g(T) changes sign (the first step does where g does not increase),
    then the Illinois method inside the bracket, until |f| <= tol or ``max_iter``
    evaluations. Never raises for a failure to converge: the Balance says so.

    Parameters
    ----------
    power : callable
        ``power(T) -> (P [W], payload)``.
    ambient : float
        T_a [K].
    h_c : float
        [W K-1], > 0; ``math.inf``: T = T_a after one evaluation.
    tol : float
        [K].
    max_iter : int
        Most evaluations of ``power``.
    """
    best = None
    count = 0

    def f(T):
        nonlocal best, count
        P, payload = power(T)
        count += 1
        r = T - ambient - (P / h_c if math.isfinite(h_c) else 0.0)
        if best is None or (math.isfinite(r) and not abs(best[2]) <= abs(r)):
            best = (T, P, r, payload)
        return r

    def done(converged):
        T, P, r, payload = best
        return Balance(T, float(P), float(r), count, converged, payload)

    a = ambient
    fa = f(a)
    while True:  # fixed-point steps until f changes sign
        if abs(fa) <= tol:
            return done(True)
        if not math.isfinite(fa) or count >= max_iter:
            return done(False)
        b = a - fa  # g(a)
        fb = f(b)
        if not math.isfinite(fb):
            return done(False)
        if abs(fb) <= tol:
            return done(True)
        if (fb > 0.0) != (fa > 0.0):
            break
        a, fa = b, fb
    kept = 0  # which end was kept by the last step: -1 a, +1 b
    while count < max_iter:  # Illinois: the root stays in [a, b]
        c = b - fb * (b - a) / (fb - fa)
        fc = f(c)
        if not math.isfinite(fc):
            return done(False)
        if abs(fc) <= tol:
            return done(True)
        if (fc > 0.0) == (fb > 0.0):
            b, fb = c, fc
            if kept == -1:
                fa *= 0.5
            kept = -1
        else:
            a, fa = c, fc
            if kept == 1:
                fb *= 0.5
            kept = 1
    return done(False)


def _has_shift_law(params) -> bool:
    rubber = params.get("rubber")
    if isinstance(rubber, str):
        rubber = RUBBERS.get(rubber)
    return (params.get("wlf") is not None or params.get("arrhenius") is not None
            or getattr(rubber, "shift", None) is not None)


def heat_balance(prepare_at: Callable, spec: SelfHeating, ambient: float,
                 run: Callable) -> Balance:
    """The steady tread temperature of one cell: :func:`solve_balance` over simulations.

    MODEL.md "Self-heating": P(T) = crr_dissipation(T) W V, each evaluation a simulation
    at T with the ambient state's warm-up. What :func:`simulate_self_heating` and the
    sweep (``rrm_fast.sweep.grid.compute_cells``) run; they differ only in how a setup
    is made and run (the sweep reuses step 1 and records warnings itself). Does not warn:
    the caller reports a Balance that did not converge (:func:`not_converged_message`).

    Parameters
    ----------
    prepare_at : callable
        ``prepare_at(T) -> rrm_fast.model.Setup``: the cell with the rubber at T [K].
    spec : SelfHeating
    ambient : float
        T_a [K].
    run : callable
        ``run(setup) -> rrm_fast.model.Result``, with the energy audit.

    Returns
    -------
    Balance
        Its ``payload`` is ``(setup, result)`` of the temperature returned.
    """
    base = prepare_at(ambient)
    if base.mu.size != 1:
        raise ParameterError(
            f"mu_loc = {[float(m) for m in base.mu]!r}: self_heating balances the dissipation of one mu_loc "
            "value (the temperature depends on it): give one value, or call simulate once "
            "per value.")
    load, speed, n_warm = base.load, base.params["speed"], base.n_warm

    def power(T):
        setup = base if T == ambient else prepare_at(T)
        if setup.n_warm < n_warm:  # the ambient warm-up throughout: Crr(T) continuous
            setup = replace(setup, n_warm=n_warm)
        result = run(setup)
        return float(result.crr_dissipation[0]) * load * speed, (setup, result)

    return solve_balance(power, ambient, spec.h_c, spec.tol, spec.max_iter)


def not_converged_message(balance: Balance, spec: SelfHeating) -> str:
    """The warning for a :class:`Balance` that missed its tolerance."""
    return (f"self_heating did not converge: after {balance.iterations} simulations the "
            f"balance misses by {balance.residual:.3g} K (tol {spec.tol:g} K) at T = "
            f"{balance.temperature:.6g} K"
            + (" (crr_dissipation is NaN: wedge-locked)" if math.isnan(balance.residual)
               else "; raise max_iter or tol") + ". The result is that temperature's.")


def simulate_self_heating(z, dx, self_heating, *, timeseries=False, audit=True,
                          temperature=None, **params):
    """``simulate(z, dx, self_heating=..., temperature=T_a, **params)`` (1-D ``z``).

    Each evaluation of the balance (:func:`heat_balance`) prepares and runs the model at
    a temperature T, with the ambient state's warm-up (MODEL.md "Self-heating"); the
    Dataset is that of the T returned, with the balance's attributes added.
    """
    from .model import prepare, run, to_dataset

    spec = check_self_heating(self_heating)
    if temperature is None or not _has_shift_law(params):
        raise ParameterError(
            "self_heating needs the ambient temperature= [K] (e.g. 293.15 or \"20 degC\") and "
            "a shift law, wlf=(C1, C2, T_ref), arrhenius=(E_a, T_ref) or a rubber with one "
            "(e.g. rubber=\"generic_tread\"): temperature moves the rubber only through it.")
    if not audit:
        raise ParameterError("self_heating balances the dissipated power crr_dissipation W V: "
                             "it needs the energy audit, leave audit=True.")
    ambient = check("temperature", temperature)
    balance = heat_balance(lambda T: prepare(z, dx, temperature=T, **params), spec, ambient,
                           lambda setup: run(setup, keep_steps=timeseries))
    if not balance.converged:
        warnings.warn(not_converged_message(balance, spec), RRMWarning, stacklevel=3)
    setup, result = balance.payload
    attrs = dict(setup.params, **setup.rubber_attrs)
    attrs.update(ambient_temperature=ambient, self_heating_h_c=spec.h_c,
                 self_heating_tol=spec.tol, self_heating_power=balance.power,
                 self_heating_residual=balance.residual,
                 self_heating_iterations=balance.iterations,
                 self_heating_converged=int(balance.converged))
    return to_dataset(result, attrs)
