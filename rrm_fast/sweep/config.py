"""The sweep configuration: a YAML file, safe-loaded and validated (pydantic v2).

Every model parameter has one home section (``model``, ``tire``, ``rubber``, ``tread``)
where it takes a fixed value; naming it under ``sweep:`` makes it an axis instead, and
``points:`` gives a list of parameter points (a ``point`` dimension). Values are SI
numbers or strings with units (``"15.5 km/h"``), converted with pint and checked against
the parameter's dimension. Unknown keys are errors with a "did you mean" hint; relative
paths are relative to the config file. Every problem becomes a
:class:`rrm_fast.errors.ConfigError` naming the key, the value and the fix.

Hostile or broken input is bounded before it costs anything: the file's size, the YAML
node count *after* alias expansion (a billion-laughs file is refused while it is still a
few kB), its nesting depth, recursive aliases, the grid size (``execution.max_cells``,
``--max-cells``), the profile length in samples and the spacing; messages quote at most
a short excerpt of a value (:func:`rrm_fast.params.excerpt`).
"""

from __future__ import annotations

import csv
import difflib
import math
import os
import re
import typing
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import (BaseModel, ConfigDict, Field, PrivateAttr, ValidationError,
                      ValidationInfo, field_validator, model_validator)

from rrm_fast.errors import ConfigError
from rrm_fast.model import MAX_PROFILE_SAMPLES
from rrm_fast.params import PARAMETERS, REQUIRED, Parameter, check, excerpt, quantity
from rrm_fast.profiles.clean import CleaningOptions
from rrm_fast.profiles.io import READER_OPTIONS

__all__ = ["DEFAULT_MAX_CELLS", "PARAMETERS", "Parameter", "SweepConfig", "load_config",
           "to_si"]

# Bounds of the input, checked before anything is computed (see the module docstring).
DEFAULT_MAX_CELLS = 1_000_000  # kernel calls of one sweep; execution.max_cells, --max-cells
MAX_MU_VALUES = 100  # every cell evaluates all of them in one pass
MAX_CONFIG_BYTES = 16 * 2**20  # larger point lists belong in a CSV file
MAX_YAML_NODES = 1_000_000  # after alias expansion
MAX_YAML_DEPTH = 64
MAX_VALUE_CHARS = 200  # a number with units is a short string
MIN_PROFILE_DX = 1e-7  # [m] resampling or surrogate spacing (0.1 um)
MAX_WORKERS = 1024  # worker processes of a local cluster
MAX_PROBLEMS = 10  # validation problems quoted in one message
MAX_ROWS = 1024  # tread rows of an areal profile (profiles[].rows)


# The config's sections and bounds come from the model's registry (rrm_fast.params).


def to_si(name: str, value: Any, where: str | None = None):
    """Convert one value of parameter ``name`` to SI (float) or check its category.

    Parameters
    ----------
    name : str
        Parameter name (a key of :data:`PARAMETERS`).
    value : float, int, str or None
        An SI number, a string with units (``"15.5 km/h"``), a number in a string
        (``"1e-3"``: YAML reads exponents without a dot as text), or a category.
    where : str, optional
        Where the value sits in the config, for the message (default ``name``).

    Returns
    -------
    float, str or None
        The value in the parameter's SI unit, the category, or None (nullable only).

    Raises
    ------
    ValueError
        Wrong type, wrong dimension, out of bounds or not a known category (pydantic
        turns it into a located validation error).
    """
    p = PARAMETERS[name]
    where = where or name
    if value is None and not p.nullable:
        raise ValueError(f"{where} = null is not allowed: give a value"
                         + (f" [{p.unit}], e.g. {p.example}." if p.unit else "."))
    if value is None or p.categorical:
        return check(name, value, where)
    if isinstance(value, bool) or isinstance(value, (list, tuple, dict)):
        raise ValueError(
            f"{where} = {excerpt(value)} is a {type(value).__name__}, not a number [{p.unit}]"
            + (f"; to vary {name}, name it under sweep: ({name}: [a, b, c])."
               if isinstance(value, (list, tuple)) else ".")
        )
    if isinstance(value, str):
        _short(value, where)  # numbers and quantities with units: the registry reads them
    return check(name, value, where)


def _clip(text, limit=120) -> str:
    """``str(text)``, cut to ``limit`` characters (for exception texts quoted in messages)."""
    text = str(text)
    return text if len(text) <= limit else text[:limit] + "..."


def _short(text, where):
    """Refuse a value string too long to be a number with units (before parsing it)."""
    if len(text) > MAX_VALUE_CHARS:
        raise ValueError(f"{where} = {excerpt(text)} is {len(text)} characters long: a value "
                         f"is a number or a number with units (at most {MAX_VALUE_CHARS} "
                         "characters), e.g. \"15.5 km/h\".")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_default=True)


class _Section(_Strict):
    """A home section: each field is a parameter of :data:`PARAMETERS`."""

    @field_validator("*", mode="before")
    @classmethod
    def _convert(cls, value, info: ValidationInfo):
        if info.field_name not in PARAMETERS:  # rubber's preset, prony, shift law
            return value
        section = cls.__name__[: -len("Section")].lower()
        if value is None and PARAMETERS[info.field_name].default is REQUIRED:
            return None  # reported by SweepConfig._check_complete unless swept
        return to_si(info.field_name, value, f"{section}.{info.field_name}")


def _section(name: str, base=_Section):
    fields = {k: (Any, Field(default=None if p.default is REQUIRED else p.default))
              for k, p in PARAMETERS.items() if p.section == name}
    from pydantic import create_model

    return create_model(name.capitalize() + "Section", __base__=base, **fields)


# --- the rubber model: preset, Prony arms and shift law (MODEL.md "Generalised tread
# rubber"); the parameters K, C and temperature come from the registry as elsewhere.

MAX_PRONY_TERMS = 100  # Maxwell arms of one rubber (a fitted master curve has 10-30)
MAX_PRONY_FILE_BYTES = 2**20  # a Prony table is a few lines


def _law_value(value, law: str, name: str) -> float:
    """One constant of a shift law, in SI: C1 [1], C2 [K] > 0, E_a [J mol-1], T_ref [K]."""
    where = f"rubber.{law}.{name}"
    if name == "T_ref":  # an absolute temperature: "0 degC" works too
        return to_si("temperature", value, where)
    unit = {"C1": "1", "C2": "K", "E_a": "J mol-1"}[name]
    if isinstance(value, str):
        _short(value, where)
        value = quantity(value, unit, where, name)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{where} = {excerpt(value)} is not a number [{unit}].")
    value = float(value)
    if not math.isfinite(value) or (name == "C2" and value <= 0.0):
        raise ValueError(f"{where} = {excerpt(value)}: give a finite number"
                         + (" > 0" if name == "C2" else "") + f" [{unit}].")
    return value


def _law_fields(value, law: str, names: tuple):
    """A shift law given as a list ([C1, C2, T_ref]) as the mapping it stands for."""
    if isinstance(value, (list, tuple)):
        if len(value) != len(names):
            raise ValueError(f"rubber.{law} = {excerpt(value)}: give {{{', '.join(names)}}} "
                             f"(or a list of {len(names)} values in that order).")
        return dict(zip(names, value))
    return value


class WLFLaw(_Strict):
    """``rubber.wlf``: log10 a_T = -C1 (T - T_ref) / (C2 + T - T_ref)."""

    C1: Any
    C2: Any
    T_ref: Any

    @field_validator("C1", "C2", "T_ref", mode="before")
    @classmethod
    def _value(cls, value, info: ValidationInfo):
        return _law_value(value, "wlf", info.field_name)


