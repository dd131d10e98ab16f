"""Tread rubber: Kelvin-Voigt pair, Prony series and time-temperature shift (MODEL.md
"Generalised tread rubber").

A :class:`Rubber` holds what the tread element needs: the Kelvin-Voigt pair (K, C), the
Maxwell arms (K_i, tau_i) of a Prony series and, optionally, a shift law (WLF or
Arrhenius) that moves every relaxation time and the dashpot with temperature. Its
:meth:`Rubber.kwargs` are :func:`rrm_fast.simulate` keyword arguments.

Stiffnesses here are those of the model's Winkler layer, per unit area and unit
compression [N m-3]: a modulus E [Pa] over a tread depth h [m] gives K = E / h
(:func:`layer_stiffness`). :meth:`Rubber.from_master_curve` fits a compound to a DMA master
curve with the optional pyvisco library (the ``visco`` extra); everything else needs
numpy only.
"""

from __future__ import annotations

import contextlib
import csv
import io
import math
import numbers
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .errors import MissingDependencyError, ParameterError
from .params import PARAMETERS

__all__ = ["Rubber", "WLF", "Arrhenius", "layer_stiffness", "check_prony", "shift_factor",
           "RUBBERS", "WS_KV", "GENERIC_TREAD"]

GAS_CONSTANT = 8.314462618  # J mol-1 K-1


@dataclass(frozen=True)
class WLF:
    """Williams-Landel-Ferry shift: log10 a_T = -C1 (T - T_ref) / (C2 + T - T_ref).

    Attributes
    ----------
    C1 : float  [1]
    C2 : float  [K]
    T_ref : float  reference temperature [K]
    """

    C1: float
    C2: float
    T_ref: float

    def log10_shift(self, T: float) -> float:
        dT = T - self.T_ref
        if self.C2 + dT <= 0.0:
            hint = (f" Temperatures are in K: did you mean '{T:g} degC'?"
                    if 0.0 <= T <= 100.0 else "")
            raise ParameterError(
                f"temperature = {T:g} K is at or below the WLF singularity T_ref - C2 = "
                f"{self.T_ref - self.C2:.6g} K: WLF holds above the glass transition only."
                + hint
            )
        return -self.C1 * dT / (self.C2 + dT)


@dataclass(frozen=True)
class Arrhenius:
    """Arrhenius shift: ln a_T = (E_a / R) (1/T - 1/T_ref).

    Attributes
    ----------
    E_a : float  activation energy [J mol-1]
    T_ref : float  reference temperature [K]
    """

    E_a: float
    T_ref: float

    def log10_shift(self, T: float) -> float:
        return self.E_a / GAS_CONSTANT * (1.0 / T - 1.0 / self.T_ref) / math.log(10.0)


def shift_factor(law, temperature) -> float:
    """a_T of the shift law ``law`` (WLF or Arrhenius) at ``temperature`` [K].

    Exactly 1.0 at the law's reference temperature. ParameterError for a temperature that
    is not a finite number > 0, below WLF's singularity, or whose a_T overflows.
    """
    if (isinstance(temperature, bool) or not isinstance(temperature, numbers.Real)
            or not math.isfinite(temperature) or temperature <= 0.0):
        raise ParameterError(f"temperature = {temperature!r} K: give a finite absolute "
                             "temperature > 0 [K] (e.g. 293.15 for 20 degC).")
    temperature = float(temperature)
    if temperature == law.T_ref:
        return 1.0
    log10_a = law.log10_shift(temperature)
    if not abs(log10_a) < 300.0:
        raise ParameterError(
            f"temperature = {temperature!r} K gives a shift factor a_T = 1e{log10_a:.0f}, "
            f"out of floating-point range: stay nearer T_ref = {law.T_ref!r} K.")
    return 10.0 ** log10_a


