"""Storage of a sweep: checkpoint shards while it runs, one NetCDF file at the end.

Finished work is never lost: every task's results are written by the client, as they
arrive, to a shard ``<output>.parts/cells-<first>-<last>-<key16>.npz`` (a temporary file,
then ``os.replace``). The directory's ``manifest.json`` holds the sweep's key (a hash of
the resolved config, the profile checksums and the package version); a rerun with the same
key loads the shards and computes only the missing cells, a different key is refused
unless ``fresh``. :func:`build_dataset` turns the cell results into the annotated Crr
Dataset (units and long names from :mod:`rrm_fast.metadata`), :func:`write_netcdf` writes
it atomically, :func:`to_csv` flattens it to one row per cell.

Faults: one run at a time owns an output (:class:`OutputLock`, an advisory ``flock`` on
``.<name>.lock`` next to it, with the holder's pid; the kernel drops it when the holder
dies, so a stale lock is simply taken over). Each shard carries the sweep key twice, in its
name and inside, and a shard of another key is never loaded. A shard that cannot be read
(truncated, a flipped bit: the zip CRC catches it) is reported and its cells computed
again. A write that fails (disk full, read-only) raises :class:`StorageError` naming the
path, the OS reason and the free space, and leaves no temporary file.
"""

from __future__ import annotations

import contextlib
import datetime
import errno
import hashlib
import json
import os
import re
import shutil
import socket
import tempfile
import uuid
from importlib import metadata as importlib_metadata
from pathlib import Path

import numpy as np
import yaml

from rrm_fast import __version__, metadata
from rrm_fast.errors import ConfigError, RRMError
from rrm_fast.profiles import naming

from .grid import (CELL_FLOATS, CELL_INTS, HEATING_FLOATS, HEATING_INTS, MU_FLOATS,
                   ROW_FLOATS, ROW_MU_FLOATS)

__all__ = ["CellResults", "Checkpoint", "OutputBusyError", "OutputLock", "StorageError",
           "build_dataset", "check_writable", "sweep_key", "to_csv", "write_netcdf"]

DEPENDENCIES = ("numpy", "numba", "scipy", "xarray", "netCDF4", "dask", "distributed",
                "PyYAML", "pydantic", "pint")
NOT_COMPUTED = "not computed"
PHYSICS_SOURCES = ("model.py", "contact.py", "kernel.py", "params.py")
AREAL_SOURCES = ("areal.py",)  # in the key of sweeps with areal profiles
HEATING_SOURCES = ("heating.py",)  # in the key of self-heating sweeps
KEY_TAG = 16  # hex digits of the sweep key in a shard's name
SHARD_FIELDS = ("cells", "locked_steps", "status", "error", "warning", *MU_FLOATS,
                *CELL_FLOATS, *CELL_INTS)


class StorageError(RRMError):
    """The output, its checkpoint or its lock cannot be written (disk full, read-only, ...).

    The message names the path, the operating system's reason and the free space on that
    disk; whatever was saved before stays (the command line exits 4).
    """


class OutputBusyError(RRMError):
    """Another live run holds the output's lock (the command line exits 5)."""


def os_reason(exc: BaseException) -> str:
    """``"No space left on device (ENOSPC)"`` for an OSError, the text of anything else."""
    code = getattr(exc, "errno", None)
    if isinstance(exc, OSError) and code:
        name = errno.errorcode.get(code, str(code))
        return f"{exc.strerror or os.strerror(code)} ({name})"
    text = " ".join(str(exc).split())
    return text[:200] or type(exc).__name__


def free_space(path) -> str:
    """A clause on the free space of the disk holding ``path`` ("" if it cannot be told)."""
    path = Path(path)
    while not path.exists() and path != path.parent:
        path = path.parent
    try:
        free = shutil.disk_usage(path).free
    except OSError:
        return ""
    full = " (the disk is full)" if free < 1 << 20 else ""
    return f"; {_bytes(free)} free on the disk holding {str(path)!r}{full}"


