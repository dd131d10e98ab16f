"""Storage of a sweep: checkpoint shards while it runs, one NetCDF file at the end.

Finished work is never lost: every task's results are written by the client, as they
arrive, to a shard ``<output>.parts/cells-<first>-<last>.npz`` (a temporary file, then
``os.replace``). The directory's ``manifest.json`` holds the sweep's key (a hash of the
resolved config, the profile checksums and the package version); a rerun with the same
key loads the shards and computes only the missing cells, a different key is refused
unless ``fresh``. :func:`build_dataset` turns the cell results into the annotated Crr
Dataset (units and long names from :mod:`rrm_fast.metadata`), :func:`write_netcdf` writes
it atomically, :func:`to_csv` flattens it to one row per cell.
"""

from __future__ import annotations

import datetime
import hashlib
import json
import os
import shutil
import tempfile
import uuid
from importlib import metadata as importlib_metadata
from pathlib import Path

import numpy as np
import yaml

from rrm_fast import __version__, metadata
from rrm_fast.errors import ConfigError, RRMError

from .grid import CELL_FLOATS, CELL_INTS, MU_FLOATS

__all__ = ["CellResults", "Checkpoint", "build_dataset", "check_writable", "sweep_key",
           "to_csv", "write_netcdf"]

DEPENDENCIES = ("numpy", "numba", "scipy", "xarray", "netCDF4", "dask", "distributed",
                "PyYAML", "pydantic", "pint")
NOT_COMPUTED = "not computed"
PHYSICS_SOURCES = ("model.py", "contact.py", "kernel.py", "params.py")


def identity_config(resolved: dict) -> dict:
    """The part of a resolved config that decides the numbers (no output, execution)."""
    return {k: v for k, v in resolved.items()
            if k not in ("output", "execution", "store_profiles")}


def sweep_key(resolved: dict, profiles) -> str:
    """SHA-256 of the identity config (YAML), the profile checksums, the version and the
    model's source (:func:`physics_digest`).

    Parameters
    ----------
    resolved : dict
        :meth:`SweepConfig.resolved`.
    profiles : list of SweepProfile

    Returns
    -------
    str
        Hexadecimal digest; equal keys mean equal results.
    """
    h = hashlib.sha256()
    h.update(yaml.safe_dump(identity_config(resolved), sort_keys=True).encode())
    for sp in profiles:
        h.update(f"{sp.set}/{sp.profile.name}:{sp.profile.sha256}\n".encode())
    h.update(f"rrm_fast {__version__}".encode())
    h.update(physics_digest().encode())
    return h.hexdigest()


def physics_digest() -> str:
    """SHA-256 of the model's source files: a development checkout changes the numbers
    without changing ``__version__``, and a checkpoint must not mix two kernels."""
    import rrm_fast

    h = hashlib.sha256()
    root = Path(rrm_fast.__file__).parent
    for name in PHYSICS_SOURCES:
        path = root / name
        if path.exists():
            h.update(path.read_bytes())
    return h.hexdigest()


