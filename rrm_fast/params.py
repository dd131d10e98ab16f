"""The model's parameters, declared once, and the tire/rubber presets.

:data:`PARAMETERS` is the registry every layer reads: ``rrm_fast.model.prepare`` checks
values against it, the sweep's config schema builds its sections from it, the result
metadata takes units and long names from it, and the analysis and plots label axes with
it. Adding a parameter means one :class:`Parameter` entry here plus its physics.

A :class:`Preset` is a named set of :func:`rrm_fast.simulate` keyword arguments; its
:meth:`Preset.simulate` rolls it over a profile, with any argument overridden.
"""

from __future__ import annotations

import math
import numbers
import re
from dataclasses import dataclass, replace
from typing import Any

from .errors import ParameterError

__all__ = ["Parameter", "PARAMETERS", "REQUIRED", "check", "excerpt", "pint_unit", "Preset",
           "PRESETS", "WS_CONE", "CAR"]

REQUIRED = "<required>"


@dataclass(frozen=True)
class Parameter:
    """One model parameter.

    Attributes
    ----------
    name : str
        Keyword of :func:`rrm_fast.simulate`, config key and sweep coordinate.
    symbol : str
        The symbol of MODEL.md (and of the paper, where it has one).
    unit : str or None
        SI unit in UDUNITS form (``"N m-3"``, ``"1"``); None for a categorical parameter.
    long_name : str
        Short description, used as the long_name attribute and as plot label.
    section : str
        Home section of the sweep config (``model``, ``tire``, ``rubber``, ``tread``).
    home : str
        The MODEL.md section that defines it.
    bound : str
        ``">0"``, ``">=0"`` or ``""`` (categorical).
    choices : tuple of str
        Allowed values of a categorical parameter (the first is the default).
    default : object
        Value when none is given; :data:`REQUIRED` if it must be given.
    nullable : bool
        Whether None is allowed (it means "computed", e.g. K_static = K).
    example : str
        A typical value, quoted in messages (``"3e8"``).
    max : float or None
        Physical upper bound (inclusive) in the SI unit, or None. Far above any real tire
        or rubber; it keeps step 1 and the kernel away from values that would only
        exhaust memory or time (a 1e300 m radius, a 1e15 N load).
    """

    name: str
    symbol: str
    unit: str | None
    long_name: str
    section: str
    home: str
    bound: str = ">0"
    choices: tuple = ()
    default: Any = REQUIRED
    nullable: bool = False
    example: str = ""
    max: float | None = None

    @property
    def categorical(self) -> bool:
        return self.unit is None


def _p(*args, **kwargs):
    p = Parameter(*args, **kwargs)
    return p.name, p


PARAMETERS: dict[str, Parameter] = dict([
    _p("kinematics", "", None, "tread kinematics (patch or rolling)", "model", "Step 2",
       bound="", choices=("patch", "rolling"), default="patch"),
    _p("geometry", "", None, "tire geometry in the window (deformed or circle)", "model",
       "Step 1", bound="", choices=("deformed", "circle"), default="deformed"),
    _p("mu_loc", "mu_loc", "1", "local friction coefficient", "model", "Step 2 (Eq. 2)",
       bound=">=0", example="1e-3"),
    _p("radius", "R", "m", "tire radius", "tire", "Inputs", example="0.3", max=10.0),
    _p("width", "l", "m", "tire width", "tire", "Inputs", example="0.2", max=10.0),
    _p("load", "W", "N", "normal load", "tire", "Inputs", example="4000", max=1.0e8),
    _p("speed", "V", "m s-1", "rolling speed", "tire", "Inputs", example="22", max=1.0e3),
    _p("K_static", "K_s", "N m-3", "stiffness of the static contact (step 1)", "tire",
       "Step 1", default=None, nullable=True, example="3e8", max=1.0e15),
    _p("contact_length", "L_c", "m", "given apparent contact length", "tire", "Step 1",
       default=None, nullable=True, example="0.12", max=10.0),
    _p("K", "K", "N m-3", "rubber stiffness", "rubber", "Inputs", example="3e8",
       max=1.0e15),
    _p("C", "C", "N s m-3", "rubber viscosity (Kelvin-Voigt dashpot)", "rubber", "Inputs",
       bound=">=0", example="1e4", max=1.0e12),
    _p("groove_pitch", "P", "m", "tread groove pitch", "tread", "Step 2 (tread)",
       default=None, nullable=True, example="4e-3", max=10.0),
    _p("groove_width", "G", "m", "tread groove width", "tread", "Step 2 (tread)",
       bound=">=0", default=0.0, example="1e-3", max=10.0),
    # areal model only (rrm_fast.areal): 0 for a 1-D profile
    _p("G", "G_s", "N m-1", "tread shear stiffness across rows (Pasternak)",
       "rubber", "Areal (3-D) model", bound=">=0", default=0.0, example="1e4"),
    # needs a shift law (wlf or arrhenius); None: the rubber at its reference state
    _p("temperature", "T", "K", "rubber temperature", "rubber",
       "Generalised tread rubber", default=None, nullable=True,
       example='293.15 or "20 degC"', max=1000.0),
])