def check_prony(prony, where="prony"):
    """The Maxwell arms as a tuple of (K_i [N m-3], tau_i [s]) pairs, or ParameterError."""
    if prony is None:
        return ()
    try:
        arms = tuple((float(k), float(t)) for k, t in prony)
    except (TypeError, ValueError):
        raise ParameterError(
            f"{where} = {_excerpt(prony)} is not a sequence of (K_i, tau_i) pairs: give e.g. "
            f"{where}=[(1e8, 1e-3), (5e7, 1e-2)] with K_i [N m-3] and tau_i [s]."
        ) from None
    for i, (k, t) in enumerate(arms):
        if not (math.isfinite(k) and k > 0.0 and math.isfinite(t) and t > 0.0):
            raise ParameterError(
                f"{where}[{i}] = ({k!r}, {t!r}): an arm needs a finite stiffness K_i > 0 "
                "[N m-3] and a finite relaxation time tau_i > 0 [s]."
            )
    return arms


def _excerpt(value, limit=60):
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


def layer_stiffness(modulus: float, depth: float) -> float:
    """K = E / h [N m-3]: a layer of modulus ``modulus`` [Pa] and depth ``depth`` [m]."""
    return modulus / depth


@dataclass(frozen=True)
class Rubber:
    """A tread compound for the model.

    Attributes
    ----------
    name : str
    description : str
        What it is and where its numbers come from.
    K : float
        Long-time stiffness of the Kelvin-Voigt spring [N m-3].
    C : float
        Kelvin-Voigt dashpot at the reference temperature [N s m-3].
    prony : tuple of (float, float)
        Maxwell arms (K_i [N m-3], tau_i [s]) at the reference temperature.
    shift : WLF or Arrhenius or None
        How C and every tau_i move with temperature; None: temperature is not an input.
    """

    name: str
    description: str
    K: float
    C: float
    prony: tuple = ()
    shift: WLF | Arrhenius | None = None
    source: str = field(default="", compare=False)

    def __post_init__(self):
        object.__setattr__(self, "prony", check_prony(self.prony))

    def shift_factor(self, temperature: float) -> float:
        """a_T at ``temperature`` [K] (1 exactly at the reference temperature)."""
        if self.shift is None:
            raise ParameterError(
                f"rubber {self.name!r} has no shift law (wlf or arrhenius): temperature is "
                "not an input for it. Give a WLF (C1, C2, T_ref) to use temperature."
            )
        return shift_factor(self.shift, temperature)

    def at(self, temperature: float) -> "Rubber":
        """The compound at ``temperature`` [K]: C and every tau_i times a_T, no shift law."""
        a = self.shift_factor(temperature)
        if a == 1.0:
            return replace(self, shift=None)
        return replace(self, C=self.C * a, prony=tuple((k, t * a) for k, t in self.prony),
                       shift=None, name=f"{self.name}@{temperature:g}K")

    def kwargs(self, temperature: float | None = None) -> dict:
        """The :func:`rrm_fast.simulate` keywords K, C, prony (shifted to ``temperature``)."""
        r = self if temperature is None else self.at(temperature)
        return {"K": r.K, "C": r.C, "prony": list(r.prony) or None}

    def complex_stiffness(self, omega, temperature: float | None = None):
        """K*(omega) = K' + i K'' [N m-3] of the element (MODEL.md "From a DMA master curve").

        Parameters
        ----------
        omega : float or array_like
            Angular frequency [rad s-1].
        temperature : float, optional
            [K]; default the reference state (C and tau_i as stored).

        Returns
        -------
        complex or numpy.ndarray of complex
            K + i omega C + sum_i K_i i omega tau_i / (1 + i omega tau_i); times a tread
            depth h it is the complex modulus E* [Pa] of the layer.
        """
        r = self if temperature is None else self.at(temperature)
        w = np.asarray(omega, dtype=np.float64)
        out = r.K + 1j * w * r.C
        for k, t in r.prony:
            iwt = 1j * w * t
            out = out + k * iwt / (1.0 + iwt)
        return out

    def describe(self) -> dict:
        """Attributes for a result: the compound's name, description and every number."""
        out = {"rubber": self.name, "rubber_description": self.description,
               "rubber_K": self.K, "rubber_C": self.C,
               "rubber_prony_K": [k for k, _ in self.prony],
               "rubber_prony_tau": [t for _, t in self.prony]}
        if isinstance(self.shift, WLF):
            out.update(rubber_wlf=[self.shift.C1, self.shift.C2, self.shift.T_ref])
        elif isinstance(self.shift, Arrhenius):
            out.update(rubber_arrhenius=[self.shift.E_a, self.shift.T_ref])
        return out

    @classmethod
    def from_table(cls, path, *, name=None, K=None, C=0.0, shift=None, description=""):
        """A compound from a Prony table, in one of two layouts.

        - A CSV table whose header line names a stiffness column ``K_i`` (or ``k``) and a
          relaxation-time column ``tau_i`` (or ``tau``), one arm a row; ``K`` (the
          long-time stiffness) is then an argument. Names are matched ignoring case and
          surrounding spaces; a unit in brackets or parentheses after a name (``K_i [N
          m-3]``, ``tau_i (ms)``, in UDUNITS or pint spelling) is converted to N m-3 and
          s, and one that is not a layer stiffness or a time is refused. Other columns
          are ignored. Fields are separated by the header's separator: comma, semicolon
          or tab.
        - An FE material-card style list without a header, one arm a line ``g_i, tau_i``:
          relative moduli, fractions of the instantaneous stiffness K_0 = K / (1 - sum
          g_i), as in ``*VISCOELASTIC, TIME=PRONY`` cards (``g_i, k_i, tau_i``: the last
          field is tau_i [s]); ``K`` scales it.
        Lines starting with ``*`` or ``#`` are comments. The file is UTF-8 text (a byte
        order mark is allowed).

        Parameters
        ----------
        path : str or os.PathLike
        name : str, optional
            Default the file stem.
        K : float
            Long-time stiffness [N m-3].
        C : float
            Kelvin-Voigt dashpot [N s m-3], default 0.
        shift : WLF or Arrhenius, optional
        description : str, optional

        Raises
        ------
        ParameterError
            An unreadable file, a header without the two columns, a unit that is not a
            stiffness or a time, a field that is not a number or an invalid arm (the file
            and line named), or no K.
        """
        path = Path(path)
        label = str(path)
        try:
            text = path.read_text(encoding="utf-8-sig", errors="strict")
        except (OSError, UnicodeDecodeError) as exc:
            raise ParameterError(f"cannot read the Prony table {label!r}: {exc}; give a "
                                 "UTF-8 text file.") from None
        lines = [(n, ln.strip()) for n, ln in enumerate(text.splitlines(), start=1)
                 if ln.strip() and not ln.lstrip().startswith(("*", "#"))]
        if not lines:
            raise ParameterError(f"the Prony table {label!r} has no arms.")
        if not all(_is_number(p) for p in _card_fields(lines[0][1])):
            arms = _table_arms(label, lines)
            if K is None:
                raise ParameterError(f"{label!r}: give K, the long-time stiffness [N m-3].")
        else:
            if K is None:
                raise ParameterError(
                    f"{label!r} is a relative (g_i, tau_i) card: give K, the long-time "
                    "stiffness [N m-3], to scale it.")
            arms = _card_arms(label, lines, K)
        return cls(name or path.stem, description or f"Prony table {path.name}", float(K),
                   float(C), tuple(arms), shift, source=label)

    @classmethod
    def from_master_curve(cls, *, storage, loss, frequency=None, omega=None, T_ref,
                          thickness, wlf=None, n_terms=None, min_weight=0.0,
                          name="master_curve", description=""):
        """A compound fitted to a DMA master curve with pyvisco (the ``visco`` extra).

        MODEL.md "From a DMA master curve": pyvisco fits a Prony series E_inf + sum E_i
        (i omega tau_i) / (1 + i omega tau_i) to the storage and loss moduli; a tread of
        depth ``thickness`` h maps it to the element as K = E_inf / h, K_i = E_i / h, the
        same tau_i, and C = 0.

        Parameters
        ----------
        storage, loss : array_like
            Storage modulus E' > 0 and loss modulus E'' >= 0 of the master curve [Pa]
            (tensile moduli), one value per frequency.
        frequency : array_like, optional
            Frequencies of the master curve [Hz], at ``T_ref``. Give this or ``omega``.
        omega : array_like, optional
            Angular frequencies [rad s-1] instead of ``frequency``.
        T_ref : float
            Reference temperature of the master curve [K].
        thickness : float
            Tread depth h [m] (the layer the element stands for; e.g. 0.01).
        wlf : (C1, C2) or WLF, optional
            The master curve's WLF constants (C1 [1], C2 [K]) at ``T_ref``: the compound's
            shift law. None: no shift law (temperature is not an input).
        n_terms : int, optional
            Number of Prony terms to start from; default one per decade of the data.
        min_weight : float, optional
            Drop the terms whose weight E_i / E_0 is below this (default 0: keep every
            term of non-zero weight). Each arm costs kernel time and the slowest one sets
            the warm-up (5 tau_i V / dx steps), so a negligible slow term is worth dropping;
            the misfits in the description are those of the terms kept.
        name, description : str, optional
            The description defaults to one naming the fit and its largest misfits.

        Returns
        -------
        Rubber

        Raises
        ------
        MissingDependencyError
            Without pyvisco (``python -m pip install -e ".[visco]"``).
        ParameterError
            For an invalid curve or argument.
        """
        pv = _pyvisco()
        f = _curve_frequency(frequency, omega)
        e_stor = _curve_values("storage", storage, f.size, positive=True)
        e_loss = _curve_values("loss", loss, f.size, positive=False)
        T_ref = _positive("T_ref", T_ref, "K", "e.g. 293.15 for 20 degC")
        h = _positive("thickness", thickness, "m", "the tread depth, e.g. 0.01")
        shift = _master_wlf(wlf, T_ref)
        if n_terms is not None and (isinstance(n_terms, bool)
                                    or not isinstance(n_terms, numbers.Integral)
                                    or not 1 <= n_terms <= 100):
            raise ParameterError(f"n_terms = {n_terms!r}: give a whole number of Prony terms "
                                 "from 1 to 100, or leave it out (one per decade).")
        if (isinstance(min_weight, bool) or not isinstance(min_weight, numbers.Real)
                or not 0.0 <= min_weight < 1.0):
            raise ParameterError(f"min_weight = {min_weight!r}: give a fraction of E_0 "
                                 "from 0 (keep every term) to below 1.")
        order = np.argsort(f)
        f, e_stor, e_loss = f[order], e_stor[order], e_loss[order]
        if np.any(np.diff(f) <= 0.0) or f[-1] < 10.0 * f[0]:
            raise ParameterError(
                "frequency: the master curve needs distinct frequencies spanning at least "
                f"a decade (it has {f.size} points over {f[0]:.3g}-{f[-1]:.3g} Hz).")
        terms, e_0 = _pyvisco_fit(pv, f, e_stor, e_loss, T_ref, n_terms)
        alpha = np.asarray(terms["alpha_i"], dtype=np.float64)
        tau = np.asarray(terms["tau_i"], dtype=np.float64)
        e_inf = e_0 * (1.0 - alpha.sum())
        if not e_inf > 0.0:
            raise ParameterError(
                "the fitted Prony series has no equilibrium modulus (E_inf = 0): the "
                "element needs K = E_inf / h > 0. Give a master curve that reaches the "
                "rubbery plateau at its lowest frequencies.")
        keep = (alpha > 0.0) & (alpha >= min_weight)
        arms = tuple(sorted(((e_0 * a / h, t) for a, t in zip(alpha[keep], tau[keep])),
                            key=lambda arm: arm[1]))
        fitted = cls(name, "", K=e_inf / h, C=0.0, prony=arms, shift=shift)
        e_fit = fitted.complex_stiffness(2.0 * np.pi * f) * h
        miss_stor = float(np.max(np.abs(e_fit.real / e_stor - 1.0)))
        has_loss = e_loss > 0.0
        miss_loss = (float(np.max(np.abs(e_fit.imag[has_loss] / e_loss[has_loss] - 1.0)))
                     if has_loss.any() else 0.0)
        version = getattr(pv, "__version__", "?")
        auto = (f"fitted with pyvisco {version} to a master curve of {f.size} points, "
                f"{f[0]:.3g}-{f[-1]:.3g} Hz at T_ref = {T_ref:g} K, tread depth "
                f"{h:g} m: {len(arms)} Maxwell arms; largest relative misfit of E' "
                f"{miss_stor:.2%}, of E'' {miss_loss:.2%}")
        return replace(fitted, description=description or auto,
                       source=f"pyvisco {version} master-curve fit")