def _bytes(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if n < 1000 or unit == "TB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000.0
    return f"{n:.1f} TB"  # pragma: no cover


def identity_config(resolved: dict) -> dict:
    """The part of a resolved config that decides the numbers (no output, execution).

    ``preset`` is left out too: the values it filled are in their sections.
    """
    return {k: v for k, v in resolved.items()
            if k not in ("output", "execution", "store_profiles", "preset")}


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
    h.update(_profile_lines(profiles).encode())
    h.update(_version_text(profiles, _heats(resolved)).encode())
    return h.hexdigest()


def _heats(resolved: dict) -> bool:
    """Whether the resolved config solves the self-heating balance (rubber.self_heating)."""
    return bool((resolved.get("rubber") or {}).get("self_heating"))


def _profile_lines(profiles) -> str:
    return "".join(f"{sp.set}/{sp.profile.name}:{sp.profile.sha256}\n" for sp in profiles)


def _version_text(profiles, heating: bool = False) -> str:
    """The version and the model's source digest (the areal model's too, for areal
    profiles: a sweep of lines keeps its key when only the areal model changes; the heat
    balance's, with self-heating)."""
    text = f"rrm_fast {__version__}" + physics_digest()
    if any(sp.areal for sp in profiles):
        text += physics_digest(AREAL_SOURCES)
    if heating:
        text += physics_digest(HEATING_SOURCES)
    return text


# What a checkpoint key mismatch names: each top-level section of the identity config,
# the profiles' heights and the package (version and model source).
HEIGHTS_SECTION, VERSION_SECTION = "profile heights", "rrm_fast version"


def section_hashes(resolved: dict, profiles) -> dict:
    """SHA-256 of each part of :func:`sweep_key`'s input, by name.

    The top-level sections of the identity config (``model``, ``tire``, ``rubber``,
    ``tread``, ``profiles``, ``sweep``, ``points``), the profiles' heights (their names
    and checksums) and the rrm_fast version with its model source: stored in the
    checkpoint's manifest and the result file, so a mismatch can say what changed.
    """
    def digest(text):
        return hashlib.sha256(text.encode()).hexdigest()

    out = {k: digest(yaml.safe_dump(v, sort_keys=True))
           for k, v in identity_config(resolved).items()}
    out[HEIGHTS_SECTION] = digest(_profile_lines(profiles))
    out[VERSION_SECTION] = digest(_version_text(profiles, _heats(resolved)))
    return out


def changed_sections(theirs, ours) -> list:
    """The names of the sections whose hashes differ (in ``ours``' order, then theirs)."""
    if not isinstance(theirs, dict) or not theirs or not ours:
        return []
    names = list(ours) + [k for k in theirs if k not in ours]
    return [k for k in names if theirs.get(k) != ours.get(k)]


def physics_digest(sources=PHYSICS_SOURCES) -> str:
    """SHA-256 of the model's source files: a development checkout changes the numbers
    without changing ``__version__``, and a checkpoint must not mix two kernels."""
    import rrm_fast

    h = hashlib.sha256()
    root = Path(rrm_fast.__file__).parent
    for name in sources:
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


def foreign_output(path: Path, key: str, sections: dict | None = None) -> str | None:
    """Why the existing file ``path`` is not this sweep's own result; None if it is.

    None when there is no file, or when its ``config_hash`` is ``key`` (the same config
    rerun over its own output). Otherwise a clause naming the file and, when the file
    holds section hashes, the sections that changed.
    """
    path = Path(path)
    if not path.exists():
        return None
    try:
        import netCDF4

        with netCDF4.Dataset(path) as nc:
            attrs = {k: nc.getncattr(k) for k in ("config_hash", "config_sections")
                     if k in nc.ncattrs()}
    except Exception:  # not a NetCDF file, unreadable: not a result of this sweep
        return (f"the output {str(path)!r} exists and is not a sweep result (it cannot be "
                "read as NetCDF)")
    found = str(attrs.get("config_hash", ""))
    if found == key:
        return None
    if not found:
        return f"the output {str(path)!r} exists and is not a sweep result (no config_hash)"
    try:
        theirs = json.loads(str(attrs.get("config_sections", "{}")))
    except ValueError:
        theirs = {}
    changed = changed_sections(theirs, sections or {})
    return (f"the output {str(path)!r} exists and was written by another config ("
            + (f"{', '.join(changed)} changed; " if changed else "")
            + f"its config_hash {found[:12]}..., this sweep's {key[:12]}...)")


def check_output(path: Path, key: str, sections: dict | None = None) -> None:
    """Raise ConfigError if ``path`` exists and is not this sweep's result (see
    :func:`foreign_output`); the caller skips it with ``overwrite`` or ``fresh``."""
    why = foreign_output(path, key, sections)
    if why is not None:
        raise ConfigError(f"{why}: " + naming.choose(
            "pass overwrite=True to replace it, or fresh=True, or choose another output "
            "with output=.",
            cli="pass --overwrite to replace it, or --fresh, or choose another output with "
                "--output."))


def _discard_hint() -> str:
    """How to discard a checkpoint, worded for the interface the message reaches."""
    return naming.choose("Rerun with fresh=True to discard it, or choose another output.",
                         cli="Rerun with --fresh to discard it, or choose another output "
                             "with --output.")


class CellResults:
    """Result arrays over every cell, filled task by task (``done`` marks filled cells).

    With ``n_rows`` > 0 (a grid with areal profiles) also ``rows``: ``crr_row`` (cell,
    row, mu) and ``load_row`` (cell, row), NaN where a profile has fewer rows. With
    ``heating`` (a self-heating sweep) also ``heating``: the balance's results per cell.
    """

    def __init__(self, n_cells: int, n_mu: int, n_rows: int = 0, heating: bool = False):
        self.n_cells, self.n_mu, self.n_rows = n_cells, n_mu, n_rows
        self.heating = ({k: np.full(n_cells, np.nan) for k in HEATING_FLOATS}
                        | {k: np.full(n_cells, -1, dtype=np.int64) for k in HEATING_INTS}
                        if heating else {})
        self.rows = ({k: np.full((n_cells, n_rows, n_mu), np.nan) for k in ROW_MU_FLOATS}
                     | {k: np.full((n_cells, n_rows), np.nan) for k in ROW_FLOATS}
                     if n_rows else {})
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
        for k, a in self.rows.items():
            if k in result:  # a profile's rows; the rest stay NaN
                a[cells, :result[k].shape[1]] = result[k]
        for k, a in self.heating.items():
            if k in result:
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


class OutputLock:
    """The advisory lock of one output: only one run writes an output at a time.

    The lock is ``flock`` on ``.<name>.lock`` next to the output; the file holds the
    holder's pid, host and start time for the message a second run gets. The kernel
    releases a flock when its process dies (kill -9 included), so a lock left by a dead
    run is taken over; on a file system without flock, a lock whose holder is not a live
    process of this host is taken over.

    Parameters
    ----------
    output : pathlib.Path
        The final NetCDF file.
    """

    def __init__(self, output: Path):
        self.output = Path(output)
        self.path = self.output.with_name(f".{self.output.name}.lock")
        self._fd = None

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()

    @property
    def held(self) -> bool:
        return self._fd is not None

    def acquire(self) -> "OutputLock":
        """Take the lock, or raise :class:`OutputBusyError` naming the holder."""
        import fcntl

        for _ in range(20):  # the file can be unlinked by a finishing holder in between
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise StorageError(f"cannot create the lock file {str(self.path)!r}: "
                                   f"{os_reason(exc)}{free_space(self.path)}.") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _read_holder(fd)
                os.close(fd)
                raise OutputBusyError(self._busy(holder)) from None
            except OSError as exc:  # no flock here (some network file systems)
                if exc.errno not in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS,
                                     errno.EINVAL):
                    os.close(fd)
                    raise StorageError(f"cannot lock {str(self.path)!r}: "
                                       f"{os_reason(exc)}.") from None
                holder = _read_holder(fd)
                if _alive(holder):
                    os.close(fd)
                    raise OutputBusyError(self._busy(holder)) from None
            try:
                same = os.path.samestat(os.fstat(fd), os.stat(self.path))
            except FileNotFoundError:
                same = False
            if not same:
                os.close(fd)
                continue
            me = {"pid": os.getpid(), "host": socket.gethostname(),
                  "started": datetime.datetime.now(datetime.timezone.utc).isoformat(
                      timespec="seconds")}
            try:
                os.ftruncate(fd, 0)
                os.pwrite(fd, json.dumps(me).encode(), 0)
            except OSError as exc:
                os.close(fd)
                raise StorageError(f"cannot write the lock file {str(self.path)!r}: "
                                   f"{os_reason(exc)}{free_space(self.path)}.") from None
            self._fd = fd
            return self
        raise OutputBusyError(f"the lock {str(self.path)!r} of the output keeps changing "
                              "hands: another run is starting on it; retry later.")

    def release(self) -> None:
        """Drop the lock and remove its file (idempotent)."""
        fd, self._fd = self._fd, None
        if fd is None:
            return
        try:
            if os.path.samestat(os.fstat(fd), os.stat(self.path)):
                os.unlink(self.path)  # while held: nobody else can be using this file
        except OSError:
            pass
        os.close(fd)  # releases the flock

    def _busy(self, holder: dict) -> str:
        who = (f"pid {holder.get('pid', '?')} on {holder.get('host', '?')}, started "
               f"{holder.get('started', '?')}" if holder else "a process that has not "
               "written its pid yet")
        return (f"the output {str(self.output)!r} is being written by another sweep ({who}; "
                f"its lock is {str(self.path)!r}): wait for that run to finish, or choose "
                "another output with --output. A lock left by a process that has died is "
                "taken over by the next run.")


