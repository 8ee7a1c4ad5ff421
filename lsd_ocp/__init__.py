"""lsd-ocp: optimal-time and handling methods for motorsport limited-slip differentials.

The package is organised as

* :mod:`lsd_ocp.config`  -- YAML -> validated, typed parameters (the only place YAML is read);
* :mod:`lsd_ocp.models`  -- symbolic CasADi models (tyre, differential, vehicle), pure functions
  of symbols wrapped once as :class:`casadi.Function` objects;
* :mod:`lsd_ocp.qss`, :mod:`lsd_ocp.ocp` -- the problems: QSS envelopes and laps, and the
  transient minimum-time OCP;
* :mod:`lsd_ocp.api`     -- the study API (cars, tracks, ``ggv``, ``qss_lap``, ``min_time_lap``,
  ``fit_passive``, ``simulate``, ``sweep``, ``report``, ``load``), re-exported here;
* :mod:`lsd_ocp.cli`     -- the ``lsd-ocp`` command line (parse, call, report).

The layers and where each cache lives are in ``docs/architecture.md``; the API in
``docs/api.md``.  ``import lsd_ocp`` stays light: the API is imported on first use of one of
its names.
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

#: The names of :mod:`lsd_ocp.api` re-exported here (imported on first use).
_API = ("Car", "ConfigError", "DiffMapResult", "Fit", "GGResult", "HandlingGrid", "InputError",
        "Lap", "LsdOcpError", "Phases", "QSSLap", "Result", "Simulation", "SolverError",
        "SweepResult", "Track", "diff_map", "fit_passive", "ggv", "load", "min_time_lap",
        "phases", "plot_envelopes", "plot_laps", "qss_lap", "report", "report_html", "simulate",
        "sweep")

__all__ = ["__version__", "clear_cache", *_API]


def clear_cache(namespace: str | None = None) -> None:
    """Forget the built models, compiled solvers and kept solutions of this process
    (everything, or one namespace of :data:`lsd_ocp.cache.CACHE`)."""
    from lsd_ocp.cache import clear

    clear(namespace)


def __getattr__(name: str):
    if name in _API:
        from lsd_ocp import api

        return getattr(api, name)
    raise AttributeError(f"module 'lsd_ocp' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_API])
