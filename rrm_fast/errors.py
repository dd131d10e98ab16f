"""The one exception family of rrm_fast.

Every error a user can cause derives from :class:`RRMError` (itself a ``ValueError``), so
a command-line front end can print the message and exit non-zero instead of showing a
traceback. Messages name the argument, its value, what is allowed and how to fix it.
"""


class RRMError(ValueError):
    """Base class of every user-facing error in rrm_fast."""


class ParameterError(RRMError):
    """A model parameter is out of its allowed range or inconsistent with the others."""


class ProfileError(RRMError):
    """A road profile cannot be read, cleaned or used (file, line and problem named)."""


class ConfigError(RRMError):
    """A sweep configuration is invalid (key, value and fix named)."""


class MissingDependencyError(RRMError, ImportError):
    """An optional dependency is needed for this feature and is not installed (the extra
    that brings it is named)."""


class RRMWarning(UserWarning):
    """A result can be computed but may not be converged (e.g. a coarse contact window)."""


class CleaningWarning(RRMWarning):
    """A cleaning step changed a large share of a profile's samples (file, step and count named).

    Raised as a warning, not an error: the profile is still made, but a step that touches
    that many samples usually means wrong column units or a wrong threshold
    (:data:`rrm_fast.profiles.clean.LOUD_FRACTION`).
    """
