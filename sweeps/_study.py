"""Shared helpers of the study scripts: the command line, provenance and Markdown tables.

Not part of the package: each study script puts ``sweeps/`` on ``sys.path`` and imports
this module. The numbers a results file shows come from the run it describes.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time
import warnings
from datetime import datetime, timezone
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def quick_or_full(description: str, here: Path, writes: str, argv=None):
    """The command line of a study with a smoke mode: ``--quick`` and ``--outdir``.

    Returns ``(quick, out, figures, work)``: the output folder, its ``figures/`` and
    ``work/`` (created). The output folder is ``--outdir``, else ``here`` for a full run
    and ``here/work/quick`` for a quick one: a smoke run's numbers are not the study's,
    so they never replace its tracked results (``work/`` is not tracked; the script says
    where it writes). A quick run's short profiles make missing error bars expected, so
    its RRMWarnings are silenced.
    """
    import rrm_fast

    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--quick", action="store_true",
                        help="a smoke run: small profiles and grid (numbers not a study); "
                             f"writes to {_shown(quick_dir(here))}/ unless --outdir is given")
    parser.add_argument("--outdir", type=Path, default=None,
                        help=f"where {writes}, figures/ and work/ go (default: here, or "
                             f"{_shown(quick_dir(here))}/ with --quick)")
    args = parser.parse_args(argv)
    if args.outdir is not None:
        out = args.outdir.resolve()
    elif args.quick:
        out = quick_dir(here)
        print(f"quick run: writing {writes} and figures/ to {_shown(out)}/ (not tracked; "
              "--outdir DIR to choose), not over the study's results", flush=True)
    else:
        out = here
    work = out / "work"
    work.mkdir(parents=True, exist_ok=True)
    if args.quick:
        warnings.simplefilter("ignore", rrm_fast.RRMWarning)
    return args.quick, out, out / "figures", work


def quick_dir(here: Path) -> Path:
    """Where a quick run of the study in ``here`` writes by default: ``here/work/quick``
    (``sweeps/.gitignore`` keeps every ``work/`` out of git)."""
    return Path(here).resolve() / "work" / "quick"


def _shown(path: Path) -> str:
    """``path`` relative to the repository when it is inside it."""
    try:
        return str(Path(path).resolve().relative_to(REPO))
    except ValueError:
        return str(path)


def provenance(config_path: Path, started: float) -> str:
    """What was run, where and when, as Markdown."""
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO,
                                capture_output=True, text=True, timeout=10).stdout.strip()
    except OSError:
        commit = "unknown"
    import numba
    import numpy
    import scipy
    import xarray

    import rrm_fast

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    command = "python " + " ".join([os.path.relpath(sys.argv[0], REPO), *sys.argv[1:]])
    return "\n".join([
        "## What was run",
        "",
        f"- command: `{command}` (from the repository root)",
        f"- config: [`{config_path.name}`]({config_path.name}) (copied below)",
        f"- date: {datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}",
        f"- machine: {platform.node()}, {cpu}, {os.cpu_count()} cores, "
        f"{platform.system()} {platform.release()}",
        f"- software: rrm_fast {rrm_fast.__version__} (git {commit}), Python "
        f"{platform.python_version()}, numpy {numpy.__version__}, numba {numba.__version__}, "
        f"scipy {scipy.__version__}, xarray {xarray.__version__}",
        f"- wall time of the script: {time.time() - started:.0f} s",
        "",
        "```yaml",
        config_path.read_text().rstrip(),
        "```",
    ])


def table(header, rows, fmt=None) -> str:
    """A Markdown table; ``fmt`` maps a column index to a format string."""
    fmt = fmt or {}
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        cells = []
        for i, v in enumerate(row):
            if isinstance(v, str):
                cells.append(v)
            elif v is None:
                cells.append("-")
            else:
                cells.append(format(v, fmt.get(i, ".4g")))
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)
