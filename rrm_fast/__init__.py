"""rrm_fast: the Rolling Resistance Model of Kane, Riahi and Do (Coatings 2021, 11, 538).

A 2-D tire whose tread is a row of Kelvin-Voigt elements rolls over a road profile; the
model is specified in MODEL.md and summarised in the README. ``simulate`` is the entry
point of the model; ``rrm_fast.sweep`` runs grids of it.
"""

from .errors import ConfigError, ParameterError, ProfileError, RRMError, RRMWarning
from .params import CAR, PRESETS, WS_CONE, Preset
from .model import simulate
from .rubber import RUBBERS, WLF, Arrhenius, Rubber

__version__ = "0.1.0"

__all__ = [
    "simulate", "Preset", "PRESETS", "WS_CONE", "CAR", "Rubber", "RUBBERS", "WLF", "Arrhenius",
    "RRMError", "ParameterError", "ProfileError", "ConfigError", "RRMWarning", "__version__",
]
