"""The road profile type: uniform heights, their spacing, provenance and cleaning report.

A :class:`Profile` is what the model rolls over: heights ``z`` [m], positive up, on a
uniform grid of spacing ``dx`` [m], starting at x = 0. It carries where it came from
(``name``, ``source``), a checksum of its numbers (``sha256``) and the list of cleaning
steps that produced it (``report``), so a result can always be traced back to its input.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import numpy as np

from rrm_fast.errors import ProfileError

__all__ = ["CleaningStep", "Profile", "profile_checksum", "CLEANING_STEPS", "real_heights"]

#: The cleaning steps of :func:`~rrm_fast.profiles.clean.clean`, in the order they run: the
#: keys of :attr:`Profile.cleaning_counts`.
CLEANING_STEPS = ("sort", "duplicates", "cut_plates", "cut_range", "dropouts", "spikes",
                  "resample", "detrend")


@dataclass(frozen=True)
class CleaningStep:
    """One step of the cleaning of a measured profile.

    Parameters
    ----------
    name : str
        The step (``"sort"``, ``"cut_plates"``, ``"dropouts"``, ``"spikes"``,
        ``"resample"``, ``"detrend"``, ...).
    touched : int
        How many points the step changed, removed or created [1].
    detail : str
        What it did, in words (thresholds, ranges, new spacing).
    samples : int
        How many samples the step was given [1] (0: not known).
    """

    name: str
    touched: int
    detail: str = ""
    samples: int = 0

    @property
    def fraction(self) -> float:
        """``touched / samples`` [1]; NaN when ``samples`` is not known."""
        return self.touched / self.samples if self.samples else float("nan")


def real_heights(values, what, label) -> np.ndarray:
    """``values`` as a float64 array, refusing what float64 would silently change.

    Complex numbers are an error (numpy would keep only the real part), and so are values
    that are not numbers at all.

    Parameters
    ----------
    values : array_like
    what : str
        What the values are, for the message (``"heights"``).
    label : str
        The file or profile, for the message.

    Raises
    ------
    rrm_fast.errors.ProfileError
    """
    if np.iscomplexobj(values):
        raise ProfileError(
            f"{label}: the {what} are complex numbers; a road profile's heights are real. "
            "Take the part you mean yourself (numpy: z.real or abs(z)) before making the profile."
        )
    try:
        return np.array(values, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as exc:
        raise ProfileError(f"{label}: the {what} are not numbers ({exc}); give floats.") from None


def frozen_mask(mask, shape, what) -> np.ndarray:
    """A read-only boolean copy of ``mask``, one flag per height, or ProfileError.

    ``what`` names the profile in the message (``"Profile 'x'"``).
    """
    mask = np.array(mask, dtype=bool, copy=True)
    if mask.shape != shape:
        raise ProfileError(f"{what}: dropout mask shape {mask.shape} differs from the "
                           f"heights' {shape}; give one flag per height.")
    mask.flags.writeable = False
    return mask


def profile_checksum(z: np.ndarray, dx: float) -> str:
    """SHA-256 of the float64 heights' bytes followed by the float64 bytes of ``dx``.

    Parameters
    ----------
    z : numpy.ndarray
        Heights [m].
    dx : float
        Spacing [m].

    Returns
    -------
    str
        Hexadecimal digest.
    """
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(z, dtype=np.float64).tobytes())
    h.update(np.float64(dx).tobytes())
    return h.hexdigest()


@dataclass(frozen=True, eq=False)
class Profile:
    """A road profile on a uniform grid, ready to roll over.

    Parameters
    ----------
    z : numpy.ndarray
        Heights [m], positive up, float64, finite; stored read-only.
    dx : float
        Uniform spacing [m], > 0.
    name : str
        Short name (file stem, surrogate name).
    source : str
        Where the heights came from (a path, or a description of a synthetic surface).
    sha256 : str
        Checksum of ``z`` and ``dx`` (:func:`profile_checksum`); computed when left empty.
    report : tuple of CleaningStep
        The cleaning steps applied when the profile was loaded, in order;
        :attr:`cleaning_counts` sums them up as ``{step: points touched}``.
    dropouts : numpy.ndarray of bool or None
        Optional mask on the uniform grid, True where the height was filled in over a
        laser dropout (used for the ISO 13473-1 segment validity). None: all measured.
    measured_dx : float or None
        Spacing of the measurement the heights came from [m], before any resampling to
        ``dx`` (the median spacing of the file; :func:`~rrm_fast.profiles.load_profile`
        sets it). It limits the detail the heights hold, so the ISO 13473-1 interval of
        MPD is chosen from the coarser of it and ``dx``. None (default): ``dx``.

    Notes
    -----
    Two profiles with the same ``sha256`` hold the same numbers; equality is identity
    (arrays do not compare to a single truth value).
    """

    z: np.ndarray
    dx: float
    name: str = "profile"
    source: str = ""
    sha256: str = ""
    report: tuple = ()
    dropouts: np.ndarray | None = field(default=None, repr=False)
    measured_dx: float | None = None

    def __post_init__(self):
        z = real_heights(self.z, "heights", f"Profile {self.name!r}")
        if z.ndim != 1:
            raise ProfileError(
                f"Profile {self.name!r}: heights must be a 1-D array, got shape {z.shape}; "
                "pass one height per position."
            )
        if z.size < 2:
            raise ProfileError(
                f"Profile {self.name!r}: needs at least 2 heights, got {z.size}; "
                "give a longer profile."
            )
        if not np.all(np.isfinite(z)):
            bad = int(np.count_nonzero(~np.isfinite(z)))
            raise ProfileError(
                f"Profile {self.name!r}: {bad} heights are NaN or infinite; clean the "
                "profile first (load_profile interpolates dropouts)."
            )
        dx = float(self.dx)
        if not (np.isfinite(dx) and dx > 0):
            raise ProfileError(
                f"Profile {self.name!r}: spacing dx = {self.dx!r} is not a positive "
                "finite number [m]; give the sample spacing in metres."
            )
        z.flags.writeable = False
        object.__setattr__(self, "z", z)
        object.__setattr__(self, "dx", dx)
        measured = dx if self.measured_dx is None else float(self.measured_dx)
        if not (np.isfinite(measured) and measured > 0):
            raise ProfileError(
                f"Profile {self.name!r}: measured_dx = {self.measured_dx!r} is not a positive "
                "finite spacing [m]; give the measurement's spacing, or None for dx."
            )
        object.__setattr__(self, "measured_dx", measured)
        object.__setattr__(self, "report", tuple(self.report))
        if self.dropouts is not None:
            object.__setattr__(self, "dropouts",
                               frozen_mask(self.dropouts, z.shape, f"Profile {self.name!r}"))
        if not self.sha256:
            object.__setattr__(self, "sha256", profile_checksum(z, dx))

    @property
    def n(self) -> int:
        """Number of samples [1]."""
        return int(self.z.size)

    @property
    def x(self) -> np.ndarray:
        """Positions of the samples [m], ``x_j = j dx``."""
        return np.arange(self.n) * self.dx

    @property
    def length(self) -> float:
        """Profile length [m], ``n dx``."""
        return self.n * self.dx

    @property
    def cleaning_counts(self) -> dict:
        """Points each cleaning step touched: ``{step: count}`` for every step [1].

        The keys are :data:`CLEANING_STEPS` in chain order, always all of them (0 for a
        step that did not run or touched nothing; a synthetic profile or one read back
        from NetCDF has all 0): ``sort`` points moved, ``duplicates`` points merged away,
        ``cut_plates`` / ``cut_range`` points removed, ``dropouts`` heights filled,
        ``spikes`` heights replaced, ``resample`` points of the new grid (0 when the
        input was already uniform), ``detrend`` points shifted. Plain ints, so a sweep
        can store them per profile.
        """
        counts = dict.fromkeys(CLEANING_STEPS, 0)
        for step in self.report:
            if step.name in counts:
                counts[step.name] += int(step.touched)
        return counts

    @property
    def samples_read(self) -> int:
        """Samples the file held before cleaning [1] (``n`` when not known)."""
        first = self.report[0] if self.report else None
        return int(first.samples) if first is not None and first.samples else self.n

    def __repr__(self) -> str:
        return (
            f"Profile(name={self.name!r}, n={self.n}, dx={self.dx:.6g} m, "
            f"length={self.length:.6g} m, sha256={self.sha256[:12]}...)"
        )

    def to_netcdf(self, path) -> None:
        """Write the profile to NetCDF (variable ``z``, attributes ``dx``, ``name``, ...).

        Parameters
        ----------
        path : str or os.PathLike
            Output file; read it back with ``load_profile(path)``.
        """
        try:
            import xarray as xr
        except ImportError as exc:  # pragma: no cover - xarray is a dependency
            raise ProfileError(
                "Writing NetCDF needs xarray and netCDF4: pip install xarray netCDF4"
            ) from exc
        attrs = {
            "dx": self.dx,
            "name": self.name,
            "source": self.source,
            "sha256": self.sha256,
            "measured_dx": self.measured_dx,
            "cleaning": "; ".join(f"{s.name}: {s.touched} ({s.detail})" for s in self.report),
            "Conventions": "CF-1.8",
            "title": f"rrm_fast road profile {self.name}",
        }
        data_vars = {"z": ("x", self.z, {"units": "m", "long_name": "profile height, positive up"})}
        if self.dropouts is not None:
            data_vars["dropout"] = (
                "x",
                self.dropouts.astype(np.int8),
                {"units": "1", "long_name": "1 where the height fills a laser dropout"},
            )
        ds = xr.Dataset(
            data_vars,
            coords={"x": ("x", self.x, {"units": "m", "long_name": "distance along the profile"})},
            attrs=attrs,
        )
        ds.to_netcdf(path, engine="netcdf4")