class ArrheniusLaw(_Strict):
    """``rubber.arrhenius``: ln a_T = (E_a / R) (1/T - 1/T_ref)."""

    E_a: Any
    T_ref: Any

    @field_validator("E_a", "T_ref", mode="before")
    @classmethod
    def _value(cls, value, info: ValidationInfo):
        return _law_value(value, "arrhenius", info.field_name)


class SelfHeatingSpec(_Strict):
    """``rubber.self_heating``: the lumped heat balance P(T) = h_c (T - T_a) of MODEL.md
    "Self-heating" (:mod:`rrm_fast.heating`), solved in every cell; absent: off.

    ``h_c`` [W K-1] > 0 and finite (a number or a string with units, ``"2 W/K"``);
    ``tol`` [K] > 0; ``max_iter`` simulations, 1 to :data:`rrm_fast.heating.MAX_ITER`.
    """

    h_c: Any
    tol: Any = 0.01
    max_iter: Any = 20

    @field_validator("h_c", "tol", mode="before")
    @classmethod
    def _positive(cls, value, info: ValidationInfo):
        where = f"rubber.self_heating.{info.field_name}"
        unit, example = (("W K-1", '2.0 or "2 W/K"') if info.field_name == "h_c"
                         else ("K", "0.01"))
        if isinstance(value, str):
            _short(value, where)
            value = quantity(value, unit, where, info.field_name)
        number = math.nan
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            number = float(value) if abs(value) < 1e300 else math.inf  # a huge int too
        if not math.isfinite(number) or number <= 0.0:
            raise ValueError(
                f"{where} = {excerpt(value)}: give a finite number > 0 [{unit}], e.g. {example}"
                + (" (the heat the tread gives off per kelvin above ambient; for an "
                   "isothermal tread leave rubber.self_heating out)." if info.field_name
                   == "h_c" else "."))
        return number

    @field_validator("max_iter", mode="before")
    @classmethod
    def _max_iter(cls, value):
        from rrm_fast.heating import MAX_ITER

        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= MAX_ITER:
            raise ValueError(f"rubber.self_heating.max_iter = {excerpt(value)}: give a whole "
                             f"number of simulations from 1 to {MAX_ITER} (default 20).")
        return value

    def spec(self):
        """The :class:`rrm_fast.heating.SelfHeating` of these keys."""
        from rrm_fast.heating import check_self_heating

        return check_self_heating(self.model_dump())


def _arm_value(value, unit: str, where: str) -> float:
    if isinstance(value, str):
        _short(value, where)
        value = quantity(value, unit, where, "K_i" if unit != "s" else "tau_i")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{where} = {excerpt(value)} is not a number [{unit}].")
    return float(value)


class _RubberSection(_Section):
    """``rubber:``: K, C, temperature (registry parameters) and the rubber model.

    ``preset`` names a compound of :data:`rrm_fast.RUBBERS` that fills K, C, the arms and
    the shift law where the section does not give them; ``prony`` (inline [K_i, tau_i]
    pairs) or ``prony_file`` (a Prony table, :meth:`rrm_fast.Rubber.from_table`) give the
    Maxwell arms; ``wlf`` or ``arrhenius`` the shift law that ``temperature`` needs;
    ``self_heating`` (:class:`SelfHeatingSpec`) makes ``temperature`` the ambient one and
    solves each cell's steady tread temperature.
    """

    preset: str | None = None
    prony: list | None = None
    prony_file: str | None = None
    wlf: WLFLaw | None = None
    arrhenius: ArrheniusLaw | None = None
    self_heating: SelfHeatingSpec | None = None

    @field_validator("preset", mode="before")
    @classmethod
    def _preset(cls, value):
        from rrm_fast.rubber import RUBBERS

        if value is not None and (not isinstance(value, str) or value not in RUBBERS):
            raise ValueError(f"rubber.preset: {_unknown(value, RUBBERS, 'rubber preset')}")
        return value

    @field_validator("prony", mode="before")
    @classmethod
    def _prony(cls, value):
        from rrm_fast.rubber import check_prony

        if value is None:
            return None
        example = "e.g. [[1.0e8, 1.0e-3], [5.0e7, 1.0e-2]] (K_i [N m-3], tau_i [s])"
        if not isinstance(value, (list, tuple)):
            raise ValueError(f"rubber.prony = {excerpt(value)}: give a list of [K_i, tau_i] "
                             f"pairs, {example}.")
        if len(value) > MAX_PRONY_TERMS:
            raise ValueError(f"rubber.prony has {len(value)} arms, more than "
                             f"{MAX_PRONY_TERMS}: a fitted master curve needs 10-30.")
        arms = []
        for i, row in enumerate(value):
            where = f"rubber.prony[{i}]"
            if not isinstance(row, (list, tuple)) or len(row) != 2:
                raise ValueError(f"{where} = {excerpt(row)} is not a pair [K_i, tau_i]: "
                                 f"give the arms as {example}.")
            arms.append((_arm_value(row[0], PARAMETERS["K"].unit, f"{where}[0]"),
                         _arm_value(row[1], "s", f"{where}[1]")))
        return [list(arm) for arm in check_prony(arms, "rubber.prony")]

    @field_validator("prony_file", mode="before")
    @classmethod
    def _prony_file(cls, value):
        if value is not None and (not isinstance(value, str) or not value.strip()):
            raise ValueError(f"rubber.prony_file = {excerpt(value)}: give the path of a Prony "
                             "table (CSV), relative to the config file.")
        return value

    @field_validator("wlf", mode="before")
    @classmethod
    def _wlf(cls, value):
        return _law_fields(value, "wlf", ("C1", "C2", "T_ref"))

    @field_validator("arrhenius", mode="before")
    @classmethod
    def _arrhenius(cls, value):
        return _law_fields(value, "arrhenius", ("E_a", "T_ref"))

    @model_validator(mode="after")
    def _model(self):
        from rrm_fast.rubber import RUBBERS

        if self.prony is not None and self.prony_file is not None:
            raise ValueError("rubber: give the Maxwell arms once, as prony: (a list) or "
                             "prony_file: (a table), not both.")
        if self.wlf is not None and self.arrhenius is not None:
            raise ValueError("rubber: give one shift law, wlf: {C1, C2, T_ref} or "
                             "arrhenius: {E_a, T_ref}, not both.")
        if self.preset is not None:  # the preset fills what the section leaves out
            preset = RUBBERS[self.preset]
            if self.K is None:
                self.K = preset.K
            if self.C is None:
                self.C = preset.C
        return self

    def shift_law(self):
        """The shift law (rrm_fast.WLF or Arrhenius): the section's, else the preset's."""
        from rrm_fast.rubber import RUBBERS, WLF, Arrhenius

        if self.wlf is not None:
            return WLF(self.wlf.C1, self.wlf.C2, self.wlf.T_ref)
        if self.arrhenius is not None:
            return Arrhenius(self.arrhenius.E_a, self.arrhenius.T_ref)
        return RUBBERS[self.preset].shift if self.preset is not None else None

    @property
    def has_model(self) -> bool:
        """Whether the section gives more than the Kelvin-Voigt pair (K, C) (``prony: []``
        does not)."""
        return bool(self.prony) or any(getattr(self, k) is not None for k in
                                       RUBBER_MODEL_KEYS if k != "prony")


RUBBER_MODEL_KEYS = ("preset", "prony", "prony_file", "wlf", "arrhenius")

