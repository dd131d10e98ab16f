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
