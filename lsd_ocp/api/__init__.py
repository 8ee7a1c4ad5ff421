"""The study API of lsd-ocp: cars, tracks, GG-V maps, laps, fits, simulations and sweeps in
memory, with result objects that plot themselves and round-trip through HDF5.

The CLI is one shell over this package (``lsd_ocp.jobs`` load, call it and write); everything
here is also exported from :mod:`lsd_ocp` itself.  See ``docs/api.md``.
"""

from __future__ import annotations

from lsd_ocp.api.car import Car
from lsd_ocp.api.result import Result, load
from lsd_ocp.api.track import Track
from lsd_ocp.errors import ConfigError, InputError, LsdOcpError, SolverError

__all__ = ["Car", "ConfigError", "InputError", "LsdOcpError", "Result", "SolverError",
           "Track", "load"]
