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
        section = cls.__name__[: -len("Section")].lower()
        if value is None and PARAMETERS[info.field_name].default is REQUIRED:
            return None  # reported by SweepConfig._check_complete unless swept
        return to_si(info.field_name, value, f"{section}.{info.field_name}")


def _section(name: str):
    fields = {k: (Any, Field(default=None if p.default is REQUIRED else p.default))
              for k, p in PARAMETERS.items() if p.section == name}
    from pydantic import create_model

    return create_model(name.capitalize() + "Section", __base__=_Section, **fields)


ModelSection = _section("model")
TireSection = _section("tire")
RubberSection = _section("rubber")
TreadSection = _section("tread")

# Keys of a profile entry that are passed to rrm_fast.profiles.load_profile: the reader's
# and every cleaning option (dx, shared with surrogates, is a field of its own).
CLEANING_OPTIONS = tuple(k for k in CleaningOptions.fields() if k != "dx")
CLEANING_KEYS = READER_OPTIONS + CLEANING_OPTIONS


class _ProfileEntry(_Strict):
    """One entry of ``profiles:``: a surrogate, a file, or a set of files (a glob).

    A surrogate takes ``length``, ``dx`` [m] and ``seed``; a file or a set takes ``dx``
    (resampling spacing [m]) and the cleaning options of ``load_profile``
    (:class:`rrm_fast.profiles.CleaningOptions` checks them).
    """

    name: str | None = None
    set: str | None = None
    surrogate: str | None = None
    file: str | None = None
    files: str | None = None
    length: float | None = Field(default=None, gt=0)
    dx: float | None = Field(default=None, gt=0)
    seed: int | None = None

    @field_validator("length", "dx", mode="before")
    @classmethod
    def _length(cls, value, info: ValidationInfo):
        if isinstance(value, str):
            _short(value, info.field_name)
            try:
                return float(value)
            except ValueError:
                return quantity(value, "m", info.field_name, info.field_name)
        return value

    @model_validator(mode="after")
    def _kind(self):
        kinds = [k for k in ("surrogate", "file", "files") if getattr(self, k) is not None]
        if len(kinds) != 1:
            raise ValueError(
                "a profile entry needs exactly one of 'surrogate' (a name such as E1), "
                "'file' (a path) or 'files' (a glob, with 'set')"
                + (f"; it has {', '.join(kinds)}." if kinds else ".")
            )
        kind = kinds[0]
        self._bounded(kind)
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

    def _bounded(self, kind):
        """A spacing and (surrogates) a length that give a profile of bounded size."""
        if self.dx is not None and not (math.isfinite(self.dx) and self.dx >= MIN_PROFILE_DX):
            raise ValueError(
                f"dx = {self.dx!r} m is not allowed: a profile spacing must be finite and >= "
                f"{MIN_PROFILE_DX:g} m (0.1 um; road profiles are sampled at 10 um and up)."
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
        return "surrogate" if self.surrogate else ("file" if self.file else "files")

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
    # (the kernels release the GIL): no cluster to start; 0 always starts the cluster
    in_process_seconds: float = Field(default=10.0, ge=0, allow_inf_nan=False)

    @field_validator("scheduler")
    @classmethod
    def _scheduler(cls, value):
        if value in ("local", "synchronous") or ("://" in value and len(value) < 256):
            return value
        raise ValueError(f"scheduler = {excerpt(value)} is not 'local', 'synchronous' or an "
                         "address like 'tcp://HOST:PORT'.")


class SweepConfig(_Strict):
    """The validated sweep configuration (see the README, "Configuration reference")."""

    output: str = "grid.nc"
    store_profiles: bool = True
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

    @field_validator("sweep", mode="before")
    @classmethod
    def _sweep_none(cls, value):
        return {} if value is None else value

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
        elif self.points is None:
            self._check_complete()
        self.check_size()
        return self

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

    def fixed(self) -> dict[str, Any]:
        """Every parameter not swept and not in points, with its home value."""
        varied = set(self._axes) | set(self.points_table() or {})
        return {name: getattr(getattr(self, p.section), name)
                for name, p in PARAMETERS.items() if name not in varied}

    def resolved(self) -> dict:
        """The config with every value in SI, axes expanded: what the result records."""
        out = self.model_dump(mode="json", exclude={"sweep", "points", "profiles"})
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


def _point_columns(rows, where, axis_names):
    if len(rows) == 0:
        raise ValueError(f"{where} is empty: give at least one point.")
    keys = list(rows[0])
    for name in keys:
        if name not in PARAMETERS:
            raise ValueError(f"{where}[0]: {_unknown(name, PARAMETERS, 'parameter')}")
        if name in axis_names:
            raise ValueError(f"{where}: {name} is both a sweep axis and in points; keep one.")
    columns = {k: [] for k in keys}
    for i, row in enumerate(rows):
        if list(row) != keys and set(row) != set(keys):
            raise ValueError(f"{where}[{i}] has keys {excerpt(sorted(map(str, row)))} but the "
                             f"first point has {excerpt(sorted(map(str, keys)))}: every point "
                             "must set the same parameters.")
        for k in keys:
            columns[k].append(to_si(k, row[k], f"{where}[{i}].{k}"))
    return columns


def _read_points_csv(path, axis_names, max_rows=DEFAULT_MAX_CELLS):
    if not path.is_file():
        raise ConfigError(f"points: the CSV file {str(path)!r} does not exist; give a path "
                          "relative to the config file.")
    rows = []
    try:
        _read_rows(path, rows, max_rows)
    except (csv.Error, UnicodeDecodeError, OSError) as exc:
        raise ConfigError(f"points: cannot read the CSV file {str(path)!r}: {_clip(exc)}. "
                          "Give a CSV file with a header of parameter names.") from None
    try:
        return _point_columns(rows, f"points ({path.name})", axis_names)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def _read_rows(path, rows, max_rows):
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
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
        open_.add(key)
        stack.append((node, depth, True))
        stack.extend((c, depth + 1, False) for c in children if id(c) not in sizes)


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
            config.check_size()
        except ValueError as exc:
            raise ConfigError(f"{label}: invalid config: {exc}") from None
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