def check_writable(path: Path) -> None:
    """Raise ConfigError now if the output file (and its .parts directory) cannot be made."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"output {str(path)!r} is a directory: give a file name such as "
                          f"{str(path / 'grid.nc')!r}.")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent, prefix=f".{path.name}.",
                                         suffix=".probe"):
            pass
    except OSError as exc:
        raise ConfigError(f"the output {str(path)!r} cannot be written ({exc.strerror or exc}): "
                          "choose a writable directory with 'output:' or --output.") from None
    if path.exists() and not os.access(path, os.W_OK):
        raise ConfigError(f"the output {str(path)!r} exists and is not writable: remove it or "
                          "choose another path with 'output:' or --output.")


class CellResults:
    """Result arrays over every cell, filled task by task (``done`` marks filled cells)."""

    def __init__(self, n_cells: int, n_mu: int):
        self.n_cells, self.n_mu = n_cells, n_mu
        self.arrays = {k: np.full((n_cells, n_mu), np.nan) for k in MU_FLOATS}
        self.arrays["locked_steps"] = np.full((n_cells, n_mu), -1, dtype=np.int64)
        self.arrays["status"] = np.full((n_cells, n_mu), metadata.STATUS_FAILED,
                                        dtype=np.int8)
        self.arrays.update({k: np.full(n_cells, np.nan) for k in CELL_FLOATS})
        self.arrays.update({k: np.full(n_cells, -1, dtype=np.int64) for k in CELL_INTS})
        self.error = np.full(n_cells, NOT_COMPUTED, dtype=object)
        self.error_type = np.full(n_cells, "", dtype=object)
        self.warning = np.full(n_cells, "", dtype=object)
        self.done = np.zeros(n_cells, dtype=bool)

    def fill(self, result: dict) -> None:
        """Store one task's results (a :func:`compute_cells` dict or a loaded shard)."""
        cells = np.asarray(result["cells"], dtype=np.int64)
        for k, a in self.arrays.items():
            a[cells] = result[k]
        self.error[cells] = [str(e) for e in result["error"]]
        self.error_type[cells] = [str(e) for e in result.get("error_type", [""] * len(cells))]
        self.warning[cells] = [str(w) for w in result["warning"]]
        self.done[cells] = True

    def fail(self, cells, message: str, kind: str = "TaskError") -> None:
        """Mark cells whose task itself died (not checkpointed: a rerun retries them)."""
        self.error[np.asarray(cells)] = message
        self.error_type[np.asarray(cells)] = kind

    @property
    def failed(self) -> np.ndarray:
        """Cells that raised or never ran."""
        return self.error != ""


class Checkpoint:
    """The ``<output>.parts/`` directory of one sweep.

    Parameters
    ----------
    output : pathlib.Path
        The final NetCDF file; the shards live next to it.
    key : str
        :func:`sweep_key` of the sweep.
    """

    def __init__(self, output: Path, key: str):
        self.output = Path(output)
        self.dir = self.output.with_name(self.output.name + ".parts")
        self.key = key

    @property
    def manifest(self) -> Path:
        return self.dir / "manifest.json"

    def open(self, fresh: bool = False) -> list[dict]:
        """Create or reopen the directory; return the shards already there.

        Raises
        ------
        rrm_fast.errors.ConfigError
            The directory holds results of another config, other inputs or another
            version (and ``fresh`` is False). One without results is started afresh.
        """
        if self.dir.exists() and (fresh or not any(self.dir.glob("cells-*.npz"))):
            shutil.rmtree(self.dir)  # asked to, or it holds no finished work to protect
        if self.dir.exists():
            try:
                found = json.loads(self.manifest.read_text()).get("key")
            except (OSError, ValueError):
                found = None
            if found != self.key:
                raise ConfigError(
                    f"the checkpoint {str(self.dir)!r} was written by a different sweep "
                    f"(key {str(found)[:12]}..., this one {self.key[:12]}...: the config, the "
                    "profiles or the rrm_fast version changed). Rerun with --fresh (or "
                    "fresh=True) to discard it, or choose another output."
                )
            return self._load()
        self.dir.mkdir(parents=True)
        self._atomic_write(self.manifest, json.dumps(
            {"key": self.key, "rrm_fast": __version__,
             "created": datetime.datetime.now(datetime.timezone.utc).isoformat()}).encode())
        return []

    def _load(self) -> list[dict]:
        shards = []
        for path in sorted(self.dir.glob("cells-*.npz")):
            try:
                with np.load(path, allow_pickle=False) as data:
                    shards.append({k: data[k] for k in data.files})
            except (OSError, ValueError, EOFError):  # unreadable: recompute its cells
                path.unlink(missing_ok=True)
        return shards

    def save(self, result: dict) -> Path:
        """Write one task's results as a shard, atomically."""
        cells = result["cells"]
        path = self.dir / f"cells-{int(cells[0]):09d}-{int(cells[-1]):09d}.npz"
        tmp = self.dir / f".tmp-{uuid.uuid4().hex}.npz"
        with open(tmp, "wb") as f:
            np.savez(f, **{k: np.asarray(v) for k, v in result.items()})
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
        return path

    def remove(self) -> None:
        """Delete the directory (after the final file is written)."""
        shutil.rmtree(self.dir, ignore_errors=True)

    @staticmethod
    def _atomic_write(path: Path, data: bytes) -> None:
        tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}")
        tmp.write_bytes(data)
        os.replace(tmp, path)