def pint_unit(unit: str) -> str:
    """The pint spelling of a UDUNITS unit string (``"N s m-3"`` -> ``"N*s*m**-3"``)."""
    if unit == "1":
        return "dimensionless"
    return "*".join(re.sub(r"^([A-Za-z]+)(-?\d+)$", r"\1**\2", part) for part in unit.split())


def excerpt(value, limit: int = 60) -> str:
    """``repr(value)``, shortened to about ``limit`` characters for a message.

    Messages quote the value they reject; a value from a hostile or broken input can be a
    megabyte of text or a list expanded from YAML aliases, so only its start is quoted
    (``reprlib`` also stops descending into nested containers early).
    """
    import reprlib

    r = reprlib.Repr()
    r.maxlevel, r.maxlist, r.maxtuple, r.maxdict, r.maxset = 2, 4, 4, 4, 4
    r.maxstring = r.maxother = r.maxlong = limit
    if isinstance(value, int) and value.bit_length() > 3 * limit:
        return f"<an integer of {int(value.bit_length() * math.log10(2)) + 1} digits>"
    try:
        text = r.repr(value)
    except Exception:  # a repr that raises: name the type only
        text = f"<{type(value).__name__}>"
    return text if len(text) <= 2 * limit else text[:limit] + "..."


_UREG = None


def quantity(text: str, unit: str, where: str, what: str) -> float:
    """``text`` (a number, or a quantity with units read by pint) in ``unit`` (UDUNITS).

    ``what`` names the quantity in messages; errors are ParameterError.
    """
    global _UREG
    try:
        return float(text)
    except ValueError:
        pass
    import pint

    if _UREG is None:
        _UREG = pint.UnitRegistry()
    try:
        q = _offset_quantity(text)
    except Exception as exc:  # pint raises several unrelated types on bad syntax
        raise ParameterError(
            f"{where} = {excerpt(text)} cannot be read as a number with units "
            f"({excerpt(str(exc))}); write e.g. \"3.0e8\" or a quantity like \"15.5 km/h\" "
            f"(SI unit of {what}: {unit})."
        ) from None
    try:
        return float(q.to(pint_unit(unit)).magnitude)
    except pint.DimensionalityError:
        raise ParameterError(
            f"{where} = {excerpt(text)} has the dimension {q.dimensionality} but {what} is in "
            f"{unit} ({_UREG.Unit(pint_unit(unit)).dimensionality}); give a value in "
            f"{unit} or a compatible unit."
        ) from None


