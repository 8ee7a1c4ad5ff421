"""The sweep engine (thesis Sec 5.4-5.6): sweep files, execution on local processes or a Dask
cluster, resumable HDF5 results and plots.  It runs whatever point function it is given: the
study API's :func:`lsd_ocp.sweep` (:mod:`lsd_ocp.api.sweep`) gives it the GG-area, QSS-lap and
transient metrics.  (The package is ``sweeps`` so that ``lsd_ocp.sweep`` is that function.)

Importing this package is cheap: submodules are imported where used.
"""

from __future__ import annotations

__all__ = ["plots", "run", "spec", "store"]
