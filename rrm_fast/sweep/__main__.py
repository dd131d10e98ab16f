"""Command line of the sweep: ``python -m rrm_fast.sweep CONFIG [options]``.

Exit codes: 0 every cell ran; 1 the file was written but some cells failed (the summary
says how many and why); 2 bad input (one paragraph on stderr, no traceback, nothing
computed); 3 the dask cluster was lost (its scheduler, or every worker); 4 the output or
its checkpoint cannot be written (disk full, read-only, ...); 5 another run holds the
output; 130 interrupted. After 3, 4 and 130 the finished tasks are kept: rerun the same
command to resume. Every fault is one paragraph on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import textwrap
import warnings

EPILOG = """\
schedulers:
  local              an embedded dask LocalCluster on this machine (default): one worker
                     process per core (or --workers N), one thread each, NUMBA_NUM_THREADS=1
  synchronous        every task in this process, in order (debugging)
  tcp://HOST:PORT    an existing dask cluster (dask scheduler + dask worker processes with
                     rrm_fast installed); tasks carry the profile heights, no shared disk
  slurm, pbs,        a batch system through dask-jobqueue: the scheduler runs here, the
  sge, lsf           workers are jobs sized by execution.jobqueue (cores, memory, processes,
                     walltime, queue, account, ...), --workers N dask worker processes
                     (default one job); --dry-run prints the job script; the jobs are
                     cancelled when the run ends

