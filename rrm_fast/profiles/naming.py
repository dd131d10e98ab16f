"""How the profile errors and warnings name an option: as the interface the user speaks.

The same problem reaches a user through different doors: a Python call
(``load_profile(path, spike_alpha=6)``, lengths in metres), the texture command line
(``--spike-alpha 6``, lengths in millimetres) or a sweep config entry
(``spike_alpha: 6``, metres). A message that tells the user what to change must use the
words of the door they came through. Messages are therefore built with :func:`name`,
:func:`setting` and :func:`use`, which render an option in the current interface; an
entry point chooses it with :func:`interface`::

    with naming.interface("cli"):
        load_profile(path)          # errors say "--x-units mm", not "x_units='mm'"

The default is ``python``. The interface is a context variable, so threads and tasks each
keep their own.
"""

from __future__ import annotations

import contextlib
import contextvars
import math

__all__ = ["interface", "current", "name", "arg", "setting", "use", "choose", "length_unit",
           "INTERFACES"]

#: The interfaces a message can be written for.
INTERFACES = ("python", "cli", "config")

_CURRENT = contextvars.ContextVar("rrm_fast_profiles_interface", default="python")

# Command-line flag of each option and how its value is written there: "length" (metres
# in Python and configs, millimetres on the command line), "bool" (the flags that set
# True / False; None where no flag does), "bytes" or "plain".
_FLAGS = {
    "fmt": ("--format", "plain"),
    "units": ("--units", "plain"),
    "x_units": ("--x-units", "plain"),
    "z_units": ("--z-units", "plain"),
    "max_bytes": ("--max-bytes", "plain"),
    "sort": ({True: None, False: "--no-sort"}, "bool"),
    "cut_plates": ({True: "--cut-plates", False: "--no-cut-plates"}, "bool"),
    "plate_threshold": ("--plate-threshold", "length"),
    "x_range": ("--x-range", "length"),
    "interpolate_dropouts": ({True: None, False: "--no-dropouts"}, "bool"),
    "max_dropout": ("--max-dropout", "plain"),
    "despike": ({True: None, False: "--no-despike"}, "bool"),
    "spike_alpha": ("--spike-alpha", "plain"),
    "resample": ({True: None, False: "--no-resample"}, "bool"),
    "dx": ("--dx", "length"),
    "detrend": ({True: None, False: "--no-detrend"}, "bool"),
    "spacing": ("--spacing", "length"),
    "max_segment_dropout": ("--max-segment-dropout", "plain"),
    "max_segment_spikes": ("--max-segment-spikes", "plain"),
}
# Options a sweep config's profile entry does not have: a config message names them as
# Python does (an entry's ``spacing`` is the texture interval, as in Python).
_NOT_CONFIG = {"max_segment_dropout", "max_segment_spikes"}
_MM = 1e-3


@contextlib.contextmanager
def interface(which: str):
    """Write the messages raised inside the ``with`` block for interface ``which``.

    Parameters
    ----------
    which : str
        ``python`` (keyword arguments, metres), ``cli`` (flags, millimetres) or
        ``config`` (YAML keys, metres).
    """
    if which not in INTERFACES:
        raise ValueError(f"interface {which!r} is not one of {', '.join(INTERFACES)}")
    token = _CURRENT.set(which)
    try:
        yield
    finally:
        _CURRENT.reset(token)


def current() -> str:
    """The interface messages are written for now."""
    return _CURRENT.get()


def _where(option):
    which = current()
    if which == "config" and option in _NOT_CONFIG:
        return "python"
    if which == "cli" and option not in _FLAGS:
        return "python"
    return which


def name(option: str) -> str:
    """The option's name: ``spike_alpha`` (Python, config) or ``--spike-alpha`` (CLI)."""
    if _where(option) != "cli":
        return option
    flag, kind = _FLAGS[option]
    if kind == "bool":
        return " / ".join(f for f in flag.values() if f)
    return flag


def arg(option: str) -> str:
    """The option as one writes it before a value: ``dx=``, ``--dx`` or ``dx:``."""
    which = _where(option)
    if which == "python":
        return f"{option}="
    if which == "config":
        return f"{option}:"
    return name(option)


def setting(option: str, value) -> str:
    """The option set to ``value`` (SI): ``dx=5e-05``, ``--dx 0.05`` or ``dx: 5e-05``."""
    which = _where(option)
    if which == "python":
        return f"{option}={_python(value)}"
    if which == "config":
        return f"{option}: {_yaml(value)}"
    flag, kind = _FLAGS[option]
    if kind == "bool":
        on = flag.get(bool(value))
        return on if on else f"no {flag[not value]}"
    if kind == "length":
        value = _scale(value, 1 / _MM)
    return f"{flag} {_cli(value)}"


def use(option: str, value) -> str:
    """An instruction to set the option: ``pass spike_alpha=6``, ``pass --spike-alpha 6``.

    On the command line a switch that is on by default is turned on by leaving its
    ``--no-...`` flag out (``leave out --no-sort``); in a config it is ``set sort: true``.
    """
    which = _where(option)
    if which == "cli":
        flag, kind = _FLAGS[option]
        if kind == "bool" and not flag.get(bool(value)):
            return f"leave out {flag[not value]}"
        return f"pass {setting(option, value)}"
    return f"{'set' if which == 'config' else 'pass'} {setting(option, value)}"


def choose(python: str, cli: str | None = None, config: str | None = None) -> str:
    """The text written for the current interface (``cli``/``config`` default to ``python``)."""
    which = current()
    if which == "cli" and cli is not None:
        return cli
    if which == "config" and config is not None:
        return config
    return python


def length_unit() -> str:
    """The unit lengths are given in: ``mm`` on the command line, ``m`` elsewhere."""
    return "mm" if current() == "cli" else "m"


def _scale(value, factor):
    if isinstance(value, (tuple, list)):
        return type(value)(_scale(v, factor) for v in value)
    if isinstance(value, bool) or value is None:
        return value
    try:
        return float(value) * factor
    except (TypeError, ValueError):
        return value


def _number(v) -> str:
    """A float in short form: 0.001, 5e-05 -> 5e-5, 3000000000.0 -> 3e+09 -> 3e9."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, int):
        return str(v)
    if math.isnan(v) or math.isinf(v):
        return repr(v)
    text = f"{v:.6g}"
    if "e" in text:
        mant, exp = text.split("e")
        text = f"{mant}e{int(exp)}"
    return text


def _python(value) -> str:
    if isinstance(value, (tuple, list)):
        inner = ", ".join(_python(v) for v in value)
        return f"({inner})" if isinstance(value, tuple) else f"[{inner}]"
    if isinstance(value, float):
        return _number(value)
    return repr(value)


def _yaml(value) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_yaml(v) for v in value) + "]"
    if isinstance(value, float):
        return _number(value)
    return str(value)


def _cli(value) -> str:
    if isinstance(value, (tuple, list)):
        return " ".join(_cli(v) for v in value)
    if isinstance(value, float):
        return _number(value)
    return str(value)
