"""Parameter sweeps of the RRM: a YAML config in, one NetCDF Crr field out.

>>> import rrm_fast.sweep as sweep
>>> ds = sweep.run("configs/grid.yaml")          # doctest: +SKIP
>>> ds.crr.sel(K=3e8, mu_loc=1e-3).to_pandas()   # doctest: +SKIP

Modules: :mod:`.config` (the schema), :mod:`.grid` (axes, cells, tasks, profiles),
:mod:`.execute` (dask execution), :mod:`.hpc` (batch systems through dask-jobqueue),
:mod:`.store` (checkpoints, NetCDF, CSV); the command line
is ``python -m rrm_fast.sweep CONFIG`` (see ``--help``). The sweep imports the physics,
never the reverse. Faults of a run (a lost cluster, a disk that fills up, an output another
run holds) are :class:`ClusterLostError`, :class:`StorageError` and
:class:`OutputBusyError`, all :class:`rrm_fast.errors.RRMError`.
"""

from .config import SweepConfig, load_config
from .execute import ClusterLostError, execute, plan
from .execute import run_sweep as run
from .store import OutputBusyError, StorageError, to_csv

__all__ = ["run", "to_csv", "load_config", "plan", "execute", "SweepConfig",
           "ClusterLostError", "OutputBusyError", "StorageError"]
