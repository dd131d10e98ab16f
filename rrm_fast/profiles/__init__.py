"""Road profiles: reading, cleaning, texture measures (ISO 13473-1), synthesis.

Everything here needs numpy and scipy only (xarray for NetCDF, SurfaceTopography for other
instrument formats, both imported when used). SI units: heights and distances in metres.
``python -m rrm_fast.profiles FILE...`` prints the texture measures of profile files.
Messages name options as the caller's interface does (:mod:`rrm_fast.profiles.naming`).
"""

from rrm_fast.errors import CleaningWarning
from rrm_fast.profiles.profile import CLEANING_STEPS, CleaningStep, Profile
from rrm_fast.profiles.clean import LOUD_FRACTION, CleaningOptions
from rrm_fast.profiles.io import MAX_FILE_BYTES, captif_paths, load_profile
from rrm_fast.profiles.texture import TextureMeasures, iso_spacing, texture_measures
from rrm_fast.profiles.synth import chip_profile, sine_profile, square_profile, synthetic_profile
from rrm_fast.profiles.surrogates import SURROGATES, SurrogateSpec, surrogate
from rrm_fast.profiles.areal import (ArealProfile, ArealTexture, areal_texture,
                                     chip_seal_surface, clean_areal, detrend_plane,
                                     load_areal, stack_lines, strip, surrogate_areal,
                                     synthetic_areal, tined_surface)

__all__ = [
    "Profile",
    "CleaningStep",
    "CLEANING_STEPS",
    "CleaningOptions",
    "CleaningWarning",
    "LOUD_FRACTION",
    "load_profile",
    "MAX_FILE_BYTES",
    "captif_paths",
    "texture_measures",
    "TextureMeasures",
    "iso_spacing",
    "synthetic_profile",
    "sine_profile",
    "square_profile",
    "chip_profile",
    "surrogate",
    "SURROGATES",
    "SurrogateSpec",
    # areal (3-D) surfaces
    "ArealProfile",
    "ArealTexture",
    "load_areal",
    "stack_lines",
    "clean_areal",
    "detrend_plane",
    "strip",
    "areal_texture",
    "synthetic_areal",
    "tined_surface",
    "chip_seal_surface",
    "surrogate_areal",
]