# The columns of a Prony table: symbol, the names it goes by (lower case), SI unit, what it
# is and units that convert to it, for messages.
_TABLE_COLUMNS = (
    ("K_i", ("k_i", "k"), PARAMETERS["K"].unit, "layer stiffness", "MN m-3, N/mm^3"),
    ("tau_i", ("tau_i", "tau"), "s", "time", "ms, us"),
)
# A header field: a name, then optionally a unit in brackets or parentheses.
_HEADER_FIELD = re.compile(r"(?P<name>[^\[(]*?)\s*(?:[\[(]\s*(?P<unit>[^\])]*?)\s*[\])])?")
_SEPARATORS = ",;\t"


def _is_number(text) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _card_fields(line):
    return [p for p in re.split(r"[,;\s]+", line) if p]


def _table_arms(label, lines):
    """The (K_i [N m-3], tau_i [s]) arms of a table with a header, or ParameterError.

    ``lines`` are the (line number, text) pairs of the file without comments and blank
    lines, the header first.
    """
    (n0, header), rows = lines[0], lines[1:]
    separator = max(_SEPARATORS, key=header.count)  # a tie (none there): the comma
    fields = [f.strip() for f in next(csv.reader([header], delimiter=separator))]
    columns = [_table_column(label, n0, fields, *spec) for spec in _TABLE_COLUMNS]
    if not rows:
        raise ParameterError(f"the Prony table {label!r} has a header and no arms: give one "
                             "arm a line after it.")
    need = max(i for i, _ in columns) + 1
    arms = []
    for n, line in rows:
        row = next(csv.reader([line], delimiter=separator))
        if len(row) < need:
            raise ParameterError(
                f"the Prony table {label!r} line {n}: {len(row)} field(s) where the header "
                f"has {len(fields)}: separate the fields with {separator!r}, as the header "
                "does.")
        k, tau = (_table_number(label, n, spec[0], row[i], separator) * mul / div
                  for (i, (mul, div)), spec in zip(columns, _TABLE_COLUMNS))
        arms.append(_checked_arm(label, n, k, tau))
    return arms


