"""Parameter sweeps (thesis Sec 5.4-5.6): sweep files, execution on local processes or a Dask
cluster, resumable HDF5 results and plots.  The job is :func:`lsd_ocp.jobs.sweep.run_sweep`.

Importing this package is cheap: submodules are imported where used.
"""

from __future__ import annotations

__all__ = ["plots", "run", "spec", "store"]
