"""The study API of lsd-ocp: cars, tracks, GG-V maps, laps, fits, simulations and sweeps in
memory, with result objects that plot themselves and round-trip through HDF5.

The CLI is one shell over this package (``lsd_ocp.jobs`` load, call it and write); everything
here is also exported from :mod:`lsd_ocp` itself.  Importing this package registers every
result kind with :func:`load`.  See ``docs/api.md``.
"""

from __future__ import annotations

from lsd_ocp.api.car import Car
from lsd_ocp.api.diffmap import DiffMapResult, diff_map
from lsd_ocp.api.fit import Fit, fit_passive
from lsd_ocp.api.gg import GGResult, HandlingGrid, ggv, plot_envelopes
from lsd_ocp.api.lap import Lap, QSSLap, min_time_lap, plot_laps, qss_lap
from lsd_ocp.api.phases import Phases, phases
from lsd_ocp.api.report import report, report_html
from lsd_ocp.api.result import Result, load
from lsd_ocp.api.sim import Simulation, simulate
from lsd_ocp.api.sweep import SweepResult, sweep
from lsd_ocp.api.track import Track
from lsd_ocp.errors import ConfigError, InputError, LsdOcpError, SolverError

__all__ = ["Car", "ConfigError", "DiffMapResult", "Fit", "GGResult", "HandlingGrid",
           "InputError", "Lap", "LsdOcpError", "Phases", "QSSLap", "Result", "Simulation",
           "SolverError", "SweepResult", "Track", "diff_map", "fit_passive", "ggv", "load",
           "min_time_lap", "phases", "plot_envelopes", "plot_laps", "qss_lap", "report",
           "report_html", "simulate", "sweep"]
