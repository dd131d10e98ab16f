"""Faults of the output and its checkpoint: locks, keys, corrupt shards, full disks.

- One run at a time owns an output: a second one exits 5 naming the holder's pid, and a
  lock left by a killed run is taken over.
- Two configs on one output can never mix: a shard carries its sweep's key (name and
  inside) and a shard of another key is never loaded, whatever the directory holds.
- A truncated or bit-flipped shard is reported and its cells computed again.
- A full or read-only disk is one paragraph and exit 4, with no temporary file left and
  the shards saved before kept; the rerun resumes.
"""

import copy
import errno
import os
import signal
import struct
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

import rrm_fast.sweep as sweep
from rrm_fast.errors import ConfigError
from rrm_fast.sweep import store
from rrm_fast.sweep.__main__ import main

from helpers import assert_in, assert_search, raises, squash

VALUES = ("crr", "crr_std", "locked_steps", "status", "crr_moment", "contact_fraction",
          "delta_mean", "half_slots", "n_avg", "error", "z")


def one_cell_tasks(config, output="grid.nc"):
    c = copy.deepcopy(config)
    c["output"] = output
    c["execution"]["task_seconds"] = 1e-6  # one cell per task: 12 shards
    return c


def write(tmp_path, config, name):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(config, sort_keys=False))
    return path


def same_values(a, b):
    for var in VALUES:
        np.testing.assert_array_equal(a[var].values, b[var].values, err_msg=var)


def reference(config, tmp_path, name):
    """The uninterrupted result of ``config`` in a file of its own."""
    return sweep.run(sweep.load_config(config, base_dir=tmp_path), output=tmp_path / name,
                     fresh=True)


def one_paragraph(err, start):
    assert "Traceback" not in err, err
    assert err.startswith(start), err
    assert "\n\n" not in err.strip()


# --- the lock -----------------------------------------------------------------------------

HOLD_LOCK = """
import sys, time
from pathlib import Path
from rrm_fast.sweep.store import OutputLock
lock = OutputLock(Path(sys.argv[1])).acquire()
print("locked", flush=True)
time.sleep(120)
"""