def _read_holder(fd) -> dict:
    try:
        data = json.loads(os.pread(fd, 4096, 0).decode() or "{}")
        return data if isinstance(data, dict) else {}
    except (OSError, ValueError):
        return {}


def _alive(holder: dict) -> bool:
    """Whether the lock's holder is a live process (of this host: others cannot be told)."""
    if not holder:
        return False
    if holder.get("host") != socket.gethostname():
        return True
    pid = holder.get("pid")
    if not isinstance(pid, int) or pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class Checkpoint:
    """The ``<output>.parts/`` directory of one sweep.

    Parameters
    ----------
    output : pathlib.Path
        The final NetCDF file; the shards live next to it.
    key : str
        :func:`sweep_key` of the sweep.
    sections : dict, optional
        :func:`section_hashes` of the sweep, kept in the manifest so that a later sweep
        with another key can say which sections changed.

    Attributes
    ----------
    problems : list of str
        What :meth:`open` found and repaired (unreadable shards, shards of another key,
        an unreadable manifest), for the run's report.
    saved_cells : int
        Cells in the shards on disk: those :meth:`open` loaded plus those :meth:`save`
        wrote since (for the resume message: a shard counts once its file is in place,
        also when a Ctrl-C came between its rename and the end of :meth:`save`).
    """

    def __init__(self, output: Path, key: str, sections: dict | None = None):
        self.output = Path(output)
        self.dir = self.output.with_name(self.output.name + ".parts")
        self.key = key
        self.sections = dict(sections or {})
        self.problems: list[str] = []
        self._cells_of: dict[Path, int] = {}  # shard -> cells, from before it is written

    @property
    def saved_cells(self) -> int:
        return sum(n for path, n in self._cells_of.items() if path.exists())

    @property
    def manifest(self) -> Path:
        return self.dir / "manifest.json"

    @property
    def has_results(self) -> bool:
        """Whether the directory holds finished cells (shards) of some sweep."""
        return self.dir.is_dir() and any(self.dir.glob("cells-*.npz"))

    def shard_path(self, cells) -> Path:
        """Where the shard of ``cells`` goes: its range and this sweep's key in the name."""
        return self.dir / (f"cells-{int(cells[0]):09d}-{int(cells[-1]):09d}-"
                           f"{self.key[:KEY_TAG]}.npz")

    def open(self, fresh: bool = False, n_cells: int | None = None,
             n_mu: int | None = None) -> list[dict]:
        """Create or reopen the directory; return the shards of this sweep already there.

        Call it holding the output's :class:`OutputLock`: the manifest is written before
        the first shard and replaced only when no live run owns the directory.

        Parameters
        ----------
        fresh : bool
            Discard whatever is there.
        n_cells, n_mu : int, optional
            The grid's cells and mu_loc values: a shard that does not fit them is
            reported (in :attr:`problems`) and dropped, like an unreadable one.

        Raises
        ------
        rrm_fast.errors.ConfigError
            The directory holds results of another config, other inputs or another
            version (and ``fresh`` is False). One without results is started afresh.
        StorageError
            The directory or its manifest cannot be written.
        """
        self.problems = []
        self._cells_of = {}
        try:
            if self.dir.exists() and (fresh or not any(self.dir.glob("cells-*.npz"))):
                shutil.rmtree(self.dir)  # asked to, or it holds no finished work to protect
            if self.dir.exists():
                return self._reopen(n_cells, n_mu)
            self.dir.mkdir(parents=True)
            self._write_manifest()
        except OSError as exc:
            raise StorageError(f"cannot prepare the checkpoint directory {str(self.dir)!r}: "
                               f"{os_reason(exc)}{free_space(self.dir)}.") from None
        return []

    def _reopen(self, n_cells, n_mu) -> list[dict]:
        found, why = self._manifest_key()
        shards = sorted(self.dir.glob("cells-*.npz"))
        if found is None:  # garbled or missing: the shards' own keys decide
            ours = [p for p in shards if _tag(p) == self.key[:KEY_TAG]]
            if not ours:
                raise ConfigError(
                    f"the checkpoint {str(self.dir)!r} has an unreadable manifest.json "
                    f"({why}) and none of its {len(shards)} shard(s) carries this sweep's key "
                    f"({self.key[:12]}...): it was written by another sweep or is damaged. "
                    + _discard_hint())
            self._write_manifest()
            self.problems.append(f"the checkpoint's manifest.json was unreadable ({why}); "
                                 "rebuilt it from the shards, which carry this sweep's key")
        elif found != self.key:
            raise ConfigError(
                f"the checkpoint {str(self.dir)!r} was written by a different sweep "
                f"({self._mismatch(found)}). " + _discard_hint()
            )
        for tmp in self.dir.glob(".tmp-*.npz"):  # a run killed while saving
            tmp.unlink(missing_ok=True)
        return self._load(shards, n_cells, n_mu)

    def _mismatch(self, found) -> str:
        """What differs between the manifest's sweep (key ``found``) and this one."""
        changed = changed_sections(self._manifest_sections(), self.sections)
        return (f"{', '.join(changed)} changed; key {str(found)[:12]}..., this one "
                f"{self.key[:12]}..." if changed else
                f"key {str(found)[:12]}..., this one {self.key[:12]}...: the config, the "
                "profiles or the rrm_fast version changed")

    def inspect(self) -> tuple[str, str] | None:
        """What a run would find here, without changing anything (for ``--dry-run``).

        Returns
        -------
        (state, text) or None
            None when there is no finished work; else ``state`` is ``"ours"`` (a run
            resumes it), ``"other"`` (written by a different sweep: refused unless
            fresh) or ``"unreadable"`` (a manifest that cannot be read: the shards' keys
            decide), and ``text`` a clause naming the directory and what it holds.
        """
        if not self.has_results:
            return None
        shards = sorted(self.dir.glob("cells-*.npz"))
        ours = [p for p in shards if _tag(p) == self.key[:KEY_TAG]]
        where = f"the checkpoint {str(self.dir)!r}"
        found, why = self._manifest_key()
        if found is None:
            if ours:
                return "ours", (f"{where} holds {len(ours)} finished task(s) of this sweep "
                                f"(its manifest.json is unreadable: {why}; rebuilt on resume)")
            return "other", (f"{where} has an unreadable manifest.json ({why}) and none of "
                             f"its {len(shards)} shard(s) carries this sweep's key")
        if found != self.key:
            return "other", (f"{where} holds {len(shards)} finished task(s) of a different "
                             f"sweep ({self._mismatch(found)})")
        return "ours", f"{where} holds {len(ours)} finished task(s) of this sweep"

    def _manifest_key(self):
        """(the manifest's key, None) or (None, why it cannot be read)."""
        try:
            data = json.loads(self.manifest.read_text())
        except FileNotFoundError:
            return None, "it is missing"
        except (OSError, ValueError) as exc:
            return None, f"{type(exc).__name__}: {os_reason(exc)[:80]}"
        key = data.get("key") if isinstance(data, dict) else None
        if not isinstance(key, str) or not key:
            return None, "it holds no key"
        return key, None

    def _manifest_sections(self) -> dict:
        """The manifest's section hashes ({} for a manifest written without them)."""
        try:
            data = json.loads(self.manifest.read_text())
        except (OSError, ValueError):
            return {}
        sections = data.get("sections") if isinstance(data, dict) else None
        return sections if isinstance(sections, dict) else {}

    def _write_manifest(self) -> None:
        self._atomic_write(self.manifest, json.dumps(
            {"key": self.key, "rrm_fast": __version__,
             "created": datetime.datetime.now(datetime.timezone.utc).isoformat(),
             **({"sections": self.sections} if self.sections else {})}).encode())

    def _load(self, paths, n_cells=None, n_mu=None) -> list[dict]:
        shards = []
        for path in paths:
            if _tag(path) != self.key[:KEY_TAG]:  # never load another sweep's results
                self.problems.append(f"removed the checkpoint shard {path.name}: it was "
                                     "written by another sweep (its key differs)")
                path.unlink(missing_ok=True)
                continue
            try:
                with np.load(path, allow_pickle=False) as data:
                    shard = {k: data[k] for k in data.files}
                _check_shard(shard, self.key, n_cells, n_mu)
            except Exception as exc:  # truncated, a flipped bit (zip CRC), foreign, ...
                self.problems.append(f"the checkpoint shard {path.name} is unreadable "
                                     f"({type(exc).__name__}: {os_reason(exc)[:120]}); its "
                                     "cells are computed again")
                path.unlink(missing_ok=True)
                continue
            shards.append(shard)
            self._cells_of[path] = shard["cells"].size
        return shards

    def save(self, result: dict) -> Path:
        """Write one task's results as a shard, atomically (StorageError if it cannot)."""
        path = self.shard_path(result["cells"])
        self._cells_of[path] = len(result["cells"])
        try:
            with replacing(path, self.dir / f".tmp-{uuid.uuid4().hex}.npz") as tmp, \
                    open(tmp, "wb") as f:
                np.savez(f, key=np.array(self.key),
                         **{k: np.asarray(v) for k, v in result.items()})
                f.flush()
                os.fsync(f.fileno())
        except OSError as exc:
            raise StorageError(f"cannot save finished cells in {str(self.dir)!r}: "
                               f"{os_reason(exc)}{free_space(self.dir)}.") from None
        return path

    def remove(self) -> None:
        """Delete the directory (after the final file is written)."""
        shutil.rmtree(self.dir, ignore_errors=True)

    @staticmethod
    def _atomic_write(path: Path, data: bytes) -> None:
        with replacing(path, path.with_name(f".{path.name}.{uuid.uuid4().hex}")) as tmp, \
                open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())


