"""Assertion helpers shared by the tests, and the dask clusters some of them start.

Messages of rrm_fast are wrapped to a terminal width (the command line prints one
paragraph of 88 columns, argparse wraps its help to $COLUMNS), so where a line breaks
depends on what the message holds, e.g. the length of a temporary path. Every assertion
about message text compares the text with its whitespace normalised: :func:`squash` it,
or use :func:`raises` / :func:`warns` instead of ``pytest.raises(match=...)`` /
``pytest.warns(match=...)``.
"""

import contextlib
import os
import re
import signal
import socket
import subprocess
import sys
import time

import pytest

__all__ = ["squash", "assert_in", "assert_search", "search", "raises", "warns",
           "sigint_as_from_a_terminal", "free_port", "start_dask_cluster", "stop_processes",
           "run_study_quick"]


def squash(text) -> str:
    """``text`` with every run of whitespace (newlines too) replaced by one space."""
    return " ".join(str(text).split())


def search(pattern, text):
    """``re.search`` of ``pattern`` in the squashed ``text`` (spaces in ``pattern`` too)."""
    return re.search(squash_pattern(pattern), squash(text))


def squash_pattern(pattern: str) -> str:
    """A regex whose literal runs of blanks match one space of squashed text."""
    return re.sub(r"(?<!\\) +", " ", pattern)


def assert_in(text, *parts):
    """Every one of ``parts`` occurs in ``text``, whitespace normalised on both sides."""
    flat = squash(text)
    for part in parts:
        assert squash(part) in flat, f"{part!r} not in {text!r}"


def assert_search(pattern, text):
    """``pattern`` (a regex) matches somewhere in the squashed ``text``; returns the match."""
    m = search(pattern, text)
    assert m, f"{pattern!r} does not match {text!r}"
    return m


@contextlib.contextmanager
def raises(expected, match):
    """``pytest.raises(expected, match=match)``, matched against the squashed message."""
    with pytest.raises(expected) as info:
        yield info
    assert_search(match, str(info.value))


@contextlib.contextmanager
def warns(expected, match):
    """``pytest.warns(expected, match=match)``, matched against squashed messages."""
    with pytest.warns(expected) as record:
        yield record
    messages = [str(w.message) for w in record if issubclass(w.category, expected)]
    assert any(search(match, m) for m in messages), f"{match!r} matches none of {messages!r}"


AUDIT_VARIABLES = {"crr_dissipation", "dissipation_t", "energy_t"}


def assert_only_the_audit_left_out(full, plain):
    """``plain`` (audit=False) is ``full`` without the energy audit's variables, bit for bit."""
    import numpy as np

    assert AUDIT_VARIABLES <= set(full.data_vars)
    assert set(plain.data_vars) == set(full.data_vars) - AUDIT_VARIABLES
    for name in plain.variables:
        assert np.array_equal(plain[name], full[name], equal_nan=True), name
    assert plain.attrs == full.attrs


def sigint_as_from_a_terminal():
    """``preexec_fn`` for a child that a test interrupts: SIGINT at its default, unblocked.

    A child inherits an ignored or blocked SIGINT from its parent (Python keeps SIG_IGN at
    start-up), and a Ctrl-C test would then see a run that never stops. In one CI run the
    test process had passed such a SIGINT on (cause not found; NOTES.md): a shell starts
    an interactive command with the default, so the child gets that here too.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, [signal.SIGINT])


def free_port():
    """A TCP port of 127.0.0.1 that is free now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_dask_cluster(tmp_path, nanny=True, attempts=2):
    """``dask scheduler`` and 2 workers on 127.0.0.1 (one ``dask worker --nworkers 2`` with
    nannies, or two ``--no-nanny`` workers); returns (address, processes).

    A cluster that has not registered both workers in 60 s is stopped and started once
    more on a new port (once in CI, one of two ``--no-nanny`` workers never registered);
    the failure quotes what the processes printed."""
    from distributed import Client

    for attempt in range(attempts):
        port = free_port()
        address = f"tcp://127.0.0.1:{port}"
        env = dict(os.environ, NUMBA_NUM_THREADS="1")
        logs = [tmp_path / f"dask-{attempt}-{i}.log" for i in range(3)]
        worker = [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads",
                  "1", "--no-dashboard", "--host", "127.0.0.1"]
        commands = [[sys.executable, "-m", "distributed.cli.dask_scheduler", "--host",
                     "127.0.0.1", "--port", str(port), "--dashboard-address", "127.0.0.1:0",
                     "--no-show"]]
        commands += [worker + ["--nworkers", "2"]] if nanny else [worker + ["--no-nanny"]] * 2
        procs = []
        for cmd, log in zip(commands, logs):
            with log.open("w") as err:
                procs.append(subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL,
                                              stderr=err, start_new_session=True))
        deadline = time.time() + 60
        while time.time() < deadline:
            try:
                with Client(address, timeout=2, set_as_default=False) as client:
                    if len(client.scheduler_info(n_workers=-1)["workers"]) >= 2:
                        return address, procs
            except OSError:
                pass
            time.sleep(0.5)
        stop_processes(procs)
    said = "\n".join(f"{log.name} (exit {p.returncode}): {log.read_text()[-1500:]}"
                     for p, log in zip(procs, logs))
    pytest.fail(f"the test dask cluster did not start in 60 s, {attempts} times:\n{said}")


def stop_processes(procs):
    """SIGKILL each process's group (it leads one: ``start_new_session``), newest first."""
    for p in reversed(procs):
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        p.wait(10)


def run_study_quick(study, outdir):
    """Run ``study/run.py --quick --outdir outdir`` (from the repository root) and check
    that it succeeded and left the study's own (tracked) files untouched."""
    tracked = {p: p.stat().st_mtime_ns for p in study.rglob("*") if p.is_file()}
    done = subprocess.run([sys.executable, str(study / "run.py"), "--quick", "--outdir",
                           str(outdir)], cwd=study.parents[1], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    after = {p: p.stat().st_mtime_ns for p in study.rglob("*") if p.is_file()}
    assert {p: t for p, t in after.items() if p in tracked} == tracked
