"""Locking-torque maps of a differential (``lsd-ocp diff-map``): numbers and plots.

:func:`compute_diff_map` evaluates the quasi-static ``diff`` Function
(:func:`lsd_ocp.models.differential.build_differential`, ``dynamic=False``) over an
input-torque x differential-speed grid, as in thesis Figs 3.8 and 3.22, and the locking torque
against the input-torque magnitude for the drive and coast ramps at the rig's 40 rpm, as in
Fig 3.2, with the regime boundaries t_p1, t_p2 of plate types.  :func:`make_diff_map_figure`
draws both (and writes nothing).  The study API's result (:mod:`lsd_ocp.api.diffmap`) writes
the HDF5 and PNG from :meth:`DiffMap.arrays` and :meth:`DiffMap.attrs`.

Torques are lsd-ocp's full left/right difference (``docs/differential.md``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lsd_ocp.models.differential import RPM, build_differential

__all__ = ["DEFAULT_DW", "DEFAULT_T_IN", "SAVEFIG", "DiffMap", "compute_diff_map",
           "make_diff_map_figure"]

#: Default input-torque axis [Nm] (drive > 0, coast < 0).
DEFAULT_T_IN = np.linspace(-1500.0, 1500.0, 121)
#: Default differential-speed axis [rad/s]: 0 to 100 rpm.
DEFAULT_DW = np.linspace(0.0, 100.0 * RPM, 51)
#: Differential speed of the T_lock - T_in curves [rad/s] (the 40 rpm of the rig tests).
CURVE_DW = 40.0 * RPM
#: ``savefig`` options of the ``diff-map`` PNG.
SAVEFIG = {"dpi": 110}


@dataclass(frozen=True, eq=False)
class DiffMap:
    """Locking-torque maps of one differential (arrays in SI units).

    Attributes
    ----------
    kind : str
        Differential type.
    T_in : numpy.ndarray
        Input-torque axis (n_T,) [Nm].
    dw : numpy.ndarray
        Differential-speed axis (n_w,) [rad/s].
    T_bias : numpy.ndarray
        T_left - T_right on the grid (n_T, n_w) [Nm].
    T_lock : numpy.ndarray
        |T_bias| on the grid (n_T, n_w) [Nm].
    T_cap : numpy.ndarray
        Clutch capacity on the grid (n_T, n_w) [Nm].
    T_in_curve : numpy.ndarray
        Input-torque magnitude of the curves (n_c,) [Nm].
    T_lock_drive, T_lock_coast : numpy.ndarray
        |T_bias| at ``+T_in_curve`` (drive ramp) and ``-T_in_curve`` (coast ramp), at
        ``dw_curve`` (n_c,) [Nm].
    dw_curve : float
        Differential speed of the curves [rad/s].
    boundaries : dict
        ``t_p1_drive``, ``t_p2_drive``, ``t_p1_coast``, ``t_p2_coast`` [Nm] (plate types, at the
        friction of ``dw_curve``); empty otherwise.
    pressure : float or None
        Clutch pressure used for the active diff [Pa] (its maximum), else None.
    """

    kind: str
    T_in: np.ndarray
    dw: np.ndarray
    T_bias: np.ndarray
    T_lock: np.ndarray
    T_cap: np.ndarray
    T_in_curve: np.ndarray
    T_lock_drive: np.ndarray
    T_lock_coast: np.ndarray
    dw_curve: float
    boundaries: dict[str, float] = field(default_factory=dict)
    pressure: float | None = None

    def arrays(self) -> dict[str, tuple[np.ndarray, str, tuple[str, ...]]]:
        """``name -> (array, units, dims)`` for the generic HDF5 writer."""
        grid = ("T_in", "dw")
        return {
            "T_in": (self.T_in, "Nm", ("T_in",)),
            "dw": (self.dw, "rad/s", ("dw",)),
            "T_bias": (self.T_bias, "Nm", grid),
            "T_lock": (self.T_lock, "Nm", grid),
            "T_cap": (self.T_cap, "Nm", grid),
            "T_in_curve": (self.T_in_curve, "Nm", ("T_in_curve",)),
            "T_lock_drive": (self.T_lock_drive, "Nm", ("T_in_curve",)),
            "T_lock_coast": (self.T_lock_coast, "Nm", ("T_in_curve",)),
        }

    def attrs(self) -> dict[str, Any]:
        """Scalar metadata (HDF5 attributes): type, curve speed, regime boundaries [Nm]."""
        out: dict[str, Any] = {
            "kind": self.kind,
            "dw_curve": float(self.dw_curve),
            "dw_curve_units": "rad/s",
            "torque_convention": "T_bias = T_left - T_right (full difference); T_lock = |T_bias|",
        }
        for k, v in self.boundaries.items():
            out[k] = float(v)
        if self.boundaries:
            out["boundaries_units"] = "Nm"
        if self.pressure is not None:
            out["pressure"] = float(self.pressure)
            out["pressure_units"] = "Pa"
        return out


def compute_diff_map(cfg: Any, T_in: Any = None, dw: Any = None) -> DiffMap:
    """Evaluate the quasi-static differential over a T_in x dw grid and the T_lock-T_in curves.

    Parameters
    ----------
    cfg : DiffConfig
        A validated ``differential:`` section.
    T_in : array_like, optional
        Input-torque axis [Nm] (default :data:`DEFAULT_T_IN`).
    dw : array_like, optional
        Differential-speed axis [rad/s] (default :data:`DEFAULT_DW`, 0-100 rpm).

    Returns
    -------
    DiffMap
        The maps; the active diff is evaluated at its maximum pressure.
    """
    T_ax = np.asarray(DEFAULT_T_IN if T_in is None else T_in, dtype=float).ravel()
    w_ax = np.asarray(DEFAULT_DW if dw is None else dw, dtype=float).ravel()
    model = build_differential(cfg, dynamic=False)
    u = model.u_ub if model.n_u else np.zeros(0)
    TT, WW = np.meshgrid(T_ax, w_ax, indexing="ij")

    def evaluate(t: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = t.size
        fmap = model.function.map(n)
        res = fmap(T_in=t.reshape(1, -1), dw=w.reshape(1, -1), x=np.zeros((0, n)),
                   u=np.tile(u.reshape(-1, 1), (1, n)))
        return np.array(res["T_bias"]).ravel(), np.array(res["T_cap"]).ravel()

    T_bias, T_cap = evaluate(TT.ravel(), WW.ravel())
    T_bias = T_bias.reshape(TT.shape)
    T_cap = T_cap.reshape(TT.shape)

    T_c = np.unique(np.abs(T_ax))
    w_c = np.full(T_c.shape, CURVE_DW)
    b_drive, _ = evaluate(T_c, w_c)
    b_coast, _ = evaluate(-T_c, w_c)

    boundaries: dict[str, float] = {}
    if cfg.type in ("plate", "vcp"):
        from lsd_ocp.config.clutch import clutch_friction

        plate = cfg.plate_params() if cfg.type == "vcp" else cfg.params()
        # at the curves' slip speed (speed_load: at the reference load instead)
        mu = clutch_friction(CURVE_DW, plate.friction.clamp_force_ref, plate.friction)
        boundaries = plate.boundaries(float(mu))
    return DiffMap(
        kind=cfg.type,
        T_in=T_ax,
        dw=w_ax,
        T_bias=T_bias,
        T_lock=np.abs(T_bias),
        T_cap=T_cap,
        T_in_curve=T_c,
        T_lock_drive=np.abs(b_drive),
        T_lock_coast=np.abs(b_coast),
        dw_curve=CURVE_DW,
        boundaries=boundaries,
        pressure=float(u[0]) if model.n_u else None,
    )


def make_diff_map_figure(diff_map: DiffMap) -> Any:
    """Filled contour of T_lock over (T_in, dw) and the T_lock - |T_in| curves (Figs 3.8 /
    3.22 and 3.2); nothing is written (save with :data:`SAVEFIG`).

    Uses matplotlib's Agg canvas directly (no global backend change, no pyplot state).

    Parameters
    ----------
    diff_map : DiffMap
        Result of :func:`compute_diff_map`.

    Returns
    -------
    matplotlib.figure.Figure
        The two-panel figure.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    m = diff_map
    fig = Figure(figsize=(12.0, 4.8), layout="constrained")
    FigureCanvasAgg(fig)
    ax1, ax2 = fig.subplots(1, 2)
    levels = 20 if np.ptp(m.T_lock) > 0 else [m.T_lock.min() - 1.0, m.T_lock.min() + 1.0]
    cs = ax1.contourf(m.T_in, m.dw / RPM, m.T_lock.T, levels=levels, cmap="viridis")
    fig.colorbar(cs, ax=ax1, label=r"locking torque $T_{lock}=|T_L-T_R|$ (Nm)")
    ax1.set_xlabel(r"input torque $T_{in}$ (Nm)   [coast < 0 < drive]")
    ax1.set_ylabel(r"differential speed $|\omega_L-\omega_R|$ (rpm)")
    title = f"{m.kind} differential"
    if m.pressure is not None:
        title += f" at {m.pressure / 1e5:.0f} bar"
    ax1.set_title(title)

    ax2.plot(m.T_in_curve, m.T_lock_drive, label="drive ramp ($T_{in} > 0$)", color="C3")
    ax2.plot(m.T_in_curve, m.T_lock_coast, label="coast ramp ($T_{in} < 0$)", color="C0")
    styles = {"t_p1": ":", "t_p2": "--"}
    for name, value in m.boundaries.items():
        if value <= 0.0:
            continue  # the transition already covers T_in = 0
        key, side = name.rsplit("_", 1)
        ax2.axvline(value, ls=styles[key], color="C3" if side == "drive" else "C0", lw=1.0,
                    label=f"${key[0]}_{{{key[2:]}}}$ {side} = {value:.0f} Nm")
    ax2.set_xlabel(r"input torque magnitude $|T_{in}|$ (Nm)")
    ax2.set_ylabel(r"locking torque $T_{lock}$ (Nm)")
    ax2.set_title(f"at {m.dw_curve / RPM:.0f} rpm differential speed")
    ax2.grid(True, alpha=0.3)
    ax2.legend(fontsize=8, loc="upper left")
    return fig