checkpoints:
  finished tasks are saved in OUTPUT.parts/ as they arrive; rerunning the same command
  after a crash, Ctrl-C or kill computes only the missing cells. A checkpoint of another
  config, other profiles or another rrm_fast version is refused unless --fresh, naming
  the sections that changed (e.g. "rubber, sweep changed"). An existing output written
  by another config is refused unless --overwrite (or --fresh); the same config rerun
  replaces its own output. One run at a time writes an output (an advisory lock next to
  it; a dead run's is taken over).

areal profiles:
  profiles: entries with surface: (x3p, sdf, .npy, NetCDF, ...), lines: (a glob of
  parallel line files, dy apart) or generate: (a synthetic surface) roll the areal model
  over rows: tread rows of the strip y_range:; G (rubber.G or sweep.G) couples the rows
  and needs areal profiles only. crr_row and load_row then have a row dim.

exit status: 0 all cells ran; 1 written, some cells failed; 2 bad input; 130 interrupted.
  3 the dask cluster was lost; 4 the output cannot be written (disk full, read-only);
  5 another run holds the output (its lock names the pid). After 3, 4 and 130 the
  finished tasks are kept: rerun the same command to resume.

open the result:
  python -c "import xarray as xr; print(xr.open_dataset('out/grid.nc').crr)"
"""


def build_parser() -> argparse.ArgumentParser:
    from rrm_fast import __version__

    parser = argparse.ArgumentParser(
        prog="python -m rrm_fast.sweep",
        description="Run a parameter sweep of the Rolling Resistance Model: every cell of "
                    "the grid that CONFIG describes (profiles x parameter axes) goes through "
                    "the kernel on a dask scheduler, and one NetCDF file holds the Crr field.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("config", help="the sweep configuration (YAML); paths in it are "
                                       "relative to its directory (see the README's "
                                       "'Configuration reference')")
    parser.add_argument("--output", "-o", metavar="PATH",
                        help="NetCDF file to write (overrides 'output:' of the config; "
                             "relative to the current directory)")
    parser.add_argument("--scheduler", metavar="WHERE",
                        help="'local' (default), 'synchronous', tcp://HOST:PORT of a "
                             "running dask scheduler, or slurm, pbs, sge, lsf (jobs of "
                             "execution.jobqueue); overrides execution.scheduler")
    parser.add_argument("--workers", "-w", type=int, metavar="N",
                        help="worker processes of the local cluster (default: one per "
                             "core), or dask worker processes to start as batch jobs "
                             "(default: one job)")
    parser.add_argument("--connect-timeout", type=float, metavar="SECONDS",
                        help="how long to wait for a tcp:// scheduler (default 10)")
    parser.add_argument("--fresh", action="store_true",
                        help="discard any checkpoint of this output and start over")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace an existing output written by another config "
                             "(refused otherwise)")
    parser.add_argument("--max-cells", type=int, metavar="N",
                        help="accept a grid of up to N cells (kernel calls; default "
                             "execution.max_cells, 1000000): a larger grid is refused before "
                             "anything runs")
    parser.add_argument("--dry-run", action="store_true",
                        help="validate everything, print the grid size, task count, "
                             "element-steps and estimated run time (and a batch system's job "
                             "script); compute nothing")
    parser.add_argument("--csv", metavar="PATH",
                        help="also write the result as CSV, one row per cell and mu_loc")
    parser.add_argument("--no-profiles", action="store_true",
                        help="do not store the cleaned heights z(profile, sample) in the "
                             "file (smaller file; cells can then not be redrawn from it)")
    parser.add_argument("--quiet", "-q", action="store_true",
                        help="no progress bar and no messages; errors, warnings (e.g. a "
                             "cleaning step that touched many samples; python -W ignore "
                             "silences them) and failed cells are still reported")
    parser.add_argument("--version", action="version",
                        version=f"rrm_fast {__version__} (python -m rrm_fast.sweep)")
    return parser


def _paragraph(text: str) -> str:
    return textwrap.fill(" ".join(str(text).split()), width=88, break_on_hyphens=False,
                         break_long_words=False)


def _workers_at(p) -> int:
    """Connect to the plan's tcp:// scheduler (ConfigError naming it if nobody answers)."""
    from .execute import _connect

    client = _connect(p.scheduler, p.config.execution.connect_timeout)
    try:
        return len(client.scheduler_info().get("workers", {}))
    finally:
        client.close()


def main(argv=None) -> int:
    """Run the command line; returns the exit status (see the module docstring)."""
    args = build_parser().parse_args(argv)
    from rrm_fast.profiles import naming

    # messages name flags (a config's, its YAML keys); warnings print as paragraphs
    with naming.interface("cli"), _warnings_as_paragraphs():
        return _main(args)


@contextlib.contextmanager
def _warnings_as_paragraphs():
    """Print each warning shown in the block as one ``warning: ...`` paragraph on stderr.

    Python's default shows a warning with the file, line and source line that raised it,
    which tells a user of the command line nothing. The filters still decide what is
    shown (``python -W ignore -m rrm_fast.sweep`` silences them). Above a progress bar,
    if one is drawn, as the run's other messages.
    """
    from rrm_fast.errors import RRMWarning

    def show(message, category, filename, lineno, file=None, line=None):
        text = (str(message) if issubclass(category, RRMWarning)
                else f"{category.__name__}: {message}")
        msg = _paragraph(f"warning: {text}")
        tqdm = sys.modules.get("tqdm")
        if tqdm is not None and hasattr(tqdm, "tqdm"):
            tqdm.tqdm.write(msg, file=sys.stderr)
        else:
            print(msg, file=sys.stderr, flush=True)

    with warnings.catch_warnings():
        warnings.showwarning = show
        yield


def _main(args) -> int:
    from rrm_fast.errors import RRMError

    from . import store
    from .execute import ClusterLostError, KeyboardInterruptWithState, execute, plan
    from .hpc import JOBQUEUE, describe_jobs

    def err(msg):
        print(msg, file=sys.stderr, flush=True)

    try:
        if args.max_cells is not None and args.max_cells < 1:
            raise RRMError(f"--max-cells {args.max_cells}: give a positive number of cells.")
        p = plan(args.config, scheduler=args.scheduler, workers=args.workers,
                 output=args.output, store_profiles=False if args.no_profiles else None,
                 max_cells=args.max_cells, log=None if args.quiet else err)
        if args.connect_timeout is not None:
            if args.connect_timeout <= 0:
                raise RRMError(f"--connect-timeout {args.connect_timeout!r}: give a "
                               "positive number of seconds.")
            p.config.execution.connect_timeout = args.connect_timeout
        if args.dry_run:
            if p.scheduler.startswith("tcp://"):  # the estimate is for its workers
                p.use_scheduler_workers(_workers_at(p))
            print(p.describe(fresh=args.fresh, overwrite=args.overwrite))
            if p.scheduler.startswith("tcp://"):
                print(f"scheduler: {p.scheduler} answers with {p.reported_workers} "
                      "worker(s)")
            if p.scheduler in JOBQUEUE:  # the job script, nothing submitted
                print(describe_jobs(p))
            print("dry run: nothing computed.")
            return 0
        outcome = execute(p, fresh=args.fresh, overwrite=args.overwrite, quiet=args.quiet)
        if args.csv:
            store.to_csv(outcome.dataset, args.csv)
    except KeyboardInterruptWithState as exc:
        err(_paragraph(f"rrm_fast.sweep: {exc}"))
        return 130
    except KeyboardInterrupt:
        err("rrm_fast.sweep: interrupted before computing; nothing to resume.")
        return 130
    except ClusterLostError as exc:
        err(_paragraph(f"rrm_fast.sweep: cluster lost: {exc}"))
        return 3
    except store.StorageError as exc:
        text = str(exc)  # "cannot write the CSV file ...": the prefix says it once
        text = text[len("cannot write "):] if text.startswith("cannot write ") else text
        err(_paragraph(f"rrm_fast.sweep: cannot write: {text}"))
        return 4
    except store.OutputBusyError as exc:
        err(_paragraph(f"rrm_fast.sweep: output busy: {exc}"))
        return 5
    except RRMError as exc:
        err(_paragraph(f"rrm_fast.sweep: error: {exc}"))
        return 2
    if not args.quiet or outcome.n_failed:
        err(outcome.summary())
    path = outcome.path
    if not args.quiet:  # --quiet: nothing on success (the exit code says it)
        print(f"wrote {path}")
        if args.csv:
            print(f"wrote {args.csv}")
        print(f"open it with: python -c \"import xarray as xr; ds = xr.open_dataset('{path}'); "
              "print(ds.crr)\"")
    return 1 if outcome.n_failed else 0


def cli() -> None:
    """``python -m rrm_fast.sweep`` and ``rrm-sweep``: :func:`main`, then the process ends.

    Once main has returned, the result is written and closed, any cluster is shut down
    and every message printed: the interpreter's teardown of numba, LLVM, pandas, xarray
    and the run's objects (0.4 s after the default config, 13 % of its run) does nothing
    a user needs, so the streams are flushed and the process exits at once.
    """
    import os

    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":  # pragma: no cover
    cli()