def _table_column(label, n, fields, symbol, names, si, what, examples):
    """(index, (multiplier, divisor) to ``si``) of the one header field naming ``symbol``."""
    parsed = [_HEADER_FIELD.fullmatch(f) for f in fields]
    found = [i for i, m in enumerate(parsed) if m and m["name"].lower() in names]
    if len(found) != 1:
        listed = ", ".join(map(repr, fields))
        listed = listed if len(listed) <= 200 else listed[:200] + "..."
        expected = " and ".join(f"{sym} (or {alias[-1]}) [{u}]"
                                for sym, alias, u, *_ in _TABLE_COLUMNS)
        hint = ""
        if len(fields) == 1:
            hint = " Separate the columns with a comma, a semicolon or a tab."
        elif symbol == "K_i" and any(m and m["name"].lower() in ("e_i", "e") for m in parsed):
            hint = (" A modulus E_i [Pa] is not the model's stiffness: give K_i = E_i / h for "
                    "the tread depth h [m] (rrm_fast.rubber.layer_stiffness).")
        elif symbol == "K_i" and any(m and m["name"].lower() in ("g_i", "g") for m in parsed):
            hint = " A relative (g_i, tau_i) card is read without a header line: remove it."
        raise ParameterError(
            f"the Prony table {label!r} line {n}: the header has "
            f"{'no' if not found else 'more than one'} {symbol} column (its columns: "
            f"{listed}); expected the columns {expected}, named in any case with an "
            "optional unit in brackets, e.g. 'K_i [N m-3],tau_i [s]'." + hint)
    i = found[0]
    unit = parsed[i]["unit"]
    if not unit or unit == si:
        return i, (1.0, 1.0)
    try:
        return i, _unit_size(unit, si)
    except ParameterError:
        hint = ""
        if symbol == "K_i" and _converts(unit, "Pa"):
            hint = (f": {unit} is a unit of modulus, and K_i = E_i / h over the tread depth "
                    "h [m] (rrm_fast.rubber.layer_stiffness)")
        raise ParameterError(
            f"the Prony table {label!r} line {n}: column {fields[i]!r}: {unit!r} is not a "
            f"unit of {what} [{si}]{hint}; give {symbol} in {si} or a unit that converts "
            f"to it (e.g. {examples})."
        ) from None