def _tag(path: Path) -> str:
    """The key tag in a shard's name (``""`` for a name without one)."""
    m = re.fullmatch(r"cells-\d+-\d+-([0-9a-f]+)\.npz", path.name)
    return m.group(1) if m else ""


def _check_shard(shard: dict, key: str, n_cells=None, n_mu=None) -> None:
    """Raise ValueError unless ``shard`` is a complete shard of ``key`` fitting the grid."""
    if str(shard.get("key", "")) != key:
        raise ValueError("the key inside the shard differs from its name")
    missing = [k for k in SHARD_FIELDS if k not in shard]
    if missing:
        raise ValueError(f"fields missing: {', '.join(missing)}")
    cells = shard["cells"]
    n = cells.size
    if cells.ndim != 1 or n == 0 or cells.dtype.kind not in "iu":
        raise ValueError("no cell list")
    if n_cells is not None and (cells.min() < 0 or cells.max() >= n_cells):
        raise ValueError(f"cells outside 0..{n_cells - 1}")
    for k in (*MU_FLOATS, "locked_steps", "status"):
        if shard[k].shape[0] != n or (n_mu is not None and shard[k].shape != (n, n_mu)):
            raise ValueError(f"{k} has the shape {shard[k].shape}")
    for k in (*CELL_FLOATS, *CELL_INTS, "error", "warning"):
        if shard[k].shape != (n,):
            raise ValueError(f"{k} has the shape {shard[k].shape}")
    for k in (*HEATING_FLOATS, *HEATING_INTS):  # self-heating sweeps
        if k in shard and shard[k].shape != (n,):
            raise ValueError(f"{k} has the shape {shard[k].shape}")
    for k in (*ROW_MU_FLOATS, *ROW_FLOATS):  # per-row results (sweeps from now on)
        if k in shard and (shard[k].ndim < 2 or shard[k].shape[0] != n):
            raise ValueError(f"{k} has the shape {shard[k].shape}")