# A number and a unit: pint reads "20 degC" as 20 * degC, a product it refuses for an
# offset unit (is it a temperature or a difference?); as (20, "degC") it is 293.15 K.
_NUMBER_UNIT = re.compile(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(\S.*?)\s*")


def _offset_quantity(text: str):
    """pint's Quantity of ``text``, reading a number before an offset unit ("20 degC")."""
    import pint

    try:
        return _UREG.Quantity(text)
    except pint.OffsetUnitCalculusError:
        m = _NUMBER_UNIT.fullmatch(text)
        if m is None:
            raise
        return _UREG.Quantity(float(m.group(1)), m.group(2))


def parse_quantity(name: str, text: str, where: str | None = None) -> float:
    """A number, or a quantity with units (pint), in parameter ``name``'s SI unit."""
    return quantity(text, PARAMETERS[name].unit, where or name, name)


def check(name: str, value, where: str | None = None):
    """Check one value of parameter ``name`` against the registry and normalise it.

    Parameters
    ----------
    name : str
        A key of :data:`PARAMETERS`.
    value : object
        A real number in the parameter's SI unit, a category, or None where nullable.
    where : str, optional
        How the caller's interface names the value, for the message (default ``name``).

    Returns
    -------
    float, str or None

    Raises
    ------
    rrm_fast.errors.ParameterError
        Wrong type, not finite, out of bounds, not a known category, or a None that is
        not allowed; the message names the value, what is allowed and an example.
    """
    p = PARAMETERS[name]
    where = where or name
    if value is None:
        if p.nullable:
            return None
        raise ParameterError(f"{where} = None is not allowed: give a value"
                             + (f" [{p.unit}], e.g. {p.example}." if p.unit else "."))
    if p.categorical:
        if not isinstance(value, str) or value not in p.choices:
            raise ParameterError(
                f"{where} = {excerpt(value)} is not one of {', '.join(map(repr, p.choices))} "
                f"(default {p.choices[0]!r})."
            )
        return value
    bound = {">0": "> 0", ">=0": ">= 0"}[p.bound]
    if isinstance(value, str):  # "3e8", or a quantity with units as in a config: "22 m/s"
        value = parse_quantity(name, value, where)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(
            f"{where} = {excerpt(value)} is not a number: {name} is a finite real {bound} "
            f"[{p.unit}], e.g. {p.example}."
        )
    try:
        number = float(value)
    except OverflowError:  # an integer beyond the float range
        number = math.inf if value > 0 else -math.inf
    if not math.isfinite(number) or number < 0.0 or (number == 0.0 and p.bound == ">0"):
        raise ParameterError(
            f"{where} = {excerpt(value)} is not allowed: {name} must be {bound} and finite "
            f"[{p.unit}], e.g. {p.example}."
        )
    if p.max is not None and number > p.max:
        raise ParameterError(
            f"{where} = {excerpt(value)} is not allowed: {name} must be <= {p.max:g} [{p.unit}], "
            f"the physical limit of this model (e.g. {p.example}); check the unit of the "
            "value."
        )
    return number


@dataclass(frozen=True)
class Preset:
    """A named tire + rubber + model configuration.

    Attributes
    ----------
    name : str
    description : str
    radius, width : float  tire radius and width [m]
    load : float  normal load [N]
    speed : float  rolling speed [m s-1]
    K : float  rubber stiffness [N m-3]
    C : float  rubber viscosity [N s m-3]
    mu_loc : float  local friction coefficient [1]
    contact_length : float or None  apparent contact length [m]; None runs step 1
    """

    name: str
    description: str
    radius: float
    width: float
    load: float
    speed: float
    K: float
    C: float
    mu_loc: float = 1e-3
    contact_length: float | None = None

    def kwargs(self, **overrides) -> dict:
        """The keyword arguments of :func:`rrm_fast.simulate`, with ``overrides`` applied."""
        out = dict(radius=self.radius, width=self.width, load=self.load, speed=self.speed,
                   K=self.K, C=self.C, mu_loc=self.mu_loc, contact_length=self.contact_length)
        out.update(overrides)
        return out

    def simulate(self, z, dx, **overrides):
        """Run :func:`rrm_fast.simulate` on profile ``z`` [m] at spacing ``dx`` [m]."""
        from .model import simulate

        return simulate(z, dx, **self.kwargs(**overrides))

    def with_(self, **changes) -> "Preset":
        """A copy with some fields changed."""
        return replace(self, **changes)


WS_CONE = Preset(
    name="ws_cone",
    description="one rubber cone of the Wehner/Schulze machine (mean radius 29 mm, "
                "392 N over three cones, 500 rpm at a track radius of 82.25 mm)",
    radius=0.029, width=0.060, load=392.0 / 3.0, speed=4.31, K=3.0e8, C=1.0e4, mu_loc=1e-3,
)

CAR = Preset(
    name="car",
    description="a passenger-car tire: R 0.3 m, width 0.2 m, 4 kN at 22 m/s, 0.12 m contact",
    radius=0.3, width=0.2, load=4000.0, speed=22.0, K=3.0e8, C=1.0e4, mu_loc=1e-3,
    contact_length=0.12,
)

PRESETS = {p.name: p for p in (WS_CONE, CAR)}