def _unit_size(unit, si):
    """(multiplier, divisor) from ``unit`` (UDUNITS or pint spelling) to ``si``, or
    ParameterError.

    pint's sizes of prefixed units can be an ulp off (N mm-3 is 999999999.9999999 N m-3):
    rounded to 15 digits, and a unit smaller than ``si`` divides by the inverse, so that a
    column of 10 [us] is 1e-5 s exactly, as 1e-5 [s] would be.
    """
    from .params import pint_unit, quantity

    try:  # the registry's units are UDUNITS (N m-3); pint would read N m - 3
        size = quantity(f"1 {pint_unit(unit)}", si, unit, unit)
    except ParameterError:
        size = quantity(f"1 {unit}", si, unit, unit)
    if not (math.isfinite(size) and size > 0.0):
        raise ParameterError(f"{unit!r} has the size {size!r} {si}.")
    if size < 1.0:
        return 1.0, float(f"{1.0 / size:.15g}")
    return float(f"{size:.15g}"), 1.0


def _converts(unit, si):
    try:
        _unit_size(unit, si)
    except ParameterError:
        return False
    return True


def _table_number(label, n, symbol, text, separator):
    try:
        return float(text)
    except ValueError:
        hint = ""
        if separator != "," and _is_number(text.replace(",", ".")):
            hint = ": write the decimal point as '.'"
        raise ParameterError(f"the Prony table {label!r} line {n}: {symbol} = "
                             f"{_excerpt(text.strip())} is not a number{hint}.") from None