def remove_stale_temporaries(output: Path) -> list[Path]:
    """Delete the temporary files a killed run left next to ``output``; return them.

    Only this output's own (``.<name>.<8 hex>.tmp`` of :func:`write_netcdf`); call it
    holding the output's lock.
    """
    output = Path(output)
    pattern = re.compile(rf"\.{re.escape(output.name)}\.[0-9a-f]{{8}}\.tmp")
    removed = []
    try:
        for path in output.parent.iterdir():
            if pattern.fullmatch(path.name):
                try:
                    path.unlink()
                    removed.append(path)
                except OSError:
                    pass
    except OSError:
        pass
    return removed


def _versions() -> str:
    out = []
    for name in DEPENDENCIES:
        try:
            out.append(f"{name} {importlib_metadata.version(name)}")
        except importlib_metadata.PackageNotFoundError:
            pass
    return "; ".join(out)


# per profile; Rq, Rsk, Rku and the RMS slope need no ISO segment: kept when MPD is NaN
TEXTURE = ("mpd", "etd", "rq", "rsk", "rku", "rms_slope", "mpd_spacing")


def _texture(sp) -> dict:
    """ISO texture measures of a sweep profile, with a note where MPD is undefined.

    At the entry's ``spacing`` (None: from the data). An areal strip's measures are the
    means over its rows (rows where a measure is undefined left out), its note the first
    row's that has one.
    """
    if not sp.areal:
        return _line_texture(sp.profile, sp)
    rows = [_line_texture(row, sp) for row in sp.profile.rows()]
    out = {}
    for k in TEXTURE:
        values = np.array([t[k] for t in rows], dtype=float)
        out[k] = float(values[np.isfinite(values)].mean()) if np.isfinite(values).any() \
            else np.nan
    notes = [t["texture_note"] for t in rows if t["texture_note"]]
    out["texture_note"] = (f"{len(notes)} of its {len(rows)} rows: {notes[0]}" if notes
                           else "")
    return out