def _versions() -> str:
    out = []
    for name in DEPENDENCIES:
        try:
            out.append(f"{name} {importlib_metadata.version(name)}")
        except importlib_metadata.PackageNotFoundError:
            pass
    return "; ".join(out)


def _texture(sp) -> dict:
    """ISO texture measures of a sweep profile, with a note where MPD is undefined."""
    from rrm_fast.profiles import texture_measures

    nan = {"mpd": np.nan, "etd": np.nan, "rsk": np.nan, "rms_slope": np.nan}
    try:
        t = texture_measures(sp.profile, spike_alpha=sp.spike_alpha)
    except RRMError as exc:  # too short for an ISO segment, flat, ...: say why
        return {**nan, "texture_note": f"texture measures undefined: {exc}"}
    note = ""
    if not np.isfinite(t.mpd):
        note = (f"MPD undefined: none of its {t.n_segments} segments of 100 mm is valid "
                f"(spike ratio {100 * t.spike_fraction:.1f} %, dropout ratio "
                f"{100 * t.dropout_fraction:.1f} %; a segment needs <= 5 % and <= 10 %); "
                f"spike_alpha = {sp.spike_alpha} may be too strict for this texture "
                "(chipseal: 6)")
    return {"mpd": t.mpd, "etd": t.etd, "rsk": t.rsk, "rms_slope": t.rms_slope,
            "texture_note": note}


def _coord_value(name, value):
    from rrm_fast.params import PARAMETERS

    if value is None:  # a nullable parameter left to the model
        return np.float64(np.nan)
    if PARAMETERS[name].unit is None:
        return np.array(value, dtype=object)
    return np.float64(value)


