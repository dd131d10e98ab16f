"""A study's ``--quick`` smoke run never writes over its tracked results.

Without ``--outdir`` a quick run writes to ``sweeps/<study>/work/quick/`` (``work/`` is
git-ignored) and says so; a full run writes next to the script, as before.
"""

import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
ENERGY = REPO / "sweeps" / "energy"  # the cheapest study with a quick mode (about 10 s)

sys.path.insert(0, str(REPO / "sweeps"))
import _study  # noqa: E402


def git(*args, check=True):
    """A read-only git command in the repository: its output, or with ``check=False`` the
    CompletedProcess (the test is skipped without git or outside a work tree)."""
    if shutil.which("git") is None:
        pytest.skip("git is not installed")
    inside = subprocess.run(["git", "rev-parse", "--is-inside-work-tree"], cwd=REPO,
                            capture_output=True, text=True, timeout=60)
    if inside.stdout.strip() != "true":
        pytest.skip("not a git work tree")
    done = subprocess.run(["git", "--no-optional-locks", *args], cwd=REPO,
                          capture_output=True, text=True, timeout=60)
    if check:
        assert done.returncode == 0, done.stderr
        return done.stdout
    return done


def tracked_state(folder):
    """``git status`` of the tracked files under ``folder`` and their modification times."""
    rel = str(folder.relative_to(REPO))
    files = git("ls-files", "--", rel).splitlines()
    return (git("status", "--porcelain", "--untracked-files=no", "--", rel),
            {f: (REPO / f).stat().st_mtime_ns for f in files if (REPO / f).exists()})


def test_quick_without_outdir_goes_to_an_ignored_scratch_folder(capsys, tmp_path):
    before = tracked_state(ENERGY)
    with warnings.catch_warnings():  # (a quick run silences RRMWarnings)
        quick, out, figures, work = _study.quick_or_full("energy", ENERGY, "results.md",
                                                         ["--quick"])
    assert quick and out == ENERGY / "work" / "quick"
    assert (figures, work) == (out / "figures", out / "work") and work.is_dir()
    said = capsys.readouterr().out
    assert "quick run: writing results.md and figures/ to sweeps/energy/work/quick/" in said
    rel = str(out.relative_to(REPO))
    assert git("check-ignore", "-q", "--no-index", rel + "/results.md",
               check=False).returncode == 0  # git-ignored
    assert git("ls-files", "--", rel) == ""  # nothing tracked there
    assert tracked_state(ENERGY) == before
    # a full run writes the study's results next to it; --outdir wins in both modes
    assert _study.quick_or_full("energy", ENERGY, "results.md", [])[1] == ENERGY
    with warnings.catch_warnings():
        assert _study.quick_or_full("energy", ENERGY, "results.md",
                                    ["--quick", "--outdir", str(tmp_path)])[1] == \
            tmp_path.resolve()
    assert capsys.readouterr().out == ""  # only the default scratch folder is announced


@pytest.mark.slow
def test_energy_quick_run_leaves_every_tracked_file_alone():
    before = tracked_state(ENERGY)
    done = subprocess.run([sys.executable, str(ENERGY / "run.py"), "--quick"], cwd=REPO,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    assert tracked_state(ENERGY) == before
    out = ENERGY / "work" / "quick"
    assert f"wrote {out / 'results.md'}" in done.stdout
    assert "Quick mode" in (out / "results.md").read_text()
