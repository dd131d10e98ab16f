"""The README's worked example runs and prints what the README shows."""

import contextlib
import io
import re
from pathlib import Path

README = (Path(__file__).resolve().parent.parent / "README.md").read_text()


def blocks(after):
    """The fenced code blocks of the README section that starts with ``after``."""
    section = README.split(after, 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```(\w*)\n(.*?)```", section, flags=re.S)


def test_first_two_commands_install_and_run():
    first, second = re.findall(r"```bash\n(.*?)\n```", README, flags=re.S)[:2]
    assert first.startswith("python -m pip install -e .") and "rrm_fast.sweep configs/grid.yaml" in first
    assert 'pip install -e ".[test]"' in second and "pytest" in second
    ci = (Path(__file__).resolve().parent.parent / ".ci" / "run").read_text()
    assert second in ci  # CI runs the README's test command
    assert second == 'python -m pip install -e ".[test]" && python -m pytest -q'
    # ... and then the tests marked slow, which that command leaves out
    assert "\npython -m pytest -q -m slow" in ci.split(second, 1)[1]


def test_worked_example_prints_what_the_readme_shows():
    (_, code), (_, shown) = blocks("## Worked example")[:2]
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README worked example", "exec"), {})
    printed = out.getvalue()
    for name in ("crr ", "crr_std", "locked_steps", "contact_fraction", "delta_mean",
                 "half_slots", "n_warm", "n_avg", "delta0"):
        want = next(line for line in shown.splitlines() if line.strip().startswith(name))
        assert want.split()[-2:] == next(
            line for line in printed.splitlines() if line.strip().startswith(name)
        ).split()[-2:], name


def test_python_blocks_run_in_order_as_one_script(tmp_path):
    """Every ```python block of the README, in order, saved as one script, runs.

    It runs in a scratch folder holding a copy of configs/ (pointing at the bundled data),
    so the result files land there, not in the repository.
    """
    import os
    import shutil
    import subprocess
    import sys

    root = Path(__file__).resolve().parent.parent
    shutil.copytree(root / "configs", tmp_path / "configs")
    for config in (tmp_path / "configs").glob("*.yaml"):  # the bundled data stays put
        text = config.read_text().replace("../rrm_fast/data", str(root / "rrm_fast" / "data"))
        config.write_text(text)
    code = "\n\n".join(re.findall(r"```python\n(.*?)```", README, flags=re.S))
    script = tmp_path / "readme.py"
    script.write_text(code)
    env = dict(os.environ, MPLBACKEND="Agg")
    run = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    assert (tmp_path / "out" / "grid.nc").is_file() and (tmp_path / "out" / "grid.csv").is_file()
