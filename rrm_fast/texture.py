"""``python -m rrm_fast.texture``: the former name of ``python -m rrm_fast.profiles``.

The texture command line lives in :mod:`rrm_fast.profiles.__main__`; this module only
keeps the old command (and its imports) working.
"""

import sys

from rrm_fast.profiles.__main__ import build_parser, main, measure_file

__all__ = ["main", "build_parser", "measure_file"]

if __name__ == "__main__":
    sys.exit(main())
