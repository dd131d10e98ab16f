"""Road profiles: reading, cleaning, texture measures (ISO 13473-1), synthesis.

Everything here needs numpy and scipy only (xarray for NetCDF, SurfaceTopography for other
instrument formats, both imported when used). SI units: heights and distances in metres.
``python -m rrm_fast.profiles FILE...`` prints the texture measures of profile files.
"""

from rrm_fast.profiles.profile import CleaningStep, Profile
from rrm_fast.profiles.clean import CleaningOptions
from rrm_fast.profiles.io import captif_paths, load_profile
from rrm_fast.profiles.texture import TextureMeasures, texture_measures
from rrm_fast.profiles.synth import chip_profile, sine_profile, square_profile, synthetic_profile
from rrm_fast.profiles.surrogates import SURROGATES, SurrogateSpec, surrogate

__all__ = [
    "Profile",
    "CleaningStep",
    "CleaningOptions",
    "load_profile",
    "captif_paths",
    "texture_measures",
    "TextureMeasures",
    "synthetic_profile",
    "sine_profile",
    "square_profile",
    "chip_profile",
    "surrogate",
    "SURROGATES",
    "SurrogateSpec",
]