class _ModelSection(_Section):
    """``model:``: kinematics, geometry, mu_loc (registry parameters) and ``audit``.

    ``audit: false`` runs the Kelvin-Voigt kernels without the energy audit (MODEL.md
    "Energy audit"): faster, and the result has no ``crr_dissipation``; every other
    value keeps its bits. Cells with Maxwell arms, areal cells and self-heating always
    audit (the last needs the dissipated power).
    """

    audit: bool = True

    @field_validator("audit", mode="before")
    @classmethod
    def _audit(cls, value):
        if not isinstance(value, bool):
            raise ValueError(f"model.audit = {excerpt(value)}: give true (the default: "
                             "crr_dissipation, the energy audit of Eq. 4) or false (faster, "
                             "without crr_dissipation).")
        return value


ModelSection = _section("model", _ModelSection)
TireSection = _section("tire")
RubberSection = _section("rubber", _RubberSection)
TreadSection = _section("tread")

# Keys of a profile entry that are passed to rrm_fast.profiles.load_profile: the reader's
# and every cleaning option (dx, shared with surrogates, is a field of its own).
CLEANING_OPTIONS = tuple(k for k in CleaningOptions.fields() if k != "dx")
CLEANING_KEYS = READER_OPTIONS + CLEANING_OPTIONS


# The sources of a profile entry: 1-D lines, and areal surfaces (rrm_fast.profiles.areal).
LINE_SOURCES = ("surrogate", "file", "files")
AREAL_SOURCES = ("surface", "lines", "generate")
# Keys of areal entries only: the strip under the tire, and the grid of a surface or stack.
STRIP_KEYS = ("rows", "y_range")
# The generators of ``generate: {kind: ...}`` (functions of rrm_fast.profiles.areal).
GENERATORS = {"surrogate": "surrogate_areal", "synthetic": "synthetic_areal",
              "tined": "tined_surface", "chip_seal": "chip_seal_surface"}
_GENERATED_LENGTHS = ("length", "breadth", "dx", "dy", "mpd", "depth", "groove_width",
                      "spacing", "roughness", "chip_size")


def _metres(value, where):
    """A length [m] from a number or a string with units (``"1 mm"``)."""
    if isinstance(value, str):
        _short(value, where)
        try:
            return float(value)
        except ValueError:
            return quantity(value, "m", where, where.rsplit(".", 1)[-1])
    return value


class _ProfileEntry(_Strict):
    """One entry of ``profiles:``: a 1-D line or an areal surface.

    Lines: a surrogate (``length``, ``dx`` [m], ``seed``), a file or a set of files (a
    glob), with ``dx`` (resampling spacing [m]) and the cleaning options of
    ``load_profile`` (:class:`rrm_fast.profiles.CleaningOptions` checks them). Areal
    surfaces (rrm_fast.profiles.areal): a ``surface`` file (``load_areal``), a stack of
    parallel ``lines`` (``stack_lines``, ``dy`` apart) or a ``generate``d surface, cut to
    the strip under the tire by ``y_range`` and resampled to ``rows`` tread rows. Every
    entry may set ``spacing``, the ISO 13473-1 interval of its texture measures [m].
    """

    name: str | None = None
    set: str | None = None
    surrogate: str | None = None
    file: str | None = None
    files: str | None = None
    surface: str | None = None
    lines: str | None = None
    generate: dict | None = None
    length: float | None = Field(default=None, gt=0)
    dx: float | None = Field(default=None, gt=0)
    dy: float | None = Field(default=None, gt=0)
    seed: int | None = None
    travel: Literal["x", "y"] | None = None
    rows: int | None = Field(default=None, ge=1, le=MAX_ROWS)
    y_range: tuple[float, float] | None = None
    spacing: float | None = Field(default=None, gt=0)

    @field_validator("length", "dx", "dy", "spacing", mode="before")
    @classmethod
    def _length(cls, value, info: ValidationInfo):
        return _metres(value, info.field_name)

    @field_validator("y_range", mode="before")
    @classmethod
    def _y_range(cls, value):
        if value is None:
            return None
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise ValueError(f"y_range = {excerpt(value)}: give [y0, y1], the strip across "
                             "the surface under the tire [m], e.g. [0.0, 0.06].")
        y0, y1 = (_metres(v, "y_range") for v in value)
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                   and math.isfinite(v) for v in (y0, y1)) or not y1 > y0:
            raise ValueError(f"y_range = {excerpt(value)}: give two finite positions [m] "
                             "with y0 < y1.")
        return float(y0), float(y1)

    @field_validator("spacing")
    @classmethod
    def _spacing(cls, value):
        if value is not None and not math.isfinite(value):
            raise ValueError(f"spacing = {value!r}: give a finite interval [m] (ISO 13473-1: "
                             "0.0005 or 0.001, or \"0.5 mm\"), or leave it out to choose it "
                             "from the data.")
        return value

    @model_validator(mode="after")
    def _kind(self):
        kinds = [k for k in LINE_SOURCES + AREAL_SOURCES if getattr(self, k) is not None]
        if len(kinds) != 1:
            raise ValueError(
                "a profile entry needs exactly one of 'surrogate' (a name such as E1), "
                "'file' (a path), 'files' (a glob, with 'set'), or for an areal surface "
                "'surface' (a path), 'lines' (a glob of parallel lines) or 'generate' (a "
                "generated surface)"
                + (f"; it has {', '.join(kinds)}." if kinds else ".")
            )
        kind = kinds[0]
        self._bounded(kind)
        if kind in AREAL_SOURCES:
            return self._areal(kind)
        extra = [k for k in STRIP_KEYS + ("dy", "travel") if getattr(self, k) is not None]
        if extra:
            raise ValueError(f"{', '.join(extra)} {'applies' if len(extra) == 1 else 'apply'} "
                             "to areal profiles (surface, lines, generate), not to a 1-D "
                             f"{kind}; drop {'it' if len(extra) == 1 else 'them'}.")
        if kind == "files" and self.set is None:
            raise ValueError("a profile set with 'files' needs a 'set' name "
                             "(the coordinate profile_set).")
        if kind == "files" and self.name is not None:
            raise ValueError("a profile set names its profiles after the file stems: drop "
                             "'name' (use 'set' for the set's name).")
        if kind == "surrogate":
            extra = [k for k in CLEANING_KEYS if getattr(self, k) is not None]
            if extra:
                raise ValueError(f"{', '.join(extra)} {'applies' if len(extra) == 1 else 'apply'} "
                                 "to profile files, not to a surrogate; drop "
                                 f"{'it' if len(extra) == 1 else 'them'}.")
        elif self.length is not None or self.seed is not None:
            raise ValueError("'length' and 'seed' apply to surrogates only; use x_range to "
                             "shorten a file profile.")
        else:
            self.options()  # a ProfileError (a ValueError) names the option and the fix
        return self

    def _areal(self, kind):
        """The checks of an areal entry (``kind``: surface, lines or generate)."""
        if self.length is not None or self.seed is not None:
            raise ValueError(f"'length' and 'seed' apply to 1-D surrogates; a {kind} entry "
                             + ("gives them inside 'generate'." if kind == "generate" else
                                "takes its extent from the data (x_range shortens it)."))
        if kind == "lines":
            if self.dy is None:
                raise ValueError("a 'lines' entry needs 'dy', the distance between "
                                 "neighbouring lines across the travel direction [m].")
            if self.name is None:
                raise ValueError("a 'lines' entry needs a 'name' (the stack is one profile).")
        if kind != "surface" and self.travel is not None:
            raise ValueError("'travel' (the file axis of travel) applies to a 'surface' file.")
        if kind == "surface":
            extra = [k for k in READER_OPTIONS if k not in ("fmt", "units")
                     and getattr(self, k) is not None]
            if extra:
                raise ValueError(f"{', '.join(extra)} {'applies' if len(extra) == 1 else 'apply'}"
                                 " to 1-D profile files; a surface takes 'units' (of a .npy "
                                 "grid) and 'fmt' (npy, netcdf or surfacetopography).")
            if self.fmt is not None and self.fmt not in ("npy", "netcdf", "surfacetopography"):
                raise ValueError(f"fmt = {excerpt(self.fmt)}: a surface is read as npy, netcdf "
                                 "or surfacetopography (default: from the file suffix).")
        if kind == "generate":
            extra = [k for k in CLEANING_KEYS + ("dx", "dy") if getattr(self, k) is not None]
            if extra:
                raise ValueError(f"{', '.join(extra)} {'applies' if len(extra) == 1 else 'apply'}"
                                 " to measured surfaces; a generated one takes its grid (dx, "
                                 "dy) inside 'generate'.")
            func, spec = self.generator()
            self.generate = {"kind": self.generate["kind"], **spec}  # lengths in SI
        else:
            self.options()
        return self

    def generator(self):
        """``(function, keyword arguments)`` of a ``generate`` entry, both checked."""
        import inspect

        from rrm_fast.profiles import areal

        spec = dict(self.generate)
        kind = spec.pop("kind", None)
        if kind not in GENERATORS:
            raise ValueError(f"generate.kind = {excerpt(kind)}: "
                             + (_unknown(kind, GENERATORS, "kind") if kind is not None else
                                f"give one of {', '.join(GENERATORS)}."))
        func = getattr(areal, GENERATORS[kind])
        params = inspect.signature(func).parameters
        for key in spec:
            if key not in params:
                raise ValueError(f"generate.{key}: {_unknown(key, params)[:-1]} (the "
                                 f"keywords of rrm_fast.profiles.{func.__name__}).")
        missing = [k for k, p in params.items() if p.default is inspect.Parameter.empty
                   and k not in spec]
        if missing:
            raise ValueError(f"generate: a {kind} surface needs {', '.join(missing)} "
                             f"(rrm_fast.profiles.{func.__name__}).")
        for key in _GENERATED_LENGTHS:
            if key in spec:
                spec[key] = _metres(spec[key], f"generate.{key}")
                if isinstance(spec[key], bool) or not isinstance(spec[key], (int, float)):
                    raise ValueError(f"generate.{key} = {excerpt(spec[key])} is not a length "
                                     "[m].")
        grid = {k: spec.get(k, params[k].default) for k in ("length", "breadth", "dx", "dy")}
        try:
            n = (grid["length"] / grid["dx"]) * max(grid["breadth"] / grid["dy"], 1.0)
        except (TypeError, ZeroDivisionError):
            n = math.nan
        if not n <= MAX_PROFILE_SAMPLES:  # also NaN and inf
            raise ValueError(
                f"generate: {excerpt(grid)} makes {n:.3g} heights, more than the limit of "
                f"{MAX_PROFILE_SAMPLES}: shorten the surface or coarsen dx and dy.")
        return func, spec

    def _bounded(self, kind):
        """A spacing and (surrogates) a length that give a profile of bounded size."""
        for label in ("dx", "dy"):
            value = getattr(self, label)
            if value is not None and not (math.isfinite(value) and value >= MIN_PROFILE_DX):
                raise ValueError(
                    f"{label} = {value!r} m is not allowed: a profile spacing must be finite "
                    f"and >= {MIN_PROFILE_DX:g} m (0.1 um; road profiles are sampled at 10 um "
                    "and up)."
                )
        if kind != "surrogate":
            return
        defaults = _surrogate_defaults()
        length = self.length if self.length is not None else defaults["length"]
        dx = self.dx if self.dx is not None else defaults["dx"]
        if not length / dx <= MAX_PROFILE_SAMPLES:  # also inf
            raise ValueError(
                f"length = {length!r} m at dx = {dx!r} m is {length / dx:.3g} samples, more "
                f"than the limit of {MAX_PROFILE_SAMPLES}: shorten the profile or coarsen dx."
            )

    @property
    def kind(self) -> str:
        return next(k for k in LINE_SOURCES + AREAL_SOURCES if getattr(self, k) is not None)

    @property
    def areal(self) -> bool:
        """Whether the entry is an areal surface (its profile has rows across the tread)."""
        return self.kind in AREAL_SOURCES

    def cleaning(self) -> dict:
        """The load_profile keyword arguments this entry sets."""
        out = {k: getattr(self, k) for k in CLEANING_KEYS if getattr(self, k) is not None}
        if self.dx is not None:
            out["dx"] = self.dx
        return out

    def options(self) -> CleaningOptions:
        """The cleaning options of this entry (defaults where it sets none)."""
        given = self.cleaning()
        return CleaningOptions.from_mapping({k: v for k, v in given.items()
                                             if k in CleaningOptions.fields()})