def _line_texture(profile, sp) -> dict:
    from rrm_fast.profiles import naming, texture_measures

    nan = dict.fromkeys(TEXTURE, np.nan)
    try:
        with naming.interface("config"):  # its notes name the entry's keys (spacing: ...)
            t = texture_measures(profile, spacing=sp.spacing, spike_alpha=sp.spike_alpha)
    except RRMError as exc:  # too short for an ISO segment, flat, ...: say why
        return {**nan, "texture_note": f"texture measures undefined: {exc}"}
    # the texture module's note says why MPD is undefined and what to change (too short
    # for a segment, too many dropouts, spikes: spike_alpha, ...), or that its interval
    # is not ISO 13473-1's; a generic hint here would blame the wrong cause
    note = t.note
    if not np.isfinite(t.mpd) and not note:  # (it always says why; not to leave it blank)
        note = f"MPD undefined: 0 of {t.n_segments} ISO 13473-1 segments valid"
    return {"mpd": t.mpd, "etd": t.etd, "rq": t.rq, "rsk": t.rsk, "rku": t.rku,
            "rms_slope": t.rms_slope, "texture_note": note, "mpd_spacing": t.spacing}


def _cleaning_counts(profile) -> dict:
    """Points each cleaning step touched (an areal surface's from its report)."""
    counts = getattr(profile, "cleaning_counts", None)
    if counts is not None:
        return counts
    out = {}
    for step in getattr(profile, "report", ()):
        out[step.name] = out.get(step.name, 0) + int(step.touched)
    return out


