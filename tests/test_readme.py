"""The README runs as written: its worked example prints what it shows, its Python blocks
run in order as one script (also with the sweep on a local dask cluster), and its shell
commands parse and name files the project ships."""

import contextlib
import io
import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()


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


def run_readme_script(tmp_path, execution=None):
    """Save every ```python block of the README, in order, as one script and run it.

    It runs in a scratch folder holding a copy of configs/ (pointing at the bundled data),
    so the result files land there, not in the repository; ``execution`` lines are added
    to the copied configs' ``execution:`` section. Returns the CompletedProcess.
    """
    import os
    import shutil
    import subprocess
    import sys

    shutil.copytree(ROOT / "configs", tmp_path / "configs")
    for config in (tmp_path / "configs").glob("*.yaml"):  # the bundled data stays put
        text = config.read_text().replace("../rrm_fast/data", str(ROOT / "rrm_fast" / "data"))
        if execution:
            assert "\nexecution:\n" in text
            text = text.replace("\nexecution:\n", "\nexecution:\n" + "".join(
                f"  {key}: {value}\n" for key, value in execution.items()))
        config.write_text(text)
    code = "\n\n".join(re.findall(r"```python\n(.*?)```", README, flags=re.S))
    script = tmp_path / "readme.py"
    script.write_text(code)
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def readme_run(tmp_path_factory):
    """The README's Python blocks run once as one script: (its folder, CompletedProcess).

    The folder then holds the default config's output, out/grid.nc, as the README's
    commands expect it."""
    folder = tmp_path_factory.mktemp("readme")
    return folder, run_readme_script(folder)


def test_python_blocks_run_in_order_as_one_script(readme_run):
    """Every ```python block of the README, in order, saved as one script, runs."""
    folder, run = readme_run
    assert run.returncode == 0, run.stderr[-3000:]
    assert (folder / "out" / "grid.nc").is_file() and (folder / "out" / "grid.csv").is_file()


def test_python_blocks_run_as_one_script_with_a_local_cluster(tmp_path):
    """The same script with the sweep on a local dask cluster (in_process_seconds: 0).

    Its worker processes import the script again (spawn): whatever the README does
    outside a main guard runs in each of them, so a block that reads the sweep's output
    unguarded fails there with a traceback per worker, and the cluster does not start.
    """
    run = run_readme_script(tmp_path, {"in_process_seconds": 0})
    assert run.returncode == 0, run.stderr[-3000:]
    assert "Traceback" not in run.stderr, run.stderr[-3000:]
    assert (tmp_path / "out" / "grid.nc").is_file() and (tmp_path / "out" / "grid.csv").is_file()
    # the workers did import the script (the unguarded simulate blocks printed again in
    # them), and what sits under the guard ran once, in the script's own process
    printed = run.stdout.splitlines()
    assert printed.count("2-D, row 8 alone: crr 0.01751") > 1, run.stdout[-2000:]
    assert sum(line.startswith("Correlation of model with measured values") for line in printed
               ) == 1, run.stdout[-3000:]


def shell_commands():
    """The command lines of the README's shell blocks (```bash and bare ``` blocks), split
    at ``&&``, without comments; the usage synopsis (with [OPTIONS]) left out."""
    commands = []
    for lang, body in re.findall(r"```(\w*)\n(.*?)```", README, flags=re.S):
        if lang not in ("", "bash"):
            continue
        for line in body.splitlines():
            line = line.split(" #", 1)[0].strip()
            if line.startswith(("python ", "dask ")) and "[" not in line:
                commands += [c.strip() for c in line.split("&&")]
    return commands


def test_shell_commands_parse_and_name_shipped_files():
    """Each ``python -m rrm_fast...`` command of the README parses with its CLI's parser,
    each study script exists, and each input path (not an output) is in the repository."""
    from rrm_fast import report
    from rrm_fast.profiles.__main__ import build_parser as texture_parser
    from rrm_fast.sweep.__main__ import build_parser as sweep_parser

    parsers = {"rrm_fast.sweep": sweep_parser, "rrm_fast.texture": texture_parser,
               "rrm_fast.profiles": texture_parser, "rrm_fast.report": report._parser}
    commands = shell_commands()
    checked = set()
    for command in commands:
        words = shlex.split(command)
        if words[:2] == ["python", "-m"] and words[2] in parsers:
            args = words[3:]
            if words[2] == "rrm_fast.report" and args[0] not in ("summary", "plot"):
                args = ["summary", *args]  # as report.main does
            parsers[words[2]]().parse_args(args)  # an unknown option: SystemExit
            checked.add(words[2])
        elif words[0] == "python" and words[1].endswith(".py"):
            assert (ROOT / words[1]).is_file(), command
            continue
        else:  # pip, pytest, dask: tested elsewhere or not ours
            continue
        outputs = {b for a, b in zip(words, words[1:]) if a in ("-o", "--output", "--csv")}
        for word in words[3:]:
            if "/" in word and "://" not in word and word not in outputs \
                    and not word.startswith("out/"):
                assert (ROOT / word).exists(), f"{command}: {word} is not in the repository"
    assert checked == {"rrm_fast.sweep", "rrm_fast.texture", "rrm_fast.report"}, commands


def report_commands():
    """The README's ``python -m rrm_fast.report`` commands, as argument lists."""
    return [shlex.split(c)[3:] for c in shell_commands()
            if c.startswith("python -m rrm_fast.report ")]


def run_report(folder, args, monkeypatch, capsys):
    """``rrm_fast.report.main(args)`` from ``folder`` (the repository's root as the README
    has it: shipped files are read from the repository); returns (status, stdout)."""
    from rrm_fast import report

    monkeypatch.chdir(folder)
    args = [str(ROOT / a) if a.startswith("rrm_fast/") else a for a in args]
    status = report.main(args)
    out, err = capsys.readouterr()
    assert "error" not in err, err
    return status, out


def test_report_commands_run_on_the_default_output(readme_run, monkeypatch, capsys):
    """The README's report commands run on the default config's out/grid.nc; the summary
    commands without their figures (the slow test below draws them), the plots as written.
    The measured-values example reads the shipped Table 2 by surface."""
    folder, run = readme_run
    assert run.returncode == 0, run.stderr[-3000:]
    commands = report_commands()
    assert ["out/grid.nc", "--measured", "rrm_fast/data/kane2021_table2.csv", "--column",
            "crr_ws", "--key", "surface"] in commands
    for args in commands:
        quick = args if args[0] == "plot" or "--no-figures" in args else [*args, "--no-figures"]
        status, out = run_report(folder, quick, monkeypatch, capsys)
        assert status == 0, (args, out)
        if "--measured" in args:
            assert "Crr against measured (profiles): R^2 = " in out, out


@pytest.mark.slow  # fast: test_report_commands_run_on_the_default_output
def test_report_commands_run_as_written(readme_run, monkeypatch, capsys):
    folder, run = readme_run
    assert run.returncode == 0, run.stderr[-3000:]
    for args in report_commands():
        status, out = run_report(folder, args, monkeypatch, capsys)
        assert status == 0, (args, out)
        if "--no-figures" not in args:
            assert "figures: " in out or "wrote " in out, (args, out)
