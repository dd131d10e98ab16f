"""Road profiles: reading, cleaning, texture measures (ISO 13473-1), synthesis."""
from rrm_fast.profiles.profile import CleaningStep, Profile
from rrm_fast.profiles.io import captif_paths, load_profile