def test_a_live_lock_is_refused_naming_its_pid_and_a_dead_one_taken_over(
        small_config, tmp_path, capsys):
    c = one_cell_tasks(small_config)
    path = write(tmp_path, c, "a.yaml")
    holder = subprocess.Popen([sys.executable, "-c", HOLD_LOCK, str(tmp_path / "grid.nc")],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        assert main([str(path), "--quiet"]) == 5
        err = capsys.readouterr().err
        one_paragraph(err, "rrm_fast.sweep: output busy:")
        assert_in(err, f"is being written by another sweep (pid {holder.pid} on",
                  "wait for that run to finish", "--output")
        assert not (tmp_path / "grid.nc").exists()
        assert not (tmp_path / "grid.nc.parts").exists()  # nothing touched
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    lock = tmp_path / ".grid.nc.lock"
    assert lock.exists() and str(holder.pid) in lock.read_text()  # stale, from a dead pid
    assert main([str(path), "--quiet"]) == 0
    assert (tmp_path / "grid.nc").exists() and not lock.exists()


def captif_config(config, output):
    """Enough cells (60, one per task) that a run lasts a few seconds."""
    from rrm_fast.profiles import captif_paths

    c = copy.deepcopy(config)
    c["output"] = output
    c["profiles"] = [{"set": "captif", "files": str(
        captif_paths()["station_0"].parent / "station_*.dat"), "dx": 5.0e-5}]
    c["sweep"] = {"K": [1e8, 2e8, 3e8, 5e8], "C": {"start": 0, "stop": 4e4, "num": 5},
                  "mu_loc": [0.0, 1e-3]}
    c["execution"] = {"scheduler": "synchronous", "task_seconds": 1e-6}
    return c


def wait_for_shards(parts, n, proc, timeout=120):
    deadline = time.time() + timeout
    while len(list(parts.glob("cells-*.npz"))) < n:
        assert proc.poll() is None, "the sweep ended too early"
        assert time.time() < deadline
        time.sleep(0.01)


def test_the_same_config_twice_at_once(small_config, tmp_path, capsys):
    """The second run refuses (exit 5, the first's pid) and the first finishes intact."""
    c = captif_config(small_config, "busy.nc")
    path = write(tmp_path, c, "busy.yaml")
    first = subprocess.Popen([sys.executable, "-m", "rrm_fast.sweep", str(path), "--quiet"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wait_for_shards(tmp_path / "busy.nc.parts", 2, first)
    assert main([str(path), "--quiet"]) == 5
    assert_in(capsys.readouterr().err, f"(pid {first.pid} on")
    _, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    same_values(xr.open_dataset(tmp_path / "busy.nc"),
                reference(c, tmp_path, "busy-alone.nc"))


# --- keys: two configs on one output --------------------------------------------------------

KILLED_AFTER = """
import os, signal, sys
import rrm_fast.sweep as sweep
from rrm_fast.sweep import store

config, after = sys.argv[1], int(sys.argv[2])
save = store.Checkpoint.save


def save_then_die(self, result):
    path = save(self, result)
    if len(list(self.dir.glob("cells-*.npz"))) == after:
        os.kill(os.getpid(), signal.SIGKILL)
    return path


store.Checkpoint.save = save_then_die
sweep.run(config, quiet=True)
raise SystemExit("the sweep was not killed")
"""


def kill_after(path, n):
    proc = subprocess.run([sys.executable, "-c", KILLED_AFTER, str(path), str(n)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == -signal.SIGKILL, proc.stderr


def two_configs(small_config):
    a = one_cell_tasks(small_config)
    b = copy.deepcopy(a)
    b["rubber"]["C"] = 2.0e4
    b["sweep"]["C"] = {"start": 5.0e3, "stop": 2.0e4, "num": 2}  # same grid shape
    return a, b


def test_a_killed_sweep_of_another_config_is_never_resumed(small_config, tmp_path, capsys):
    a, b = two_configs(small_config)
    path_a, path_b = write(tmp_path, a, "a.yaml"), write(tmp_path, b, "b.yaml")
    kill_after(path_a, 3)
    assert main([str(path_b), "--quiet"]) == 2
    assert_in(capsys.readouterr().err, "was written by a different sweep", "--fresh")
    assert len(list((tmp_path / "grid.nc.parts").glob("cells-*.npz"))) == 3  # A's, kept
    assert main([str(path_b), "--quiet", "--fresh"]) == 0  # discarded when told to
    same_values(xr.open_dataset(tmp_path / "grid.nc"), reference(b, tmp_path, "b-alone.nc"))


def test_shards_of_another_key_are_never_loaded(small_config, tmp_path, capsys):
    """Even when they sit in this sweep's directory under its manifest (the old race)."""
    a, b = two_configs(small_config)
    pa = sweep.plan(sweep.load_config(a, base_dir=tmp_path), probe=False)
    pb = sweep.plan(sweep.load_config(b, base_dir=tmp_path), probe=False)
    assert pa.output == pb.output and pa.key != pb.key
    from rrm_fast.sweep.grid import compute_cells

    def shard(p, cells):
        prof = p.grid.profiles[p.grid.cell(int(cells[0]))[0]].profile
        return compute_cells(prof.z, prof.dx, p.grid.cell_params(cells), cells)

    mine = store.Checkpoint(pb.output, pb.key)
    mine.open()
    mine.save(shard(pb, np.array([0])))
    # sweep A writes into B's directory, as a second run did before there was a lock
    store.Checkpoint(pa.output, pa.key).save(shard(pa, np.array([1, 2])))
    # and a shard named for B that holds A's results (renamed by hand, say)
    forged = store.Checkpoint(pa.output, pa.key).save(shard(pa, np.array([3])))
    forged.rename(mine.shard_path([3]))
    assert main([str(write(tmp_path, b, "b.yaml"))]) == 0
    err = capsys.readouterr().err
    assert_in(err, "written by another sweep (its key differs)",
              "the key inside the shard differs from its name",
              "(11 cells), 1 cells restored")
    same_values(xr.open_dataset(tmp_path / "grid.nc"), reference(b, tmp_path, "b-alone.nc"))


def test_run_without_shards_replaces_another_sweeps_manifest(small_config, tmp_path):
    a, b = two_configs(small_config)
    pa = sweep.plan(sweep.load_config(a, base_dir=tmp_path), probe=False)
    store.Checkpoint(pa.output, pa.key).open()  # A died before its first shard
    assert main([str(write(tmp_path, b, "b.yaml")), "--quiet"]) == 0
    same_values(xr.open_dataset(tmp_path / "grid.nc"), reference(b, tmp_path, "b-alone.nc"))


# --- damaged checkpoints ----------------------------------------------------------------------

def _member_data(path):
    """Offset of a byte in the middle of the largest array stored in an .npz file."""
    with zipfile.ZipFile(path) as z:
        info = max(z.infolist(), key=lambda i: i.compress_size)
    head = path.read_bytes()[info.header_offset:info.header_offset + 30]
    name_len, extra_len = struct.unpack("<HH", head[26:30])  # the local file header
    return info.header_offset + 30 + name_len + extra_len + info.compress_size // 2


def damage_shards(parts):
    shards = sorted(parts.glob("cells-*.npz"))
    assert len(shards) >= 3
    data = shards[0].read_bytes()
    shards[0].write_bytes(data[: len(data) // 2])  # truncated
    data = bytearray(shards[1].read_bytes())
    data[_member_data(shards[1])] ^= 0x04  # one flipped bit in an array: the zip CRC catches it
    shards[1].write_bytes(bytes(data))
    shards[2].write_bytes(b"")  # empty
    return [s.name for s in shards[:3]]


def test_corrupt_shards_are_reported_and_recomputed(small_config, tmp_path, capsys):
    c = one_cell_tasks(small_config)
    path = write(tmp_path, c, "c.yaml")
    kill_after(path, 5)
    names = damage_shards(tmp_path / "grid.nc.parts")
    assert main([str(path)]) == 0
    err = capsys.readouterr().err
    for name in names:
        assert_in(err, f"the checkpoint shard {name} is unreadable")
    assert_in(err, "BadZipFile", "(10 cells), 2 cells restored")
    assert "Traceback" not in err
    same_values(xr.open_dataset(tmp_path / "grid.nc"), reference(c, tmp_path, "alone.nc"))


def test_garbled_manifest_is_not_another_sweep(small_config, tmp_path, capsys):
    c = one_cell_tasks(small_config)
    path = write(tmp_path, c, "c.yaml")
    kill_after(path, 4)
    parts = tmp_path / "grid.nc.parts"
    (parts / "manifest.json").write_bytes(b'{"key": "\x00\xff')
    assert main([str(path)]) == 0  # the shards carry the key: resumed, manifest rebuilt
    assert_in(capsys.readouterr().err, "manifest.json was unreadable",
              "rebuilt it from the shards", "(8 cells), 4 cells restored")

    a, b = two_configs(small_config)
    kill_after(write(tmp_path, a, "a.yaml"), 3)
    (parts / "manifest.json").write_text("not json")
    assert main([str(write(tmp_path, b, "b.yaml"))]) == 2
    err = capsys.readouterr().err
    assert_in(err, "has an unreadable manifest.json", "none of its 3 shard(s) carries this "
              "sweep's key", "--fresh")
    assert "different sweep" not in squash(err)


# --- full and read-only disks ----------------------------------------------------------------

def enospc(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_disk_full_while_saving_shards(small_config, tmp_path, capsys, monkeypatch):
    c = one_cell_tasks(small_config)
    path = write(tmp_path, c, "c.yaml")
    savez, calls = np.savez, []

    def savez_until_full(f, **arrays):
        calls.append(1)
        if len(calls) > 4:
            f.write(b"PK\x03\x04 the start of a shard")
            enospc()
        savez(f, **arrays)

    monkeypatch.setattr(np, "savez", savez_until_full)
    assert main([str(path), "--quiet"]) == 4
    err = capsys.readouterr().err
    one_paragraph(err, "rrm_fast.sweep: cannot write:")
    assert_in(err, "cannot save finished cells in", "No space left on device (ENOSPC)",
              "free on the disk holding", "4 of 12 cells are saved in",
              "rerun the same command")
    parts = tmp_path / "grid.nc.parts"
    assert len(list(parts.glob("cells-*.npz"))) == 4
    assert not list(parts.glob(".tmp-*")) and not (tmp_path / "grid.nc").exists()
    assert not (tmp_path / ".grid.nc.lock").exists()
    monkeypatch.setattr(np, "savez", savez)  # space freed
    assert main([str(path)]) == 0
    assert_in(capsys.readouterr().err, "(8 cells), 4 cells restored")
    same_values(xr.open_dataset(tmp_path / "grid.nc"), reference(c, tmp_path, "alone.nc"))


def test_disk_full_while_writing_the_file(small_config, tmp_path, capsys, monkeypatch):
    c = one_cell_tasks(small_config)
    path = write(tmp_path, c, "c.yaml")
    to_netcdf = xr.Dataset.to_netcdf

    def hdf_error(self, target, *args, **kwargs):
        Path(target).write_bytes(b"\x89HDF\r\n half a file")
        raise RuntimeError("NetCDF: HDF error")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", hdf_error)
    assert main([str(path), "--quiet"]) == 4
    err = capsys.readouterr().err
    one_paragraph(err, "rrm_fast.sweep: cannot write:")
    assert_in(err, "cannot write: the result file", "NetCDF: HDF error",
              "free on the disk holding", "Every finished cell is kept in",
              "without computing again")
    assert not list(tmp_path.glob(".grid.nc.*.tmp")) and not (tmp_path / "grid.nc").exists()
    assert len(list((tmp_path / "grid.nc.parts").glob("cells-*.npz"))) == 12
    monkeypatch.setattr(xr.Dataset, "to_netcdf", to_netcdf)
    assert main([str(path)]) == 0
    assert_in(capsys.readouterr().err, "0 task(s) computed (0 cells), 12 cells restored")
    same_values(xr.open_dataset(tmp_path / "grid.nc"), reference(c, tmp_path, "alone.nc"))


def test_directory_made_read_only_mid_run(small_config, tmp_path, capsys, monkeypatch):
    c = one_cell_tasks(small_config)
    path = write(tmp_path, c, "c.yaml")
    replace, calls = os.replace, []

    def read_only_after_two(src, dst):
        if str(dst).endswith(".npz"):
            calls.append(dst)
            if len(calls) > 2:
                raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(dst))
        return replace(src, dst)

    monkeypatch.setattr(os, "replace", read_only_after_two)
    assert main([str(path), "--quiet"]) == 4
    err = capsys.readouterr().err
    one_paragraph(err, "rrm_fast.sweep: cannot write:")
    assert_in(err, "Read-only file system (EROFS)", "2 of 12 cells are saved")
    assert not list((tmp_path / "grid.nc.parts").glob(".tmp-*"))


def test_temporaries_of_a_killed_final_write_are_removed(small_config, tmp_path, capsys):
    c = one_cell_tasks(small_config)
    path = write(tmp_path, c, "c.yaml")
    stale = tmp_path / ".grid.nc.0123abcd.tmp"
    stale.write_bytes(b"\x89HDF half a file")
    other = tmp_path / ".other.nc.0123abcd.tmp"  # another output's: not ours to touch
    other.write_bytes(b"x")
    assert main([str(path)]) == 0
    assert_in(capsys.readouterr().err, "removed .grid.nc.0123abcd.tmp")
    assert not stale.exists() and other.exists()


def test_storage_errors_in_python(small_config, tmp_path, monkeypatch):
    """The same faults from Python: StorageError (an RRMError), with the reason."""
    cfg = sweep.load_config(one_cell_tasks(small_config), base_dir=tmp_path)
    monkeypatch.setattr(np, "savez", enospc)
    with raises(sweep.StorageError, r"No space left on device \(ENOSPC\)"):
        sweep.run(cfg)
    assert issubclass(sweep.StorageError, ConfigError.__mro__[1])  # RRMError


# --- a real full disk: a small tmpfs ------------------------------------------------------------

@pytest.fixture
def tiny_disk(tmp_path):
    """Mount a tmpfs of a given size under tmp_path (needs root; skipped otherwise)."""
    mounts = []

    def mount(kb):
        where = tmp_path / f"disk{len(mounts)}"
        where.mkdir()
        r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={kb}k", "tmpfs", str(where)],
                           capture_output=True, text=True)
        if r.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here: {r.stderr.strip()}")
        mounts.append(where)
        return where

    yield mount
    for where in mounts:
        subprocess.run(["umount", "-l", str(where)], capture_output=True)


@pytest.mark.slow  # fast: test_disk_full_while_saving_shards, ..._while_writing_the_file
@pytest.mark.parametrize("kb", [48, 160])
def test_a_real_full_disk(small_config, tmp_path, tiny_disk, kb):
    """48 kB fill up while saving shards, 160 kB while writing the file (82 kB)."""
    disk = tiny_disk(kb)
    c = one_cell_tasks(small_config, output=str(disk / "grid.nc"))
    path = write(tmp_path, c, "c.yaml")
    r = subprocess.run([sys.executable, "-m", "rrm_fast.sweep", str(path), "--quiet"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 4, r.stderr
    one_paragraph(r.stderr, "rrm_fast.sweep: cannot write:")
    assert_search(r"No space left on device \(ENOSPC\)|NetCDF: HDF error", r.stderr)
    assert_in(r.stderr, "free on the disk holding", "(the disk is full)")
    leftovers = [p.name for p in disk.rglob("*") if p.name.startswith((".tmp-", ".grid.nc."))]
    assert leftovers == []