def _surrogate_defaults() -> dict:
    """The length and dx a surrogate entry gets when it does not set them."""
    import inspect

    from rrm_fast.profiles import surrogate

    return {k: p.default for k, p in inspect.signature(surrogate).parameters.items()
            if k in ("length", "dx")}


def _profile_entry():
    from pydantic import create_model

    return create_model("ProfileEntry", __base__=_ProfileEntry,
                        **{k: (Any, None) for k in CLEANING_KEYS})


ProfileEntry = _profile_entry()


class Range(_Strict):
    """An axis given as a range: ``num`` values from ``start`` to ``stop`` (included)."""

    start: Any
    stop: Any
    num: int = Field(ge=1)
    spacing: Literal["linear", "log"] = "linear"


class Execution(_Strict):
    """Where and how the sweep runs (not part of the result's identity)."""

    scheduler: str = "local"
    workers: int | None = Field(default=None, ge=1, le=MAX_WORKERS)
    dashboard: bool = False
    connect_timeout: float = Field(default=10.0, gt=0, le=3600, allow_inf_nan=False)
    task_seconds: float = Field(default=1.0, gt=0, allow_inf_nan=False)
    max_cells: int = Field(default=DEFAULT_MAX_CELLS, ge=1)
    # a local run whose estimated compute is below this [s] runs in threads of this process
    # (the kernels release the GIL): no cluster to start; 0 always starts the cluster.
    # 60: starting and warming a local cluster costs 1.5-2 s (NOTES.md), a few % of a
    # minute's run, while threads stop a Ctrl-C within one task (task_seconds)
    in_process_seconds: float = Field(default=60.0, ge=0, allow_inf_nan=False)
    # slurm | pbs | sge | lsf (rrm_fast.sweep.hpc): the dask-jobqueue cluster's keyword
    # arguments, and how long to wait for the first worker (the jobs may queue) [s]
    jobqueue: dict[str, Any] = Field(default_factory=dict)
    start_timeout: float = Field(default=600.0, gt=0, allow_inf_nan=False)

    @field_validator("scheduler")
    @classmethod
    def _scheduler(cls, value):
        from .hpc import JOBQUEUE

        if value in ("local", "synchronous", *JOBQUEUE) or ("://" in value
                                                            and len(value) < 256):
            return value
        raise ValueError(f"scheduler = {excerpt(value)} is not 'local', 'synchronous', "
                         f"{', '.join(map(repr, JOBQUEUE))} or an address like "
                         "'tcp://HOST:PORT'.")

    @field_validator("jobqueue", mode="before")
    @classmethod
    def _jobqueue_none(cls, value):
        return {} if value is None else value

    @model_validator(mode="after")
    def _jobqueue_keys(self):
        from .hpc import check_options

        check_options(self.scheduler, self.jobqueue)  # ValueError naming the key
        return self