def _checked_arm(label, n, k, tau):
    if not (math.isfinite(k) and k > 0.0 and math.isfinite(tau) and tau > 0.0):
        raise ParameterError(
            f"the Prony table {label!r} line {n}: (K_i, tau_i) = ({k!r}, {tau!r}): an arm "
            "needs a finite stiffness K_i > 0 [N m-3] and a finite relaxation time "
            "tau_i > 0 [s].")
    return k, tau


def _card_arms(label, lines, K):
    """The arms of a relative (g_i, tau_i) card scaled by the long-time stiffness ``K``."""
    g = []
    for n, line in lines:
        parts = _card_fields(line)
        if len(parts) < 2:
            raise ParameterError(f"the Prony table {label!r} line {n}: expected 'g_i, tau_i', "
                                 f"found {_excerpt(line)}.")
        gi, ti = (_table_number(label, n, symbol, text, ",")
                  for symbol, text in (("g_i", parts[0]), ("tau_i", parts[-1])))
        if not (math.isfinite(gi) and gi > 0.0 and math.isfinite(ti) and ti > 0.0):
            raise ParameterError(
                f"the Prony table {label!r} line {n}: (g_i, tau_i) = ({gi!r}, {ti!r}): an arm "
                "needs a finite relative modulus g_i > 0 and a finite relaxation time "
                "tau_i > 0 [s].")
        g.append((gi, ti))
    total = sum(gi for gi, _ in g)
    if not total < 1.0:
        hint = (": values above 1 look like stiffnesses K_i [N m-3]; a table of those needs a "
                "header line, e.g. 'K_i [N m-3],tau_i [s]'"
                if any(gi > 1.0 for gi, _ in g) else "")
        raise ParameterError(f"{label!r}: the relative moduli g_i sum to {total!r}; they must "
                             f"sum to less than 1{hint}.")
    # g_i are fractions of the instantaneous stiffness K0 = K / (1 - sum g)
    k0 = K / (1.0 - total)
    return [(gi * k0, ti) for gi, ti in g]


