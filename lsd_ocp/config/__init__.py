"""YAML configuration: schema (pydantic) and loader.

Use :func:`load_car` for a car file and :func:`load_diff` for a differential file; both raise
:class:`lsd_ocp.errors.ConfigError` with one line per problem.  The schema lives in the
submodules ``vehicle``, ``tyre``, ``differential``, ``track``, ``car`` and ``sweep``; the loader
in ``loader``, the ``.tir`` reader in ``tir``, dotted key paths in ``overrides``, and the SI
parameter records the models take (with their static algebra) in ``clutch``, ``plate_params``
and ``viscous_params``.  Nothing here imports the models or anything above them.  (Imports are
deferred so that each submodule can be imported on its own.)
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from lsd_ocp.config.car import CarConfig
    from lsd_ocp.config.differential import DiffConfig


def load_car(path: str | Path) -> CarConfig:
    """Load and validate a car config file (sections may reference other files)."""
    from lsd_ocp.config.car import CarConfig
    from lsd_ocp.config.loader import load

    return load(path, CarConfig)


def load_diff(path: str | Path) -> DiffConfig:
    """Load and validate a differential config file (the ``differential:`` section alone)."""
    from lsd_ocp.config.differential import DiffConfig
    from lsd_ocp.config.loader import load

    return load(path, DiffConfig)