class SweepConfig(_Strict):
    """The validated sweep configuration (see the README, "Configuration reference")."""

    output: str = "grid.nc"
    store_profiles: bool = True
    preset: str | None = None  # a name of rrm_fast.PRESETS: fills tire/rubber/model keys
    model: ModelSection = Field(default_factory=ModelSection)
    tire: TireSection = Field(default_factory=TireSection)
    rubber: RubberSection = Field(default_factory=RubberSection)
    tread: TreadSection = Field(default_factory=TreadSection)
    profiles: list[ProfileEntry] = Field(min_length=1)
    sweep: dict[str, Any] = Field(default_factory=dict)
    points: list[dict[str, Any]] | str | None = None
    execution: Execution = Field(default_factory=Execution)

    _base: Path = PrivateAttr(default_factory=Path.cwd)
    _source: str = PrivateAttr(default="<dict>")
    _axes: dict = PrivateAttr(default_factory=dict)
    _points: dict | None = PrivateAttr(default=None)
    _max_cells: int = PrivateAttr(default=DEFAULT_MAX_CELLS)
    _arms: tuple | None = PrivateAttr(default=None)

    @field_validator("sweep", mode="before")
    @classmethod
    def _sweep_none(cls, value):
        return {} if value is None else value

    @model_validator(mode="before")
    @classmethod
    def _preset(cls, data):
        """Fill the keys a ``preset:`` holds and the config does not give (explicit wins)."""
        if not isinstance(data, dict) or data.get("preset") is None:
            return data
        from rrm_fast.params import PRESETS

        name = data["preset"]
        if not isinstance(name, str) or name not in PRESETS:
            raise ValueError(f"preset: {_unknown(name, PRESETS, 'preset')}")
        data = dict(data)
        varied = set(data.get("sweep") or {}) if isinstance(data.get("sweep"), dict) else set()
        points = data.get("points")
        if isinstance(points, list) and points and isinstance(points[0], dict):
            varied |= set(points[0])
        for key, value in PRESETS[name].kwargs().items():
            section = PARAMETERS[key].section
            given = data.get(section)
            if value is None or key in varied or not isinstance(given, (dict, type(None))):
                continue  # a section that is not a mapping is reported by its validation
            if section == "rubber" and (given or {}).get("preset") is not None:
                continue  # a rubber compound (rubber.preset) gives K and C itself
            if key not in (given or {}):
                data[section] = {**(given or {}), key: value}
        return data

    @model_validator(mode="after")
    def _axes_and_points(self, info: ValidationInfo):
        # --max-cells (the validation context) overrides execution.max_cells
        limit = (info.context or {}).get("max_cells") or self.execution.max_cells
        self._max_cells = self.execution.max_cells = int(limit)
        axes = {}
        for name, spec in self.sweep.items():
            if name not in PARAMETERS:
                raise ValueError(f"sweep.{name}: {_unknown(name, PARAMETERS, 'parameter')}")
            axes[name] = _axis_values(name, spec, self._max_cells)
        self._axes = axes
        if self.points is not None and not isinstance(self.points, str):
            self._points = _point_columns(self.points, "points", set(axes))
            self._check_complete()
            self._check_shear()
        elif self.points is None:
            self._check_complete()
            self._check_shear()
        self.check_size()
        return self

    def _check_shear(self):
        """G > 0 couples the rows of an areal surface: refused over 1-D profiles."""
        lines = [f"profiles[{i}]" for i, e in enumerate(self.profiles) if not e.areal]
        if not lines:
            return
        table = self._points or {}
        sources = [(f"sweep.G has {v!r}", v) for v in self._axes.get("G", ())]
        sources += [(f"points has G = {v!r}", v) for v in table.get("G", ())]
        if "G" not in self._axes and "G" not in table:
            sources.append((f"rubber.G = {self.rubber.G!r}", self.rubber.G))
        coupled = [text for text, v in sources if v]
        if coupled:
            raise ValueError(
                f"{coupled[0]} N m-1, a shear layer coupling the rows of an areal surface, "
                f"but {', '.join(lines[:5])}{' ...' if len(lines) > 5 else ''} "
                f"{'is a 1-D line' if len(lines) == 1 else 'are 1-D lines'} (surrogate, file, "
                "files): keep G = 0 for lines, or sweep G over areal profiles only (surface, "
                "lines or generate entries) in a config of their own."
            )

    def check_size(self, n_profiles: int = 1) -> int:
        """The number of cells over ``n_profiles``; ValueError beyond the cell limit.

        Every profile multiplies the cells; mu_loc does not (the kernel evaluates all of
        its values in one pass), but its length is bounded too.
        """
        mu = self._axes.get("mu_loc")
        if mu is not None and len(mu) > MAX_MU_VALUES:
            raise ValueError(f"sweep.mu_loc has {len(mu)} values, more than {MAX_MU_VALUES}: "
                             "every cell evaluates all of them in one pass; split the sweep.")
        sizes = {k: len(v) for k, v in self._axes.items() if k != "mu_loc"}
        if self._points:
            sizes["point"] = len(next(iter(self._points.values())))
        n = n_profiles * math.prod(sizes.values())
        if n > self._max_cells:
            shape = " x ".join([f"profile {n_profiles}"] * (n_profiles > 1)
                               + [f"{k} {v}" for k, v in sizes.items()])
            raise ValueError(
                f"the grid has {n:,} cells ({shape}), more than the limit of "
                f"{self._max_cells:,} (execution.max_cells): shrink an axis, or raise the "
                "limit with --max-cells N (or execution.max_cells) if you mean it; "
                "--dry-run estimates the run time."
            )
        return n

    def _check_complete(self):
        """Every required parameter has a home value, an axis or a points column."""
        for name, p in PARAMETERS.items():
            home = getattr(getattr(self, p.section), name)
            if p.default is REQUIRED and home is None and name not in self._axes and not (
                    self._points and name in self._points):
                raise ValueError(
                    f"{p.section}.{name} is missing: give it a value in {p.section}: "
                    f"({name}: ... [{p.unit}]) or vary it under sweep:."
                )
        self._check_temperature()
        self._check_self_heating()

    def _check_temperature(self):
        """A temperature needs a shift law, and every value one where the law holds."""
        from rrm_fast.errors import ParameterError
        from rrm_fast.rubber import shift_factor

        values = {}  # value -> where it is first given
        if "temperature" in self._axes:
            for i, v in enumerate(self._axes["temperature"]):
                values.setdefault(v, f"sweep.temperature[{i}]")
        elif self._points and "temperature" in self._points:
            for i, v in enumerate(self._points["temperature"]):
                values.setdefault(v, f"points[{i}].temperature")
        elif self.rubber.temperature is not None:
            values[self.rubber.temperature] = "rubber.temperature"
        if not values:
            return
        law = self.rubber.shift_law()
        if law is None:
            raise ValueError(
                f"{next(iter(values.values()))}: a temperature needs a shift law (it moves C "
                "and every tau_i by a_T): give rubber.wlf: {C1, C2, T_ref} or "
                "rubber.arrhenius: {E_a, T_ref}, or a rubber.preset that has one "
                "(generic_tread); or leave temperature out.")
        for value, where in values.items():
            try:
                shift_factor(law, value)
            except ParameterError as exc:
                raise ValueError(f"{where}: {exc}") from None

    def _check_self_heating(self):
        """``rubber.self_heating`` needs a shift law, an ambient temperature, one mu_loc
        value per cell and 1-D profiles (MODEL.md "Self-heating")."""
        if self.rubber.self_heating is None:
            return
        where = "rubber.self_heating"
        if self.rubber.shift_law() is None:
            raise ValueError(
                f"{where} needs a shift law (the tread temperature moves the rubber only "
                "through a_T): give rubber.wlf: {C1, C2, T_ref} or rubber.arrhenius: "
                "{E_a, T_ref}, or a rubber.preset that has one (generic_tread).")
        if (self.rubber.temperature is None and "temperature" not in self._axes
                and not (self._points and "temperature" in self._points)):
            raise ValueError(
                f"{where} needs the ambient temperature: give rubber.temperature (e.g. "
                "\"20 degC\"), or vary temperature under sweep: or in points:.")
        mu = self._axes.get("mu_loc", ())
        if len(mu) > 1:
            raise ValueError(
                f"sweep.mu_loc has {len(mu)} values, but {where} balances the dissipation "
                "of one mu_loc value per cell (the tread temperature depends on it): give "
                "one value (model.mu_loc), a mu_loc column in points: (one value per "
                "point), or one config per value.")
        if not self.model.audit:
            raise ValueError(
                f"{where} balances the dissipated power crr_dissipation W V, which "
                "model.audit: false leaves out: drop one of the two.")
        areal = [f"profiles[{i}]" for i, e in enumerate(self.profiles) if e.areal]
        if areal:
            raise ValueError(
                f"{where}: {areal[0]} is an areal surface, and the areal model takes the "
                "Kelvin-Voigt rubber (K, C) only, without temperature: use 1-D profiles "
                f"(surrogate, file, files) with {where}, or drop it.")

    def heating(self):
        """The :class:`rrm_fast.heating.SelfHeating` of ``rubber.self_heating``, or None
        (off, the default)."""
        return None if self.rubber.self_heating is None else self.rubber.self_heating.spec()

    # ------------------------------------------------------------------ derived views
    @property
    def base_dir(self) -> Path:
        """Directory relative paths are resolved against (the config file's)."""
        return self._base

    @property
    def source(self) -> str:
        """Where the config came from (its path, or ``<dict>``)."""
        return self._source

    def path(self, relative: str) -> Path:
        """``relative`` resolved against :attr:`base_dir` (``~`` expanded)."""
        p = Path(os.path.expanduser(relative))
        return Path(os.path.normpath(p if p.is_absolute() else self._base / p))

    @property
    def output_path(self) -> Path:
        return self.path(self.output)

    def axes(self) -> dict[str, list]:
        """Sweep axes in config order: name -> values (SI floats or categories)."""
        return dict(self._axes)

    def points_table(self) -> dict[str, list] | None:
        """``points:`` as columns: name -> values (one per point), or None."""
        if isinstance(self.points, str) and self._points is None:
            self._points = _read_points_csv(self.path(self.points), set(self._axes),
                                            self._max_cells)
        return self._points

    def rubber_arms(self) -> tuple:
        """The Maxwell arms ((K_i [N m-3], tau_i [s]), ...) at the shift law's T_ref.

        From ``rubber.prony``, ``rubber.prony_file`` (read once, relative to the config
        file) or the preset; () for the Kelvin-Voigt rubber.

        Raises
        ------
        rrm_fast.errors.ConfigError
            A missing, oversized or invalid Prony table; a relative (g_i, tau_i) card with
            K varied (it scales with K).
        """
        if self._arms is None:
            self._arms = self._read_arms()
        return self._arms

    def _read_arms(self) -> tuple:
        from rrm_fast.errors import ParameterError
        from rrm_fast.rubber import RUBBERS, Rubber

        r = self.rubber
        if r.prony is not None:
            return tuple((k, t) for k, t in r.prony)
        if r.prony_file is None:
            return RUBBERS[r.preset].prony if r.preset is not None else ()
        where, path = "rubber.prony_file", self.path(r.prony_file)
        if not path.is_file():
            raise ConfigError(f"{where}: the Prony table {str(path)!r} does not exist; give a "
                              "path relative to the config file.")
        if path.stat().st_size > MAX_PRONY_FILE_BYTES:
            raise ConfigError(f"{where}: {str(path)!r} has {path.stat().st_size:,} bytes, more "
                              f"than {MAX_PRONY_FILE_BYTES:,}: a Prony table is a few lines.")
        varied = "K" in self._axes or bool(self._points and "K" in self._points)
        try:
            if not varied:
                arms = Rubber.from_table(path, K=r.K).prony
            else:  # the arms must not depend on K: absolute K_i, not relative g_i
                arms = Rubber.from_table(path, K=1.0).prony
                if Rubber.from_table(path, K=2.0).prony != arms:
                    raise ConfigError(
                        f"{where}: {str(path)!r} is a relative (g_i, tau_i) card, scaled by "
                        "the long-time stiffness K, and K is varied: fix rubber.K, or give a "
                        "table with K_i and tau_i columns.")
        except ParameterError as exc:
            raise ConfigError(f"{where}: {exc}") from None
        if len(arms) > MAX_PRONY_TERMS:
            raise ConfigError(f"{where}: {str(path)!r} has {len(arms)} arms, more than "
                              f"{MAX_PRONY_TERMS}: a fitted master curve needs 10-30.")
        return arms

    def rubber_kwargs(self) -> dict:
        """The rubber model as :func:`rrm_fast.simulate` keywords: ``prony``, ``wlf`` or
        ``arrhenius`` (K, C and temperature are parameters); {} for Kelvin-Voigt."""
        from rrm_fast.rubber import WLF

        out = {}
        arms = self.rubber_arms()
        if arms:
            out["prony"] = arms
        law = self.rubber.shift_law()
        if law is not None:
            out["wlf" if isinstance(law, WLF) else "arrhenius"] = tuple(
                getattr(law, f) for f in law.__dataclass_fields__)
        return out

    def rubber_attrs(self) -> dict:
        """Attributes of a result describing the rubber model (:meth:`rrm_fast.Rubber.
        describe`, without K and C, which are coordinates), and ``self_heating_h_c``,
        ``_tol``, ``_max_iter`` with self-heating; {} without a rubber model."""
        from rrm_fast.rubber import RUBBERS, Rubber

        r = self.rubber
        if not r.has_model:
            return {}
        arms = self.rubber_arms()
        if r.preset is not None:
            name, description = r.preset, RUBBERS[r.preset].description
            if r.prony is not None or r.prony_file is not None:
                description += "; Maxwell arms from the config instead of the preset's"
            if r.wlf is not None or r.arrhenius is not None:
                description += "; shift law from the config instead of the preset's"
        elif r.prony_file is not None:
            name, description = Path(r.prony_file).stem, f"Prony table {r.prony_file}"
        else:
            name, description = "config", "Maxwell arms and shift law of the config"
        out = Rubber(name, description, K=math.nan, C=math.nan, prony=arms,
                     shift=r.shift_law()).describe()
        out = {k: v for k, v in out.items() if k not in ("rubber_K", "rubber_C")
               and not (isinstance(v, list) and not v)}  # NetCDF has no empty attributes
        if r.prony_file is not None:
            out["rubber_source"] = str(self.path(r.prony_file))
        heat = self.heating()
        if heat is not None:  # as rrm_fast.simulate names them
            out.update(self_heating_h_c=heat.h_c, self_heating_tol=heat.tol,
                       self_heating_max_iter=heat.max_iter)
        return out

    def fixed(self) -> dict[str, Any]:
        """Every parameter not swept and not in points, with its home value."""
        varied = set(self._axes) | set(self.points_table() or {})
        return {name: getattr(getattr(self, p.section), name)
                for name, p in PARAMETERS.items() if name not in varied}

    def resolved(self) -> dict:
        """The config with every value in SI, axes expanded: what the result records."""
        out = self.model_dump(mode="json", exclude={"sweep", "points", "profiles"})
        if out["model"]["audit"]:  # the default: a config resolves (and keys) as before
            del out["model"]["audit"]
        rubber = out["rubber"]
        for k in RUBBER_MODEL_KEYS + ("self_heating",):  # a Kelvin-Voigt config (and
            if rubber[k] is None:  # one without self-heating) resolves as before
                del rubber[k]
        if "prony_file" in rubber:  # the arms it holds, in SI (as points: a CSV's rows)
            del rubber["prony_file"]
            rubber["prony"] = [list(arm) for arm in self.rubber_arms()]
        out["profiles"] = [e.model_dump(mode="json", exclude_none=True) for e in self.profiles]
        out["sweep"] = {k: list(v) for k, v in self._axes.items()}
        table = self.points_table()
        if table is not None:
            out["points"] = [dict(zip(table, row)) for row in zip(*table.values())]
        return out


