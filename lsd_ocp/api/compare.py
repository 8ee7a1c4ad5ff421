"""Runs side by side: lap runs aligned by distance along one track (time delta, sector times,
channel overlays), or GG-V maps overlaid per speed.

:func:`compare` takes QSS laps (:class:`~lsd_ocp.api.lap.QSSLap`, thesis Sec 5.3), transient
laps (:class:`~lsd_ocp.api.lap.Lap`, Ch. 7) or GG-V maps (:class:`~lsd_ocp.api.gg.GGResult`,
Ch. 5), or the result files holding them, and returns a :class:`Comparison`: its
:meth:`~Comparison.table` is the text ``lsd-ocp compare`` prints, its :meth:`~Comparison.plot`
the figures it writes.  Nothing is written here.  See docs/compare.md.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lsd_ocp.api.export import as_lap, lap_channels
from lsd_ocp.api.gg import GGResult, plot_envelopes
from lsd_ocp.api.lap import Lap, QSSLap
from lsd_ocp.api.result import Result, load
from lsd_ocp.api.track import Track
from lsd_ocp.config.lap import check_sectors
from lsd_ocp.errors import InputError
from lsd_ocp.plots import SAVEFIG
from lsd_ocp.results import save_figure

__all__ = ["LAP_FIGURES", "Comparison", "Run", "compare", "default_sectors", "same_track"]

#: The figures of a lap comparison (PNG suffixes), in order.
LAP_FIGURES = ("delta", "speed", "steer", "accel", "diff", "lock", "map")
#: The figures of a GG comparison.
GG_FIGURES = ("envelopes", "diff")

#: Two centrelines are the same track when they agree to this [m] plus this fraction of the
#: length at every one of :data:`_SAMPLES` points along them.
TRACK_TOL = (0.05, 1e-5)
_SAMPLES = 401


@dataclass(eq=False)
class Run:
    """One run of a comparison.

    Attributes
    ----------
    label : str
        How the table and legends name it (file stem, method, differential).
    result : QSSLap, Lap or GGResult
        The result compared.
    method : {"qss", "transient", "gg"}
    channels : dict
        Lap runs: the channels of :func:`lsd_ocp.api.export.lap_channels` (``time``,
        ``speed``, ``steer``, ...) interpolated onto :attr:`Comparison.s`; a channel the
        run lacks (a QSS lap has no steer) is absent.
    """

    label: str
    result: Any
    method: str
    channels: dict[str, np.ndarray] = field(default_factory=dict)
    #: The run's own distance and time samples [m], [s] (sector times are read off these).
    own: tuple[np.ndarray, np.ndarray] = field(default_factory=lambda: (np.zeros(0),
                                                                        np.zeros(0)))

    @property
    def lap_time(self) -> float:
        """Lap time [s] (laps)."""
        return float(self.result.lap_time)


def _method(res: Any) -> str:
    if isinstance(res, QSSLap):
        return "qss"
    if isinstance(res, Lap):
        return "transient"
    return "gg"


def _describe(res: Any) -> str:
    if isinstance(res, QSSLap):
        return f"qss, {res.differential or '?'} diff"
    if isinstance(res, Lap):
        return f"transient, {res.mode}"
    return f"gg, {res.envelopes.meta.get('diff', '?')} diff"


def _as_result(item: Any) -> tuple[Any, str]:
    """(result, label stem) of one input of :func:`compare`."""
    if isinstance(item, str | Path):
        res = load(item)
        if not isinstance(res, QSSLap | Lap | GGResult):
            raise InputError(f"{item}: kind: expected a lap or gg result file, got kind "
                             f"{res.kind!r}; compare takes QSS and transient laps or GG-V maps")
        return res, Path(item).stem
    if isinstance(item, QSSLap | Lap | GGResult):
        return item, str(item.name)
    kind = item.kind if isinstance(item, Result) else type(item).__name__
    raise InputError(f"compare: expected QSSLap, Lap or GGResult results or their files, got "
                     f"{kind!r}")


def _unique(labels: list[str]) -> list[str]:
    if len(set(labels)) == len(labels):
        return labels
    return [f"{i + 1}: {lab}" for i, lab in enumerate(labels)]


def same_track(a: Track, b: Track, label_a: str = "", label_b: str = "") -> None:
    """InputError (one line) unless ``a`` and ``b`` are the same track: both closed or both
    open, the same length and the same centreline (within :data:`TRACK_TOL` at
    :data:`_SAMPLES` points).  The names may differ (a copy of a track file with another
    friction is the same track)."""
    ga, gb = a.geometry, b.geometry
    L = float(ga.length)
    tol = TRACK_TOL[0] + TRACK_TOL[1] * L

    def what(t: Track) -> str:
        return f"track {t.name!r} ({t.length:.1f} m, {'closed' if t.closed else 'open'})"

    why = None
    if bool(ga.closed) != bool(gb.closed):
        why = "one is closed, the other open"
    elif abs(float(gb.length) - L) > tol:
        why = f"the lengths differ by {abs(float(gb.length) - L):.3g} m"
    else:
        s = np.linspace(0.0, L, _SAMPLES)
        xa, ya = ga.to_xy(s)
        xb, yb = gb.to_xy(s)
        gap = float(np.max(np.hypot(xa - xb, ya - yb)))
        if gap > tol:
            why = f"the centrelines are up to {gap:.3g} m apart"
    if why:
        raise InputError(f"{label_b or b.path}: ran on {what(b)}, {label_a or a.path} on "
                         f"{what(a)}: {why}; compare needs runs on the same track")


def default_sectors(length: float) -> np.ndarray:
    """Thirds of the lap: the boundaries ``length / 3`` and ``2 length / 3`` [m]."""
    return np.array([length / 3.0, 2.0 * length / 3.0])


def _sectors(sectors: Any, track: Track) -> np.ndarray:
    L = float(track.length)
    if sectors is None:
        own = track.config.sectors
        if own is None:
            return default_sectors(L)
        check_sectors(own, L, track.path)
        return np.asarray(own, dtype=float)
    try:
        b = np.asarray(list(sectors), dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"sectors: expected a list of sector boundaries in metres, got "
                         f"{sectors!r}") from None
    if b.ndim != 1 or b.size == 0:
        raise InputError("sectors: expected a list of increasing sector boundaries in metres, "
                         "got an empty list (None: the track file's, else thirds of the lap)")
    if not np.all(np.isfinite(b)) or np.any(np.diff(b) <= 0):
        raise InputError(f"sectors: expected strictly increasing finite sector boundaries in "
                         f"metres, got {b.tolist()}")
    if b[0] <= 0.0 or b[-1] >= L:
        raise InputError(f"sectors: expected sector boundaries inside the lap, 0 < s < "
                         f"{L:.6g} m, got {b.tolist()}")
    return b


def _align(ch: dict, s_ref: np.ndarray) -> dict[str, np.ndarray]:
    s = ch["distance"].data
    out = {}
    for name, c in ch.items():
        if name == "lock_state":
            out[name] = np.round(np.interp(s_ref, s, c.data.astype(float))).astype(np.int8)
        else:
            out[name] = np.interp(s_ref, s, c.data)
    return out


@dataclass(eq=False)
class Comparison:
    """Runs compared (see :func:`compare`).

    Attributes
    ----------
    kind : {"lap", "gg"}
    runs : list of Run
        The first is the reference.
    s : ndarray
        Lap runs: the reference's distance grid [m] every run is interpolated onto.
    sectors : ndarray
        Lap runs: the sector boundaries [m] (inside the lap; sector k runs from boundary
        k - 1 to k, the first from the start, the last to the end).
    track : Track or None
        Lap runs: the track (the reference run's).
    """

    kind: str
    runs: list[Run]
    s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sectors: np.ndarray = field(default_factory=lambda: np.zeros(0))
    track: Track | None = None

    @property
    def reference(self) -> Run:
        """The first run."""
        return self.runs[0]

    @property
    def labels(self) -> list[str]:
        return [r.label for r in self.runs]

    def delta(self, i: int) -> np.ndarray:
        """Time delta of run ``i`` against the reference along :attr:`s`,
        ``t_i(s) - t_ref(s)`` [s] (positive: run ``i`` is behind)."""
        self._laps_only("delta")
        return self.runs[i].channels["time"] - self.reference.channels["time"]

    @property
    def lap_times(self) -> np.ndarray:
        """Lap times [s] by run."""
        self._laps_only("lap_times")
        return np.array([r.lap_time for r in self.runs])

    def sector_times(self) -> np.ndarray:
        """Sector times [s], runs x sectors: the time between consecutive boundaries (the
        start, :attr:`sectors`, the end), read off each run's own time samples at those
        distances (not the reference's grid); each row sums to the run's lap time."""
        self._laps_only("sector_times")
        edges = np.r_[self.s[0], self.sectors, self.s[-1]]
        return np.array([np.diff(np.interp(edges, *r.own)) for r in self.runs])

    def _laps_only(self, what: str) -> None:
        if self.kind != "lap":
            raise InputError(f"{what}: a comparison of GG-V maps has no lap times")

    # -- text ---------------------------------------------------------------------------------
    def table(self) -> str:
        """The text table: lap times, sector times and deltas against the first run (laps),
        or envelope areas and peak lateral accelerations per speed (GG-V maps)."""
        return self._lap_table() if self.kind == "lap" else self._gg_table()

    def _lap_table(self) -> str:
        tr = self.track
        st = self.sector_times()
        lt = self.lap_times
        n = st.shape[1]
        w = max(12, *(len(lab) for lab in self.labels))
        where = ", ".join(f"{b:g}" for b in self.sectors)
        head = [f"compare on {tr.name} ({tr.length:.1f} m, {'closed' if tr.closed else 'open'}),"
                f" {len(self.runs)} run(s); sector boundaries at {where} m; deltas against run 1",
                f"  {'#':>2}  {'run':<{w}} {'lap [s]':>9} {'Δ [s]':>8}"
                + "".join(f" {f'S{k + 1} [s]':>9} {f'ΔS{k + 1}':>7}" for k in range(n))]
        rows = []
        for i, r in enumerate(self.runs):
            d = lt[i] - lt[0]
            cells = "".join(f" {st[i, k]:9.3f} {st[i, k] - st[0, k]:+7.3f}" for k in range(n))
            rows.append(f"  {i + 1:>2}  {r.label:<{w}} {lt[i]:9.3f} {d:+8.3f}{cells}")
        return "\n".join(head + rows)

    def _gg_table(self) -> str:
        speeds = sorted({float(U) for r in self.runs for U in r.result.speeds})
        w = max(12, *(len(lab) for lab in self.labels))
        head = [f"compare GG-V maps, {len(self.runs)} map(s); areas [(m/s2)2] and peak a_y "
                "[m/s2] per speed; deltas against map 1",
                f"  {'#':>2}  {'map':<{w}}" + "".join(f" {f'A({U:g})':>9} {'Δ':>7} {'ay_pk':>6}"
                                                       for U in speeds)]
        ref = {row["speed"]: row for row in self.reference.result.summary()}
        rows = []
        for i, r in enumerate(self.runs):
            mine = {row["speed"]: row for row in r.result.summary()}
            cells = ""
            for U in speeds:
                row = next((v for k, v in mine.items() if abs(k - U) < 1e-9), None)
                r0 = next((v for k, v in ref.items() if abs(k - U) < 1e-9), None)
                if row is None:
                    cells += f" {'-':>9} {'':>7} {'-':>6}"
                    continue
                d = f"{row['area'] - r0['area']:+7.2f}" if r0 is not None else f"{'':>7}"
                cells += f" {row['area']:9.2f} {d} {row['ay_peak']:6.2f}"
            rows.append(f"  {i + 1:>2}  {r.label:<{w}}{cells}")
        return "\n".join(head + rows)

    def __str__(self) -> str:
        return self.table()

    # -- figures ------------------------------------------------------------------------------
    @property
    def figure_names(self) -> tuple[str, ...]:
        """The names of :meth:`plot`'s figures (their PNG suffixes)."""
        return LAP_FIGURES if self.kind == "lap" else GG_FIGURES

    def plot(self, **options: Any) -> dict[str, Any]:
        """Matplotlib figures by name; nothing is written.

        Laps: ``delta`` (time delta against distance, sector boundaries marked), ``speed``,
        ``steer``, ``accel`` (a_x and a_y), ``diff`` (T_lock and N_diff), ``lock`` (the lock
        state) and ``map`` (the centreline coloured by where each run gains or loses time
        against the reference, d(Δt)/ds).  A channel a run lacks (a QSS lap has no steer,
        T_lock, N_diff or lock state) is drawn for the runs that have it; the legend names
        the runs without it.  GG-V maps: ``envelopes`` (one panel per speed, the maps
        overlaid) and ``diff`` (the differential along the envelopes).  ``title`` replaces the
        figures' title.
        """
        if self.kind == "gg":
            envs = [GGResult(car=r.result.car,
                             envelopes=dataclasses.replace(r.result.envelopes, name=r.label))
                    for r in self.runs]
            figs = plot_envelopes(envs)
            return {"envelopes": figs[""], "diff": figs["diff"]}
        title = options.get("title") or (f"{self.track.name}: "
                                         + " vs ".join(self.labels[:4])
                                         + (" ..." if len(self.runs) > 4 else ""))
        return {
            "delta": self._delta_figure(title),
            "speed": self._trace_figure(title, [("speed", "speed [m/s]", 1.0)]),
            "steer": self._trace_figure(title, [("steer", "steer δ [deg]", np.degrees(1.0))]),
            "accel": self._trace_figure(title, [("a_x", "a_x [m/s²]", 1.0),
                                                ("a_y", "a_y [m/s²]", 1.0)]),
            "diff": self._trace_figure(title, [("T_lock", "T_lock [N m]", 1.0),
                                               ("N_diff", "N_diff [N m]", 1.0)]),
            "lock": self._lock_figure(title),
            "map": self._map_figure(title),
        }

    def save_plots(self, stem: str | Path, **options: Any) -> list[Path]:
        """Write :meth:`plot`'s figures as ``<stem>_<name>.png`` (atomic, as every lsd-ocp
        PNG, :data:`lsd_ocp.plots.SAVEFIG`); returns the paths."""
        import matplotlib.pyplot as plt

        out = []
        for name, fig in self.plot(**options).items():
            try:
                out.append(save_figure(fig, Path(f"{stem}_{name}.png"), **SAVEFIG))
            finally:
                plt.close(fig)
        return out

    def _sector_lines(self, ax: Any) -> None:
        for b in self.sectors:
            ax.axvline(b, color="0.6", lw=0.8, ls="--")

    def _delta_figure(self, title: str) -> Any:
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(9, 4))
        for i, r in enumerate(self.runs):
            ax.plot(self.s, self.delta(i), color=f"C{i}", label=r.label)
        self._sector_lines(ax)
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_xlabel("distance s [m]")
        ax.set_ylabel(f"Δt vs {self.reference.label} [s]")
        ax.set_title(f"{title}\ntime delta (above 0: behind the reference)", fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        return fig

    def _missing(self, ax: Any, name: str) -> None:
        for i, r in enumerate(self.runs):
            if name not in r.channels:
                ax.plot([], [], color=f"C{i}", ls=":",
                        label=f"{r.label}: no {name} ({r.method} lap)")

    def _trace_figure(self, title: str, panels: list[tuple[str, str, float]]) -> Any:
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(len(panels), 1, figsize=(9, 2.2 + 2.2 * len(panels)),
                                 sharex=True, squeeze=False)
        for ax, (name, ylabel, scale) in zip(axes[:, 0], panels, strict=True):
            for i, r in enumerate(self.runs):
                if name in r.channels:
                    ax.plot(self.s, scale * r.channels[name], color=f"C{i}", label=r.label)
            self._missing(ax, name)
            self._sector_lines(ax)
            ax.set_ylabel(ylabel)
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
        axes[-1, 0].set_xlabel("distance s [m]")
        axes[0, 0].set_title(title, fontsize=9)
        fig.tight_layout()
        return fig

    def _lock_figure(self, title: str) -> Any:
        import matplotlib.pyplot as plt

        n = len(self.runs)
        fig, ax = plt.subplots(figsize=(9, 1.6 + 0.6 * n))
        for i, r in enumerate(self.runs):
            base = 1.5 * (n - 1 - i)
            if "lock_state" in r.channels:
                ax.fill_between(self.s, base, base + r.channels["lock_state"], step="mid",
                                color=f"C{i}", alpha=0.7, label=f"{r.label}: locked")
            else:
                ax.plot([], [], color=f"C{i}", ls=":",
                        label=f"{r.label}: no lock state ({r.method} lap)")
        self._sector_lines(ax)
        ax.set_yticks([1.5 * (n - 1 - i) + 0.5 for i in range(n)],
                      [f"#{i + 1}" for i in range(n)])
        ax.set_ylim(-0.25, 1.5 * (n - 1) + 1.25)
        ax.set_xlabel("distance s [m]")
        ax.set_title(f"{title}\nlock state (filled: driven axle locked)", fontsize=9)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
        fig.tight_layout()
        return fig

    def _map_figure(self, title: str) -> Any:
        import matplotlib.pyplot as plt
        from matplotlib.collections import LineCollection

        others = list(range(1, len(self.runs))) or [0]
        cols = min(len(others), 2)
        rows = int(np.ceil(len(others) / cols))
        fig, axes = plt.subplots(rows, cols, figsize=(6 * cols, 5 * rows), squeeze=False)
        geo = self.track.geometry
        xc, yc = geo.to_xy(self.s)
        xl, yl, xr, yr = geo.edges()
        pts = np.column_stack([xc, yc]).reshape(-1, 1, 2)
        segs = np.concatenate([pts[:-1], pts[1:]], axis=1)
        rates = [np.gradient(self.delta(i), self.s) * 1e3 for i in others]
        lim = max(max(float(np.max(np.abs(r))) for r in rates), 1e-9)
        for k, (i, rate) in enumerate(zip(others, rates, strict=True)):
            ax = axes[k // cols][k % cols]
            ax.plot(xl, yl, color="0.7", lw=0.6)
            ax.plot(xr, yr, color="0.7", lw=0.6)
            lc = LineCollection(segs, cmap="RdYlGn_r", norm=plt.Normalize(-lim, lim), lw=3)
            lc.set_array(0.5 * (rate[:-1] + rate[1:]))
            ax.add_collection(lc)
            ax.plot(xc[0], yc[0], "ko", ms=4)
            for b in self.sectors:
                xb, yb = geo.to_xy(b)
                ax.plot(xb, yb, "k|", ms=10)
            ax.set_aspect("equal")
            ax.autoscale()
            ax.set_title(f"{self.runs[i].label} vs {self.reference.label}: "
                         f"{self.delta(i)[-1]:+.3f} s" if i else f"{self.reference.label} "
                         "(reference only)", fontsize=9)
            fig.colorbar(lc, ax=ax, shrink=0.8,
                         label="d(Δt)/ds [ms/m] (green: gains, red: loses)")
        for k in range(len(others), rows * cols):
            axes[k // cols][k % cols].axis("off")
        fig.suptitle(f"{title}\nwhere the time is gained against the reference", fontsize=9)
        fig.tight_layout()
        return fig


def compare(results: list[Any], *, sectors: Any = None) -> Comparison:
    """Compare runs: lap runs aligned by distance along one track, or GG-V maps per speed.

    Parameters
    ----------
    results : list of QSSLap, Lap, GGResult, str or Path
        The runs (a path is loaded with :func:`lsd_ocp.load`); the first is the reference.
        Either all laps (QSS and transient may mix) on the same track, or all GG-V maps.
        One run is allowed (its deltas are zero).
    sectors : list of float, optional
        Sector boundaries [m] along the centreline, strictly increasing inside the lap;
        default: the reference lap's track file ``sectors:`` (read from the lap's stored
        config), else thirds of the lap.

    Returns
    -------
    Comparison
        Laps: every run's channels interpolated (linearly in distance) onto the reference's
        distance grid, so that ``delta(i) = t_i(s) - t_ref(s)`` ends at the lap-time
        difference.

    Raises
    ------
    InputError
        No runs; a file that is missing or holds another kind; a GG-V map among laps; laps
        on different tracks (closed/open, length or centreline, :func:`same_track`); bad
        ``sectors``.
    ConfigError
        The track file's ``sectors`` are not inside the lap.
    """
    items = results
    if isinstance(items, str | Path | Result):
        items = [items]
    if not items:
        raise InputError("compare: expected at least one lap or gg result")
    loaded = [_as_result(it) for it in items]
    labels = _unique([f"{stem} ({_describe(res)})" for res, stem in loaded])
    kinds = ["gg" if isinstance(res, GGResult) else "lap" for res, _ in loaded]
    if len(set(kinds)) > 1:
        i = kinds.index("gg" if kinds[0] == "lap" else "lap")
        raise InputError(f"{items[i]}: a {kinds[i]} result among {kinds[0]} results: compare "
                         "takes lap results (QSS or transient) or GG-V maps, not both")
    if kinds[0] == "gg":
        if sectors is not None:
            raise InputError("sectors: GG-V maps have no sectors (sectors go with laps)")
        return Comparison("gg", [Run(lab, res, "gg") for (res, _), lab in
                                 zip(loaded, labels, strict=True)])
    laps = [as_lap(res, "compare") for res, _ in loaded]
    tracks = [lp.track for lp in laps]
    for k in range(1, len(laps)):
        same_track(tracks[0], tracks[k], labels[0], labels[k])
    chans = [lap_channels(lp) for lp in laps]
    s_ref = np.asarray(chans[0]["distance"].data, dtype=float)
    runs = [Run(lab, lp, _method(lp), _align(ch, s_ref),
                (np.asarray(ch["distance"].data, dtype=float),
                 np.asarray(ch["time"].data, dtype=float)))
            for lp, lab, ch in zip(laps, labels, chans, strict=True)]
    return Comparison("lap", runs, s_ref, _sectors(sectors, tracks[0]), tracks[0])