def _coord_value(name, value):
    from rrm_fast.params import PARAMETERS

    if value is None:  # a nullable parameter left to the model
        return np.float64(np.nan)
    if PARAMETERS[name].unit is None:
        return np.array(value, dtype=object)
    return np.float64(value)


def build_dataset(grid, results: CellResults, *, resolved: dict, key: str, source: str,
                  store_profiles: bool = True, sections: dict | None = None):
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
        Store the cleaned heights ``z(profile, sample)`` (``z(profile, row, sample)``
        when the grid has areal profiles).
    sections : dict, optional
        :func:`section_hashes`, stored (JSON) as ``config_sections``.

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
        if k == "crr_dissipation" and not grid.audit:  # model.audit: false
            continue
        data[k] = (mu_dims, a[k].reshape(mu_shape))
    status = a["status"].copy()
    status[results.failed] = metadata.STATUS_FAILED
    data["status"] = (mu_dims, status.reshape(mu_shape))
    for k in CELL_FLOATS + CELL_INTS:
        data[k] = (dims, a[k].reshape(shape))
    data["error"] = (dims, results.error.astype(str).reshape(shape))
    data["error_type"] = (dims, results.error_type.astype(str).reshape(shape))
    data["warning"] = (dims, results.warning.astype(str).reshape(shape))
    for k, a in results.heating.items():  # rubber.self_heating: the balance of each cell
        data[k] = (dims, a.reshape(shape))
    rows = results.n_rows  # > 0: the grid has areal profiles
    for k, a in results.rows.items():
        tail = ((grid.n_mu,) if grid.mu is not None else ()) if k in ROW_MU_FLOATS else ()
        data[k] = (dims + ("row",) + (("mu_loc",) if tail else ()),
                   a.reshape(shape + (rows,) + tail))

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
    for k in TEXTURE:
        data[k] = ("profile", np.array([t[k] for t in tex], dtype=float))
    from rrm_fast.profiles import CLEANING_STEPS

    # what the cleaning did to each measured profile (0 for synthetic ones)
    data["cleaning_touched"] = (("profile", "cleaning_step"), np.array(
        [[_cleaning_counts(p).get(step, 0) for step in CLEANING_STEPS]
         for p in profiles], dtype=np.int64))
    coords["cleaning_step"] = ("cleaning_step", np.array(list(CLEANING_STEPS), dtype=object))
    data["texture_note"] = ("profile", np.array([t["texture_note"] for t in tex], dtype=object))
    data["profile_set"] = ("profile", np.array([sp.set for sp in grid.profiles], dtype=object))
    data["dx"] = ("profile", np.array([p.dx for p in profiles]))
    data["length"] = ("profile", np.array([p.length for p in profiles]))
    data["sha256"] = ("profile", np.array([p.sha256 for p in profiles], dtype=object))
    data["n_samples"] = ("profile", np.array([sp.n_samples for sp in grid.profiles],
                                             dtype=np.int64))
    if rows:
        data["n_rows"] = ("profile", np.array([sp.n_rows for sp in grid.profiles],
                                              dtype=np.int64))
        data["dy"] = ("profile", np.array([p.dy if sp.areal else np.nan
                                           for sp, p in zip(grid.profiles, profiles)]))
        coords["row"] = ("row", np.arange(rows))
    if store_profiles:  # areal strips: (profile, row, sample), a line in row 0
        n = max(sp.n_samples for sp in grid.profiles)
        z = np.full((len(profiles), rows, n) if rows else (len(profiles), n), np.nan)
        for i, sp in enumerate(grid.profiles):
            if rows:
                z[i, :sp.n_rows, :sp.n_samples] = np.atleast_2d(sp.profile.z)
            else:
                z[i, :sp.n_samples] = sp.profile.z
        data["z"] = (("profile", "row", "sample") if rows else ("profile", "sample"), z)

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
        "config_sections": json.dumps(sections or {}, sort_keys=True),
        "profile_checksums": "; ".join(f"{p.name} {p.sha256}" for p in profiles),
        # the rubber model (preset, Prony arms at T_ref, shift law): what C and tau mean
        **grid.rubber_attrs,
    })
    metadata.annotate(ds, with_failed=True)
    for k in ("locked_steps",) + CELL_INTS + tuple(
            k for k in HEATING_INTS if k in results.heating):
        ds[k].attrs["comment"] = "-1 where the cell failed"
    if results.heating:
        ds["tread_temperature"].attrs["comment"] = (
            "the steady tread temperature each cell ran at; the coordinate temperature is "
            "the ambient one (rubber.self_heating, MODEL.md Self-heating)")
    for k in results.rows:
        ds[k].attrs["comment"] = (
            "NaN where the profile has no such row (row >= n_rows: profiles have "
            "different numbers of rows) and where the cell failed; a line (1-D profile) "
            "is one row, row 0: all of crr and its mean load")
    if rows and "z" in ds:
        ds["z"].attrs["comment"] = "NaN-padded along row and sample; a line is row 0"
    for name, value in grid.fixed.items():
        if value is None:
            ds[name].attrs["comment"] = "NaN: not given; the model computes it (see MODEL.md)"
    return ds