def _unknown(key, allowed, what="key"):
    close = difflib.get_close_matches(str(key)[:100], list(allowed), n=1, cutoff=0.6)
    hint = f"did you mean {close[0]!r}? " if close else ""
    return (f"unknown {what} {excerpt(key)}: {hint}allowed: {', '.join(map(str, allowed))}.")


def _axis_values(name, spec, max_cells=DEFAULT_MAX_CELLS):
    where = f"sweep.{name}"
    if isinstance(spec, dict):
        try:
            r = Range(**spec)
        except ValidationError as exc:
            raise ValueError(f"{where}: a range is {{start, stop, num, spacing: linear|log}}; "
                             + "; ".join(_describe(e, Range) for e in exc.errors())) from None
        if r.num > max_cells:  # before the values are made
            raise ValueError(
                f"{where}: num = {r.num:,} values, more than the limit of {max_cells:,} "
                "cells (execution.max_cells): use fewer values, or raise the limit with "
                "--max-cells N (or execution.max_cells) if you mean it."
            )
        start = to_si(name, r.start, f"{where}.start")
        stop = to_si(name, r.stop, f"{where}.stop")
        if PARAMETERS[name].unit is None:
            raise ValueError(f"{where}: {name} is categorical; list its values instead.")
        if r.spacing == "log":
            if start <= 0 or stop <= 0:
                raise ValueError(f"{where}: a log range needs start and stop > 0, "
                                 f"got {start!r} and {stop!r}.")
            values = np.geomspace(start, stop, r.num)
        else:
            values = np.linspace(start, stop, r.num)
        return [float(v) for v in values]  # between two checked bounds: in bounds
    if isinstance(spec, (list, tuple)):
        if len(spec) == 0:
            raise ValueError(f"{where} is an empty axis: give at least one value, or remove "
                             f"it to use the fixed {PARAMETERS[name].section}.{name}.")
        values = [to_si(name, v, f"{where}[{i}]") for i, v in enumerate(spec)]
        if len(set(values)) != len(values):
            raise ValueError(f"{where} repeats a value ({excerpt(spec)}): each axis value must "
                             "be unique, or xarray cannot select it.")
        return values
    raise ValueError(
        f"{where} = {excerpt(spec)}: an axis is a list of values ([a, b, c]) or a range "
        f"({{start, stop, num}}); to fix {name}, set it in {PARAMETERS[name].section}: instead."
    )