def _pyvisco():
    try:
        import pyvisco
        from pyvisco import master, prony  # noqa: F401  (the modules the fit uses)
    except ImportError:
        raise MissingDependencyError(
            "fitting a master curve needs pyvisco, which is not installed: "
            'python -m pip install -e ".[visco]" in the rrm_fast folder (or pip install '
            'pyvisco). A Prony table '
            "(Rubber.from_table) needs no extra."
        ) from None
    return pyvisco


def _curve_frequency(frequency, omega):
    """The master curve's frequencies [Hz] from ``frequency`` or ``omega``."""
    if (frequency is None) == (omega is None):
        raise ParameterError("give the master curve's frequencies as frequency= [Hz] or "
                             "omega= [rad s-1], one of the two.")
    name, values = ("frequency", frequency) if omega is None else ("omega", omega)
    f = _curve_values(name, values, None, positive=True)
    return f if omega is None else f / (2.0 * np.pi)


def _curve_values(name, values, size, *, positive):
    """A 1-D array of finite floats (> 0 or >= 0) of ``size`` entries, or ParameterError."""
    try:
        arr = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {_excerpt(values)} is not a sequence of numbers.") from None
    bound = "> 0" if positive else ">= 0"
    if arr.ndim != 1 or arr.size < 4:
        raise ParameterError(f"{name}: give a 1-D sequence of at least 4 values (it has "
                             f"shape {arr.shape}).")
    if size is not None and arr.size != size:
        raise ParameterError(f"{name} has {arr.size} values for {size} frequencies: give one "
                             "per frequency.")
    bad = ~np.isfinite(arr) | ((arr <= 0.0) if positive else (arr < 0.0))
    if bad.any():
        i = int(np.argmax(bad))
        raise ParameterError(f"{name}[{i}] = {float(arr[i])!r}: every value must be finite and "
                             f"{bound}.")
    return arr


def _positive(name, value, unit, hint):
    if (isinstance(value, bool) or not isinstance(value, numbers.Real)
            or not math.isfinite(value) or value <= 0.0):
        raise ParameterError(f"{name} = {value!r}: give a finite number > 0 [{unit}] ({hint}).")
    return float(value)