@contextlib.contextmanager
def replacing(path: Path, tmp: Path):
    """Write ``tmp`` in the block; it then replaces ``path`` atomically (os.replace).

    The temporary file never outlives the block, whatever is raised in it; ``path`` is
    only ever the old file or the whole new one.
    """
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass


def _output_tmp(path: Path) -> Path:
    """The temporary name of a final file (a later run removes leftovers by this pattern)."""
    return path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")


def write_netcdf(ds, path) -> Path:
    """Write ``ds`` to ``path`` (NetCDF4) atomically: a temporary file, then os.replace.

    Raises
    ------
    StorageError
        The file cannot be written (disk full, read-only, ...); the temporary file is
        removed and an existing ``path`` is left as it was.
    """
    path = Path(path)
    encoding = {name: {"dtype": str} for name, var in ds.variables.items()
                if var.dtype.kind in "OU"}
    try:
        with replacing(path, _output_tmp(path)) as tmp:
            ds.to_netcdf(tmp, engine="netcdf4", encoding=encoding)
    except (OSError, RuntimeError) as exc:  # netCDF4 reports a full disk as "HDF error"
        raise StorageError(f"cannot write the result file {str(path)!r}: {os_reason(exc)}"
                           f"{free_space(path)}.") from None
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
    # one row per cell and mu_loc: the heights, the cleaning table and the per-row
    # results of areal profiles stay in the NetCDF
    keep = [v for v in ds.data_vars
            if not {"sample", "cleaning_step", "row"} & set(ds[v].dims)]
    drop = [c for c in ds.coords if ds[c].ndim == 0 or c in ("cleaning_step", "row")]
    frame = ds[keep].drop_vars(drop, errors="ignore").to_dataframe()
    for c in ds.coords:
        if ds[c].ndim == 0:
            frame[c] = ds[c].values.item()
    if not path.parent.is_dir():  # (the free space would not be the reason)
        raise StorageError(f"cannot write the CSV file {str(path)!r}: its directory "
                           f"{str(path.parent)!r} does not exist; create it or choose "
                           "another path.")
    try:
        with replacing(path, _output_tmp(path)) as tmp:
            frame.to_csv(tmp)
    except OSError as exc:
        raise StorageError(f"cannot write the CSV file {str(path)!r}: {os_reason(exc)}"
                           f"{free_space(path)}.") from None
    return path