def _point_columns(rows, where, axis_names, lines=None):
    """``rows`` (dicts) as columns; ``lines``: each row's line in a CSV file, for messages
    (the header is line 1), else rows are located as ``where[i]``."""
    def at(i):
        return f"{where}[{i}]" if lines is None else f"{where}, line {lines[i]}"

    if len(rows) == 0:
        raise ValueError(f"{where} is empty: give at least one point.")
    keys = list(rows[0])
    for name in keys:
        if name not in PARAMETERS:
            head = at(0) if lines is None else f"{where}, line 1 (the header)"
            raise ValueError(f"{head}: {_unknown(name, PARAMETERS, 'parameter')}")
        if name in axis_names:
            raise ValueError(f"{where}: {name} is both a sweep axis and in points; keep one.")
    columns = {k: [] for k in keys}
    for i, row in enumerate(rows):
        if list(row) != keys and set(row) != set(keys):
            raise ValueError(f"{at(i)} has keys {excerpt(sorted(map(str, row)))} but the "
                             f"first point has {excerpt(sorted(map(str, keys)))}: every point "
                             "must set the same parameters.")
        for k in keys:
            columns[k].append(to_si(k, row[k], f"{at(i)}: {k}" if lines else f"{at(i)}.{k}"))
    return columns


def _read_points_csv(path, axis_names, max_rows=DEFAULT_MAX_CELLS):
    if not path.is_file():
        raise ConfigError(f"points: the CSV file {str(path)!r} does not exist; give a path "
                          "relative to the config file.")
    rows, lines = [], []
    try:
        _read_rows(path, rows, max_rows, lines)
    except (csv.Error, UnicodeDecodeError, OSError) as exc:
        raise ConfigError(f"points: cannot read the CSV file {str(path)!r}: {_clip(exc)}. "
                          "Give a CSV file with a header of parameter names.") from None
    try:
        return _point_columns(rows, f"points ({path.name})", axis_names, lines)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def _read_rows(path, rows, max_rows, lines=None):
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        for r in reader:
            if lines is not None:  # the line the row ends on (1: the header)
                lines.append(reader.line_num)
            if len(rows) == max_rows:  # stop reading: the grid would be over the limit
                raise ConfigError(
                    f"points: {str(path)!r} has more than {max_rows:,} rows, more than the "
                    "limit of cells (execution.max_cells): use fewer points, or raise the "
                    "limit with --max-cells N (or execution.max_cells) if you mean it.")
            rows.append({str(k).strip(): (v.strip() if isinstance(v, str) else v)
                         for k, v in r.items()})


def _model_at(model, loc):
    """The pydantic model class that owns the location ``loc`` (for key hints)."""
    for part in loc:
        if isinstance(part, int):
            continue
        field = getattr(model, "model_fields", {}).get(part)
        if field is None:
            return model
        ann = field.annotation
        candidates = [ann, *typing.get_args(ann)]
        for arg in list(candidates):
            candidates.extend(typing.get_args(arg))
        nxt = next((c for c in candidates if isinstance(c, type) and issubclass(c, BaseModel)),
                   None)
        if nxt is None:
            return model
        model = nxt
    return model


def _describe(err, root):
    loc = tuple(err.get("loc", ()))
    where = ".".join(str(p) if not isinstance(p, int) else f"[{p}]" for p in loc)
    where = where.replace(".[", "[")
    if err["type"] == "extra_forbidden":
        owner = _model_at(root, loc[:-1])
        allowed = list(getattr(owner, "model_fields", {}))
        return f"{where}: {_unknown(loc[-1], allowed)}"
    msg = err["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    if err["type"] == "missing":
        return f"{where}: required key is missing."
    if err["type"] in ("model_type", "dict_type") and loc:
        return f"{where}: expected a mapping (key: value), got {excerpt(err.get('input'))}."
    if where and not msg.startswith(where.split("[")[0]) and not msg.startswith(where):
        return f"{where}: {msg} (got {excerpt(err.get('input'))})" if "input" in err and \
            err["type"] not in ("value_error",) else f"{where}: {msg}"
    return msg


class _Loader(yaml.SafeLoader):
    """The safe loader, reading 3.0e8 and 1e-3 as numbers as YAML 1.2 does.

    PyYAML follows YAML 1.1, whose floats need a dot and a signed exponent (3.0e+8);
    physicists write 3.0e8.
    """


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)(?:[eE][-+]?[0-9]+)$"),
    list("-+0123456789."),
)


