"""The kernel is compiled once and cached: a second process loads it instead."""

import subprocess
import sys

SCRIPT = """
import numpy as np, rrm_fast
from rrm_fast import kernel
z = 1e-4 * np.sin(np.arange(1000) * 0.1)
rrm_fast.simulate(z, 2e-4, **rrm_fast.WS_CONE.kwargs())
print(sum(kernel._roll.stats.cache_hits.values()), sum(kernel._roll.stats.cache_misses.values()))
"""


def test_second_process_loads_the_compiled_kernel():
    run = lambda: subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True,
                                 text=True, check=True).stdout.split()
    run()  # makes sure the cache exists
    hits, misses = map(int, run())
    assert (hits, misses) == (1, 0)