def _master_wlf(wlf, T_ref):
    """The compound's WLF law from a master curve's (C1, C2) at T_ref, or None."""
    if wlf is None:
        return None
    if isinstance(wlf, WLF):
        if wlf.T_ref != T_ref:
            raise ParameterError(f"wlf = {wlf!r} has T_ref = {wlf.T_ref!r} K, the master "
                                 f"curve T_ref = {T_ref!r} K: they must be the same.")
        c1, c2 = wlf.C1, wlf.C2
    else:
        try:
            c1, c2 = (float(v) for v in wlf)
        except (TypeError, ValueError):
            raise ParameterError(f"wlf = {_excerpt(wlf)}: give the master curve's WLF "
                                 "constants (C1 [1], C2 [K]), e.g. wlf=(8.86, 101.6).") from None
    if not (math.isfinite(c1) and math.isfinite(c2) and c2 > 0.0):
        raise ParameterError(f"wlf = {wlf!r}: C1 must be finite and C2 finite and > 0 [K].")
    return WLF(c1, c2, T_ref)


def _pyvisco_fit(pv, f, e_stor, e_loss, T_ref, n_terms):
    """pyvisco's frequency-domain Prony fit: (terms with alpha_i, tau_i; E_0 [Pa])."""
    import pandas as pd

    df = pd.DataFrame({"f": f, "E_stor": e_stor, "E_loss": e_loss})
    df["omega"] = 2.0 * np.pi * df["f"]
    df["t"] = 1.0 / df["f"]
    # what pyvisco.load.user_master attaches (its CSV reader is bypassed: the arrays
    # are in hand, in Pa and Hz); RefT is pyvisco's label in degC, not used by the fit
    df.RefT, df.domain, df.modul = T_ref - 273.15, "freq", "E"
    with contextlib.redirect_stdout(io.StringIO()):  # it prints a convergence line
        df = pv.master.smooth(df, 1)
        discrete = pv.prony.discretize(df, "round", n_terms or 0)
        fit = pv.prony.fit_freq(discrete, df, opt=True)
    return fit["df_terms"], float(fit["E_0"])


# The Kelvin-Voigt rubber of the WS-cone preset (MODEL.md "Reference values").
WS_KV = Rubber(
    name="ws_kv",
    description="the Kelvin-Voigt rubber of the WS-cone preset (K 3e8 N m-3, C 1e4 N s m-3; "
                "MODEL.md 'Reference values from the paper'), no arms, no shift law",
    K=3.0e8, C=1.0e4,
)

# A generic tread compound: an SBR-like rubbery plateau of 3 MPa over a 10 mm tread
# (K = 3e8 N m-3, the WS preset's), a glassy stiffness 100x that, and a relaxation spectrum
# spread log-uniformly between the two (nine arms of equal stiffness, one a decade, tau_i
# from 1e-12 s to 1e-4 s at T_ref); the WLF "universal" constants C1 = 8.86, C2 = 101.6 K
# at T_ref = Tg + 50 K (Williams, Landel and Ferry, J. Am. Chem. Soc. 77 (1955) 3701),
# with Tg = 223 K, typical of an SBR tread. At 20 degC (a_T = 0.035) every arm is faster
# than a WS-cone step and the compound acts as a Kelvin-Voigt pair with C ~ 1.2e4 N s m-3,
# close to the WS preset; colder, its slow arms stiffen and dissipate more. Illustrative,
# not a measured compound: use a measured Prony table (Rubber.from_table) for a real
# tread.
GENERIC_TREAD = Rubber(
    name="generic_tread",
    description="generic SBR-like tread compound: rubbery 3 MPa / glassy 300 MPa over a "
                "10 mm tread (K 3e8 N m-3), nine Maxwell arms of 3.3e9 N m-3, one per "
                "decade 1e-12..1e-4 s at T_ref, WLF universal constants (C1 8.86, C2 "
                "101.6 K) at T_ref = Tg + 50 K = 273.15 K (Williams, Landel, Ferry 1955); "
                "illustrative, not measured",
    K=3.0e8, C=0.0,
    prony=tuple((99.0 * 3.0e8 / 9.0, 10.0 ** -e) for e in range(12, 3, -1)),
    shift=WLF(8.86, 101.6, 273.15),
)

RUBBERS = {r.name: r for r in (WS_KV, GENERIC_TREAD)}
