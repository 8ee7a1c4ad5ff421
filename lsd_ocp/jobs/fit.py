"""``lsd-ocp fit-passive``: fit a passive plate LSD to an optimal torque-bias history (issue 6).

Load -> check the outputs -> :func:`lsd_ocp.api.fit.fit_passive` (the fit and, with
``verify=True``, the source study re-run in memory) -> write the differential YAML (accepted as
is by ``check``, ``gg --diff`` and ``lap --diff``), the HDF5 file (``kind = fit``) and the PNG.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lsd_ocp.api.fit import Fit, fit_passive
from lsd_ocp.fit.plate_fit import PlateFit, SpeedTrend
from lsd_ocp.jobs.common import check_outputs

__all__ = ["FitJob", "run_fit"]


@dataclass
class FitJob:
    """What one ``fit-passive`` run produced.

    Attributes
    ----------
    table : str
        The printed report.
    files : list of Path
        YAML, HDF5 and PNG written.
    params : dict
        Fitted values of the pooled fit, name -> value in display units (deg, Nm, 1).
    metrics : dict
        Of the pooled fit: ``rmse`` [Nm] and ``nmse`` [%] over the slipping points,
        ``n_points``, ``n_locked``, ``locked_met`` (share of locked needs met) [1],
        ``locked_shortfall`` [Nm], ``rmse_all`` (every point as a value) [Nm], ``wall_time``
        [s].
    verify : dict or None
        :attr:`lsd_ocp.api.fit.Fit.verification`.
    fit : PlateFit
        The pooled fit.
    bin_fits : list of PlateFit
        Per speed bin (GG input with more than one speed), else empty.
    trend : dict
        Speed trends of the preloads (name -> SpeedTrend), GG input only.
    result : Fit
        The API result the files were written from.
    """

    table: str
    files: list[Path]
    params: dict[str, float]
    metrics: dict[str, float]
    verify: dict[str, Any] | None
    fit: PlateFit
    bin_fits: list[PlateFit] = field(default_factory=list)
    bin_speeds: list[float] = field(default_factory=list)
    trend: dict[str, SpeedTrend] = field(default_factory=dict)
    yaml_text: str = ""
    result: Fit | None = None


def run_fit(results_path: str | Path, *, output_yaml: str | Path | None = None,
            verify: bool = False) -> FitJob:
    """Fit a passive plate LSD to the optimal bias of a ``gg`` or ``lap`` result file.

    Parameters
    ----------
    results_path : str or Path
        HDF5 result of ``lsd-ocp gg`` (active diff) or ``lsd-ocp lap --method transient``.
    output_yaml : str or Path, optional
        Differential YAML to write (default ``<results stem>_fit.yaml`` beside the input); the
        HDF5 (``*_fit.h5``) and PNG (``*_fit.png``) go beside it.
    verify : bool
        Re-run the source study in memory with the fitted, open and locked differentials
        (see :func:`lsd_ocp.api.fit.fit_passive`).

    Raises
    ------
    InputError
        Wrong kind of result, unconverged source run, too few points.
    """
    t0 = time.perf_counter()
    src = Path(results_path)
    yaml_path = (Path(output_yaml) if output_yaml is not None
                 else src.with_name(f"{src.stem}_fit.yaml"))
    stem = yaml_path.with_suffix("")
    h5_path = (stem.with_name(f"{stem.name}.h5") if yaml_path.suffix != ".h5"
               else stem.with_name(f"{stem.name}_fit.h5"))
    png_stem = stem.with_name(stem.name)
    check_outputs(yaml_path, [h5_path, Path(f"{png_stem}.png")], inputs=[src],
                  suffixes=(".yaml", ".yml"))
    fit = fit_passive(src, verify=verify)
    fit.save_yaml(yaml_path)
    h5 = fit.to_hdf5(h5_path)
    png = fit.save_plots(png_stem)[0]
    metrics = {**fit.metrics, "wall_time": time.perf_counter() - t0}
    return FitJob(table=fit.report(), files=[yaml_path, h5, png], params=fit.params,
                  metrics=metrics, verify=fit.verification, fit=fit.fit,
                  bin_fits=fit.bin_fits, bin_speeds=fit.bin_speeds, trend=fit.trend,
                  yaml_text=fit.yaml_text, result=fit)