def build_dataset(grid, results: CellResults, *, resolved: dict, key: str, source: str,
                  store_profiles: bool = True):
    """The annotated Crr Dataset of a finished sweep.

    Parameters
    ----------
    grid : Grid
    results : CellResults
    resolved : dict
        The resolved config, stored as YAML in the attribute ``config``.
    key : str
        :func:`sweep_key`, stored as ``config_hash``.
    source : str
        The config file, for ``history``.
    store_profiles : bool
        Store the cleaned heights ``z(profile, sample)``.

    Returns
    -------
    xarray.Dataset
    """
    import xarray as xr

    from rrm_fast.params import PARAMETERS

    dims, shape = grid.dims, grid.shape
    mu_dims = dims + (("mu_loc",) if grid.mu is not None else ())
    mu_shape = shape + ((grid.n_mu,) if grid.mu is not None else ())
    a = results.arrays
    data = {}
    for k in MU_FLOATS + ("locked_steps",):
        data[k] = (mu_dims, a[k].reshape(mu_shape))
    status = a["status"].copy()
    status[results.failed] = metadata.STATUS_FAILED
    data["status"] = (mu_dims, status.reshape(mu_shape))
    for k in CELL_FLOATS + CELL_INTS:
        data[k] = (dims, a[k].reshape(shape))
    data["error"] = (dims, results.error.astype(str).reshape(shape))
    data["error_type"] = (dims, results.error_type.astype(str).reshape(shape))

    profiles = [sp.profile for sp in grid.profiles]
    coords = {"profile": ("profile", np.array([p.name for p in profiles], dtype=object))}
    for axis in grid.axes:
        if axis.dim == "point":
            coords["point"] = ("point", np.arange(len(axis)))
            for name, values in axis.params.items():
                coords[name] = ("point", np.array(values, dtype=object if
                                                  PARAMETERS[name].unit is None else float))
        else:
            values = axis.params[axis.dim]
            coords[axis.dim] = (axis.dim, np.array(
                values, dtype=object if PARAMETERS[axis.dim].unit is None else float))
    if grid.mu is not None:
        coords["mu_loc"] = ("mu_loc", np.array(grid.mu, dtype=float))
    for name, value in grid.fixed.items():
        coords[name] = ((), _coord_value(name, value))

    tex = [_texture(sp) for sp in grid.profiles]
    for k in ("mpd", "etd", "rsk", "rms_slope"):
        data[k] = ("profile", np.array([t[k] for t in tex], dtype=float))
    data["texture_note"] = ("profile", np.array([t["texture_note"] for t in tex], dtype=object))
    data["profile_set"] = ("profile", np.array([sp.set for sp in grid.profiles], dtype=object))
    data["dx"] = ("profile", np.array([p.dx for p in profiles]))
    data["length"] = ("profile", np.array([p.length for p in profiles]))
    data["sha256"] = ("profile", np.array([p.sha256 for p in profiles], dtype=object))
    data["n_samples"] = ("profile", np.array([p.z.size for p in profiles], dtype=np.int64))
    if store_profiles:
        n = max(p.z.size for p in profiles)
        z = np.full((len(profiles), n), np.nan)
        for i, p in enumerate(profiles):
            z[i, : p.z.size] = p.z
        data["z"] = (("profile", "sample"), z)

    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    ds = xr.Dataset(data, coords=coords, attrs={
        "Conventions": "CF-1.10",
        "title": "rrm_fast sweep: rolling resistance coefficient over a parameter grid",
        "history": f"{now}: python -m rrm_fast.sweep {source} (rrm_fast {__version__})",
        "source": f"rrm_fast {__version__}, Rolling Resistance Model of Kane, Riahi and Do "
                  "(Coatings 2021, 11, 538)",
        "rrm_fast_version": __version__,
        "dependency_versions": _versions(),
        "config": yaml.safe_dump(resolved, sort_keys=False),
        "config_hash": key,
        "profile_checksums": "; ".join(f"{p.name} {p.sha256}" for p in profiles),
    })
    metadata.annotate(ds, with_failed=True)
    for k in ("locked_steps", "half_slots", "n_avg"):
        ds[k].attrs["comment"] = "-1 where the cell failed"
    for name, value in grid.fixed.items():
        if value is None:
            ds[name].attrs["comment"] = "NaN: not given; the model computes it (see MODEL.md)"
    return ds


def write_netcdf(ds, path) -> Path:
    """Write ``ds`` to ``path`` (NetCDF4) atomically: a temporary file, then os.replace."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    encoding = {name: {"dtype": str} for name, var in ds.variables.items()
                if var.dtype.kind in "OU"}
    try:
        ds.to_netcdf(tmp, engine="netcdf4", encoding=encoding)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def to_csv(ds, path) -> Path:
    """Write the result as CSV: one row per cell and mu_loc, every per-cell variable.

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep result (as returned by :func:`rrm_fast.sweep.run` or opened from its file).
    path : str or os.PathLike

    Returns
    -------
    pathlib.Path
    """
    path = Path(path)
    keep = [v for v in ds.data_vars if "sample" not in ds[v].dims]
    frame = ds[keep].drop_vars([c for c in ds.coords if ds[c].ndim == 0]).to_dataframe()
    for c in ds.coords:
        if ds[c].ndim == 0:
            frame[c] = ds[c].values.item()
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    frame.to_csv(tmp)
    os.replace(tmp, path)
    return path