def _load_yaml(text: str, label: str):
    """Parse ``text`` with :class:`_Loader`, refusing documents that expand without bound.

    Aliases make a YAML graph, not a tree: nine levels of nine aliases are 9^9 values once
    expanded, which is what pydantic and every message would walk. The composed graph is
    measured (each node counted as often as it is referenced) before anything is built.
    """
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_expansion(node, label)
        return loader.construct_document(node)
    finally:
        loader.dispose()


def _check_expansion(root, label):
    """Raise ConfigError if the graph below ``root`` is recursive, too deep or too large."""
    sizes = {}  # id(node) -> nodes of its expansion
    open_ = set()  # nodes on the current path: meeting one again is a recursive alias
    stack = [(root, 0, False)]
    while stack:
        node, depth, closing = stack.pop()
        key = id(node)
        children = _children(node)
        if closing:
            open_.discard(key)
            sizes[key] = 1 + sum(sizes[id(c)] for c in children)
            if sizes[key] > MAX_YAML_NODES:
                raise ConfigError(
                    f"{label}: the YAML expands to more than {MAX_YAML_NODES:,} values "
                    f"(aliases, line {node.start_mark.line + 1}): a config is a few hundred "
                    "values; remove the aliases (&/*) that repeat each other, and put long "
                    "point lists in a CSV file (points: samples.csv).")
            continue
        if key in sizes:
            continue
        if key in open_:
            raise ConfigError(f"{label}: line {node.start_mark.line + 1}: a YAML alias refers "
                              "to a node that contains it (a recursive structure); remove it.")
        if depth > MAX_YAML_DEPTH:
            raise ConfigError(f"{label}: line {node.start_mark.line + 1}: the YAML is nested "
                              f"more than {MAX_YAML_DEPTH} levels deep; a config needs a few.")
        _check_unique_keys(node, label)
        open_.add(key)
        stack.append((node, depth, True))
        stack.extend((c, depth + 1, False) for c in children if id(c) not in sizes)


def _check_unique_keys(node, label):
    """Raise ConfigError if a mapping gives one key twice: YAML would keep the last value
    without a word (``K: 3e8`` then ``K: 5e8`` further down would sweep 5e8)."""
    if not isinstance(node, yaml.MappingNode):
        return
    lines = {}
    for key, _ in node.value:
        if not isinstance(key, yaml.ScalarNode) or key.tag == "tag:yaml.org,2002:merge":
            continue  # (a merge key <<: may repeat; explicit keys override merged ones)
        line = key.start_mark.line + 1
        if key.value not in lines:
            lines[key.value] = line
        else:
            first = lines[key.value]
            raise ConfigError(
                f"{label}: line {line}: the key {excerpt(key.value)} is given twice in "
                f"one mapping (first at line {first}); YAML would keep the last value "
                "silently: give it once.")


def _children(node):
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    return []


def load_config(source, *, base_dir=None, max_cells=None) -> SweepConfig:
    """Read and validate a sweep configuration.

    Parameters
    ----------
    source : str, os.PathLike, dict or SweepConfig
        A YAML file, an already-parsed mapping, or a config (returned as is).
    base_dir : str or os.PathLike, optional
        Directory for relative paths of a dict config (default: the current directory;
        for a file, the file's directory).
    max_cells : int, optional
        Overrides ``execution.max_cells``, the largest grid accepted (``--max-cells``).

    Returns
    -------
    SweepConfig

    Raises
    ------
    rrm_fast.errors.ConfigError
        Unreadable file, YAML syntax error (with its line), unknown key (with a "did you
        mean" hint), wrong type or value (naming the key and the fix), a document that
        expands beyond the bounds of the module docstring, a grid over the cell limit.
    """
    if isinstance(source, SweepConfig):
        if max_cells is not None:
            source._max_cells = source.execution.max_cells = int(max_cells)
        return source
    if max_cells is not None and (isinstance(max_cells, bool) or int(max_cells) < 1):
        raise ConfigError(f"max_cells = {excerpt(max_cells)}: give a positive number of cells.")
    label = "<dict>"
    if isinstance(source, (str, os.PathLike)):
        path = Path(source)
        label = str(path)
        text = _read_config_text(path, label)
        try:
            data = _load_yaml(text, label)
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            line = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
            problem = getattr(exc, "problem", None) or str(exc)
            raise ConfigError(f"{label}: YAML syntax error{line}: {_clip(problem)}. Check the "
                              "indentation and quoting around that line.") from None
        except ConfigError:
            raise
        except RecursionError:
            raise ConfigError(f"{label}: the YAML is nested too deeply to read; a config "
                              "needs a few levels.") from None
        except (ValueError, TypeError, OverflowError) as exc:  # a constructor refused a value
            raise ConfigError(f"{label}: a YAML value cannot be read: {_clip(exc)}.") from None
        base = path.resolve().parent if base_dir is None else Path(base_dir)
    elif isinstance(source, dict):
        data = source
        base = Path(base_dir) if base_dir is not None else Path.cwd()
    else:
        raise ConfigError(f"config = {excerpt(source)}: give a path to a YAML file, a dict or "
                          "a SweepConfig.")
    if not isinstance(data, dict):
        raise ConfigError(f"{label}: the config must be a mapping of sections (output, "
                          f"tire, rubber, profiles, sweep, ...), got {type(data).__name__}.")
    context = {"max_cells": int(max_cells)} if max_cells is not None else None
    try:
        config = SweepConfig.model_validate(data, context=context)
    except ValidationError as exc:
        errors = exc.errors()
        problems = [_describe(e, SweepConfig) for e in errors[:MAX_PROBLEMS]]
        if len(errors) > MAX_PROBLEMS:
            problems.append(f"... and {len(errors) - MAX_PROBLEMS} more problem(s)")
        raise ConfigError(f"{label}: invalid config: " + " ".join(
            p if p.endswith(".") else p + "." for p in problems)) from None
    config._base = base
    config._source = label
    if isinstance(config.points, str):
        config.points_table()
        try:
            config._check_complete()
            config._check_shear()
            config.check_size()
        except ValueError as exc:
            raise ConfigError(f"{label}: invalid config: {exc}") from None
    config.rubber_arms()  # a Prony table is read (and refused) now, not mid-sweep
    return config


def _read_config_text(path: Path, label: str) -> str:
    try:
        size = path.stat().st_size
        if size > MAX_CONFIG_BYTES:
            raise ConfigError(
                f"the config file {label!r} has {size:,} bytes, more than "
                f"{MAX_CONFIG_BYTES:,}: a config is a few kB; put long point lists in a CSV "
                "file (points: samples.csv).")
        return path.read_text()
    except OSError as exc:
        raise ConfigError(f"cannot read the config file {label!r}: {exc.strerror}. "
                          "Give the path of a YAML sweep configuration.") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"the config file {label!r} is not UTF-8 text ({_clip(exc)}): give "
                          "a YAML sweep configuration.") from None
