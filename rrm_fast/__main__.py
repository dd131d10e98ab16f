"""``python -m rrm_fast COMMAND ...``: the package's command-line tools under one name.

The commands are those installed as console scripts: ``sweep`` (``rrm-sweep``),
``texture`` (``rrm-texture``) and ``report`` (``rrm-report``); each takes ``--help``.
"""

from __future__ import annotations

import sys

COMMANDS = {
    "sweep": ("rrm_fast.sweep.__main__", "run a parameter sweep from a YAML config"),
    "texture": ("rrm_fast.profiles.__main__", "texture measures (ISO 13473-1) of profile files"),
    "report": ("rrm_fast.report", "tables and figures of a sweep result"),
}


def usage() -> str:
    lines = ["usage: python -m rrm_fast COMMAND [ARGS...]", "", "commands:"]
    lines += [f"  {name:<8} {text}" for name, (_, text) in COMMANDS.items()]
    lines += ["", "python -m rrm_fast COMMAND --help explains each."]
    return "\n".join(lines)


def main(argv=None) -> int:
    import importlib

    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(usage())
        return 0
    if argv[0] not in COMMANDS:
        print(f"rrm_fast: unknown command {argv[0]!r}.\n\n{usage()}", file=sys.stderr)
        return 2
    module = importlib.import_module(COMMANDS[argv[0]][0])
    return module.main(argv[1:])


if __name__ == "__main__":
    sys.exit(main())
