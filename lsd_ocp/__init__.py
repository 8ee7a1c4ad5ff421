"""lsd-ocp: optimal-time and handling methods for motorsport limited-slip differentials.

The package is organised as

* :mod:`lsd_ocp.config`  -- YAML -> validated, typed parameters (the only place YAML is read);
* :mod:`lsd_ocp.models`  -- symbolic CasADi models (tyre, differential, vehicle), pure functions
  of symbols wrapped once as :class:`casadi.Function` objects;
* :mod:`lsd_ocp.cli`     -- the ``lsd-ocp`` command line (parse, call, report).
"""

from __future__ import annotations

import casadi as _ca

from lsd_ocp._version import __version__ as __version__

# CasADi >= 3.8 warns (FutureWarning) the first time a numpy function is called on a casadi
# value unless the interop mode is chosen explicitly.  The models only use ``ca.`` operations;
# numeric post-processing converts with ``np.asarray(DM)``.  Legacy-but-silent keeps that
# behaviour identical on every CasADi version we support.
if hasattr(_ca.GlobalOptions, "setNumpyMode"):
    _ca.GlobalOptions.setNumpyMode(-1)
