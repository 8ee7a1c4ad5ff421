"""One self-contained, interactive HTML report of lap and GG-V results (issue 19 item 2).

:func:`report` writes one HTML file that opens in any browser with no network: plotly's
JavaScript is inlined once in the page and every figure draws from it.  The page holds

* a summary table of the runs (kind, track or car, differential, lap time, converged);
* the track map of each track coloured by speed, with the channels of each point on hover;
* the channels against distance (speed, a_x, a_y, steer, T_lock, N_diff where a run has
  them) as subplots sharing their distance axis, so zooming one zooms all, the runs overlaid;
* the GG-V envelopes (thesis Ch. 5) of the GG results and of the QSS laps' stored maps, one
  panel per speed, and the GG-V surface (a_y, a_x, U) of each map;
* the differential's locking torque over each transient lap (Eq 7.3) with its lock state, and
  along the envelopes of the GG results;
* the resolved config each run was computed from (the file's stored ``config_yaml``).

QSS laps (Sec 5.3), transient laps (Ch. 7) and GG results may be mixed.  :func:`report_html`
builds the page without writing it.
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lsd_ocp.api.gg import GGResult
from lsd_ocp.api.lap import Lap, QSSLap
from lsd_ocp.api.result import Result, load
from lsd_ocp.errors import ConfigError, InputError

__all__ = ["ReportRun", "report", "report_html", "report_runs", "summary_rows"]

#: The locked band of a transient lap's lock state, |omega_L - omega_R| [rad/s]
#: (:data:`lsd_ocp.ocp.result.LOCK_THRESHOLD`).
_LOCK_BAND = 0.1

#: The channels of the traces against distance: name, axis title.  A run shows the ones it has.
_TRACES = [
    ("speed", "speed [m/s]"),
    ("a_x", "a_x [m/s²]"),
    ("a_y", "a_y [m/s²]"),
    ("steer", "steer δ [deg]"),
    ("T_lock", "T_lock [N m]"),
    ("N_diff", "N_diff [N m]"),
]

#: Hover lines of the map: channel, format, unit.
_HOVER = [
    ("s", ".1f", "m"), ("t", ".3f", "s"), ("speed", ".2f", "m/s"), ("a_x", ".2f", "m/s²"),
    ("a_y", ".2f", "m/s²"), ("steer", ".2f", "deg"), ("T_lock", ".0f", "N m"),
    ("N_diff", ".0f", "N m"),
]

_PALETTE = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2",
            "#17becf", "#7f7f7f", "#bcbd22"]
_SYMBOLS = ["circle", "diamond", "square", "triangle-up", "cross", "x", "star", "hexagon"]
_SCALES = ["Viridis", "Plasma", "Cividis", "Inferno", "Magma"]
_CONFIG = {"displaylogo": False, "responsive": True}


@dataclass
class ReportRun:
    """One result of the report with its label, colour and the file it was read from
    (``""``: in memory); :func:`report_runs` makes them."""

    label: str
    result: Result
    source: str
    colour: str

    @property
    def is_lap(self) -> bool:
        return isinstance(self.result, QSSLap | Lap)


# ------------------------------------------------------------------------------------------
# The runs and their channels
# ------------------------------------------------------------------------------------------
def _label(res: Result) -> str:
    if isinstance(res, QSSLap):
        return f"{res.name} qss"
    if isinstance(res, Lap):
        return f"{res.name} {res.mode}"
    return getattr(res, "name", res.kind)


def report_runs(items: Sequence[Result | str | Path]) -> list[ReportRun]:
    """The runs of a report: the results of ``items`` (paths are read with :func:`load`, runs
    are kept as they are), each labelled (the file's stem, or the track and mode), the labels
    made unique, each with its colour.

    Raises
    ------
    InputError
        No items, a missing or unreadable file, or a result that is neither a lap nor a GG
        map (one line naming the file).
    """
    if isinstance(items, str | Path | Result | ReportRun) or not items:
        raise InputError("report: expected a list of one or more lap or gg results (or their "
                         "files)")
    runs: list[ReportRun] = []
    seen: dict[str, int] = {}
    for k, item in enumerate(items):
        if isinstance(item, ReportRun):
            res, source, label = item.result, item.source, item.label
        elif isinstance(item, str | Path):
            res, source, label = load(item), str(item), Path(item).stem
        elif isinstance(item, Result):
            res, source, label = item, "", _label(item)
        else:
            raise InputError(f"report: results[{k}]: expected a lap or gg result or the path of "
                             f"its file, got {type(item).__name__}")
        if not isinstance(res, QSSLap | Lap | GGResult):
            where = source or f"report: results[{k}]"
            raise InputError(f"{where}: kind: expected a lap (qss or transient) or gg result "
                             f"file, got kind {res.kind!r}")
        seen[label] = seen.get(label, 0) + 1
        if seen[label] > 1:
            label = f"{label} ({seen[label]})"
        runs.append(ReportRun(label, res, source, _PALETTE[k % len(_PALETTE)]))
    return runs


def _report_channels(lap: QSSLap | Lap) -> dict[str, np.ndarray]:
    """The report's channels of a lap on its own points (the names of its axes and hovers;
    :func:`lsd_ocp.api.export.lap_channels` is the export's, with units and a closed lap's
    closing point), SI except ``steer`` [deg]: ``s``,
    ``t``, ``speed``, ``a_x``, ``a_y`` for every lap (a QSS lap's tangential and lateral
    accelerations, Sec 5.3), and ``steer``, ``T_lock`` ((T3 - T4)/2, Eq 7.3), ``N_diff``,
    ``dw`` (omega_L - omega_R of the driven axle), ``lock_state`` for a transient lap (Ch. 7);
    ``x``, ``y`` of the line driven (a transient lap's racing line, a QSS lap's ``qss.line``)
    where the result holds them."""
    if isinstance(lap, QSSLap):
        out = {"s": np.asarray(lap.s, float), "t": np.asarray(lap.t, float),
               "speed": np.asarray(lap.U, float), "a_x": np.asarray(lap.ax, float),
               "a_y": np.asarray(lap.ay, float)}
        if getattr(lap, "x", None) is not None and getattr(lap, "y", None) is not None:
            out["x"], out["y"] = np.asarray(lap.x, float), np.asarray(lap.y, float)
        return out
    out = {"s": lap["s"], "t": lap["t"], "speed": lap["speed"], "a_x": lap["ax"],
           "a_y": lap["ay"], "steer": np.degrees(lap["delta"]), "T_lock": lap["T_lock"],
           "N_diff": lap["N_diff"], "dw": lap["dw"], "lock_state": lap["lock_state"],
           "x": lap["x"], "y": lap["y"]}
    return {k: np.asarray(v, float) for k, v in out.items()}


def _geometry(lap: QSSLap | Lap) -> Any | None:
    """The lap's track geometry (rebuilt from the stored config), or None when it cannot be."""
    try:
        return lap.track.geometry
    except (InputError, ConfigError, OSError):
        return None


def _line_xy(lap: QSSLap | Lap, ch: dict[str, np.ndarray], geometry: Any) -> tuple | None:
    """The driven line: the lap's own ``x``, ``y`` (racing line, or a QSS lap's line), else
    (an older QSS file) its centreline points."""
    if "x" in ch:
        return ch["x"], ch["y"]
    if geometry is None:
        return None
    return (np.interp(ch["s"], geometry.s, geometry.x), np.interp(ch["s"], geometry.s,
                                                                    geometry.y))


def _maps(runs: list[ReportRun]) -> list[tuple[str, str, Any]]:
    """(label, colour, qss-level GG-V map) of the GG results and of the QSS laps' maps."""
    out = []
    for r in runs:
        if isinstance(r.result, GGResult):
            out.append((r.label, r.colour, r.result.envelopes))
        elif isinstance(r.result, QSSLap):
            out.append((f"{r.label} (its GG-V map)", r.colour, r.result.ggv.envelopes))
    return out


# ------------------------------------------------------------------------------------------
# Figures (plotly)
# ------------------------------------------------------------------------------------------
def _hover(ch: dict[str, np.ndarray]) -> tuple[np.ndarray, str]:
    rows = [(k, f, u) for k, f, u in _HOVER if k in ch]
    custom = np.stack([ch[k] for k, _, _ in rows], axis=1)
    lines = [f"{k} = %{{customdata[{i}]:{f}}} {u}" for i, (k, f, u) in enumerate(rows)]
    return custom, "<br>".join(lines)


def map_figures(runs: list[ReportRun]) -> list[Any]:
    """Per track: its edges and each lap's line, the points coloured by speed (one colour
    scale over the laps of the track), with the lap's channels on hover."""
    import plotly.graph_objects as go

    laps = [r for r in runs if r.is_lap]
    tracks: dict[str, list[ReportRun]] = {}
    for r in laps:
        tracks.setdefault(r.result.name, []).append(r)
    figs = []
    for name, group in tracks.items():
        fig = go.Figure()
        geometry = next((g for g in map(lambda r: _geometry(r.result), group) if g is not None),
                        None)
        if geometry is not None:
            s = np.asarray(geometry.s)
            for side, w in (("left", -geometry.width_left_at(s)),
                            ("right", geometry.width_right_at(s))):
                x, y = geometry.to_xy(s, w)
                fig.add_trace(go.Scatter(x=x, y=y, mode="lines", name=f"{side} edge",
                                         line={"color": "#444", "width": 1},
                                         hoverinfo="skip", showlegend=False))
        chans = [(r, _report_channels(r.result)) for r in group]
        speeds = np.concatenate([c["speed"] for _, c in chans])
        lo, hi = float(np.nanmin(speeds)), float(np.nanmax(speeds))
        for i, (r, ch) in enumerate(chans):
            xy = _line_xy(r.result, ch, geometry)
            if xy is None:
                continue
            custom, template = _hover(ch)
            fig.add_trace(go.Scatter(
                x=xy[0], y=xy[1], mode="lines+markers", name=r.label, legendgroup=r.label,
                line={"color": r.colour, "width": 1},
                marker={"color": ch["speed"], "colorscale": "Viridis", "cmin": lo, "cmax": hi,
                        "size": 6, "symbol": _SYMBOLS[i % len(_SYMBOLS)],
                        "showscale": i == 0,
                        "colorbar": {"title": {"text": "speed [m/s]"}}},
                customdata=custom, hovertemplate=f"<b>{html.escape(r.label)}</b><br>"
                                                 f"{template}<extra></extra>"))
        fig.update_layout(title=f"{name}: the line coloured by speed", height=620,
                          legend={"orientation": "h", "y": -0.12},
                          xaxis={"title": {"text": "x [m]"}},
                          yaxis={"title": {"text": "y [m]"}, "scaleanchor": "x",
                                 "scaleratio": 1})
        figs.append(fig)
    return figs


def traces_figure(runs: list[ReportRun]) -> Any | None:
    """The channels against distance, one row each (shared distance axis: zoom one, zoom
    all), the laps overlaid in their colours."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    chans = [(r, _report_channels(r.result)) for r in runs if r.is_lap]
    if not chans:
        return None
    rows = [(k, t) for k, t in _TRACES if any(k in c for _, c in chans)]
    fig = make_subplots(rows=len(rows), cols=1, shared_xaxes=True, vertical_spacing=0.025)
    for r, ch in chans:
        for i, (k, _t) in enumerate(rows, start=1):
            if k not in ch:
                continue
            fig.add_trace(go.Scatter(x=ch["s"], y=ch[k], mode="lines", name=r.label,
                                     legendgroup=r.label, showlegend=i == 1,
                                     line={"color": r.colour, "width": 1.5},
                                     hovertemplate=f"{k} = %{{y:.3g}}<extra>{html.escape(r.label)}"
                                                   "</extra>"), row=i, col=1)
    for i, (_k, t) in enumerate(rows, start=1):
        fig.update_yaxes(title_text=t, row=i, col=1)
    fig.update_xaxes(title_text="distance s [m]", row=len(rows), col=1)
    fig.update_layout(height=190 * len(rows) + 120, hovermode="x unified",
                      title="Channels against distance",
                      legend={"orientation": "h", "yanchor": "bottom", "y": 1.005, "x": 0.0})
    return fig


def envelopes_figure(runs: list[ReportRun]) -> Any | None:
    """The GG-V envelopes (thesis Ch. 5) of the maps, one panel per speed (equal a_x, a_y
    scales), each closed by its mirror image (a_y < 0)."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    maps = _maps(runs)
    if not maps:
        return None
    speeds = sorted({round(float(e.speed), 6) for _, _, m in maps for e in m.envelopes})
    cols = min(len(speeds), 3)
    nrows = int(np.ceil(len(speeds) / cols))
    fig = make_subplots(rows=nrows, cols=cols, subplot_titles=[f"U = {u:g} m/s" for u in speeds],
                        horizontal_spacing=0.07, vertical_spacing=0.12 / max(1, nrows - 1) + 0.03)
    for j, (label, colour, m) in enumerate(maps):
        for e in m.envelopes:
            k = speeds.index(round(float(e.speed), 6))
            ok = np.asarray(e.converged, bool)
            ay, ax = np.asarray(e.ay, float)[ok], np.asarray(e.ax, float)[ok]
            x, y = np.r_[ay, -ay[::-1]], np.r_[ax, ax[::-1]]
            extra = ""
            custom = None
            if "T_lock" in e.outputs and "N_diff" in e.outputs:
                tl = np.asarray(e.outputs["T_lock"], float)[ok]
                nd = np.asarray(e.outputs["N_diff"], float)[ok]
                custom = np.stack([np.r_[tl, tl[::-1]], np.r_[nd, -nd[::-1]]], axis=1)
                extra = ("<br>T_lock = %{customdata[0]:.0f} N m"
                         "<br>N_diff = %{customdata[1]:.0f} N m")
            fig.add_trace(go.Scatter(
                x=x, y=y, mode="lines", name=label, legendgroup=label,
                showlegend=e is m.envelopes[0],
                line={"color": colour, "width": 2, "dash": ["solid", "dash", "dot"][j % 3]},
                customdata=custom,
                hovertemplate=(f"<b>{html.escape(label)}</b>, {e.speed:g} m/s<br>a_y = %{{x:.2f}} "
                               f"m/s²<br>a_x = %{{y:.2f}} m/s²{extra}<extra></extra>")),
                row=k // cols + 1, col=k % cols + 1)
    for k in range(len(speeds)):
        r, c = k // cols + 1, k % cols + 1
        anchor = "x" if k == 0 else f"x{k + 1}"
        fig.update_yaxes(scaleanchor=anchor, scaleratio=1, row=r, col=c,
                         title_text="a_x [m/s²]" if c == 1 else None)
        fig.update_xaxes(title_text="a_y [m/s²]", row=r, col=c)
    fig.update_layout(height=360 * nrows + 120, title="GG-V envelopes",
                      legend={"orientation": "h", "y": -0.08})
    return fig


def surface_figure(runs: list[ReportRun]) -> Any | None:
    """The GG-V surface (a_y, a_x, U) of each map with two speeds or more
    (:func:`lsd_ocp.plots.gg_surface_grid`)."""
    import plotly.graph_objects as go

    from lsd_ocp.plots import gg_surface_grid

    fig = go.Figure()
    for j, (label, _colour, m) in enumerate(_maps(runs)):
        grid = gg_surface_grid(m)
        if grid is None:
            continue
        AY, AX, UU = grid
        first = not fig.data
        fig.add_trace(go.Surface(
            x=AY, y=AX, z=UU, surfacecolor=UU, colorscale=_SCALES[j % len(_SCALES)],
            opacity=0.9 if first else 0.55, showscale=first, name=label, showlegend=True,
            colorbar={"title": {"text": "U [m/s]"}},
            hovertemplate=(f"<b>{html.escape(label)}</b><br>a_y = %{{x:.2f}} m/s²<br>"
                           "a_x = %{y:.2f} m/s²<br>U = %{z:.1f} m/s<extra></extra>")))
    if not fig.data:
        return None
    fig.update_layout(
        title="GG-V surface", height=640, legend={"orientation": "h", "y": -0.05},
        scene={"xaxis": {"title": {"text": "a_y [m/s²]"}},
               "yaxis": {"title": {"text": "a_x [m/s²]"}},
               "zaxis": {"title": {"text": "U [m/s]"}},
               "camera": {"eye": {"x": 1.6, "y": -1.6, "z": 0.9}}})
    return fig


def diff_figures(runs: list[ReportRun]) -> list[Any]:
    """The differential: T_lock (Eq 7.3) over each transient lap, its locked points marked,
    and omega_L - omega_R with the locked band; T_lock = |T_left - T_right| and N_diff along
    the envelopes of the GG results (Figs 5.22-5.23)."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    figs = []
    laps = [(r, _report_channels(r.result)) for r in runs if isinstance(r.result, Lap)]
    if laps:
        fig = make_subplots(rows=2, cols=1, shared_xaxes=True, vertical_spacing=0.05)
        for r, ch in laps:
            lock = ch["lock_state"] > 0.5
            fig.add_trace(go.Scatter(x=ch["s"], y=ch["T_lock"], mode="lines", name=r.label,
                                     legendgroup=r.label, line={"color": r.colour}),
                          row=1, col=1)
            fig.add_trace(go.Scatter(x=ch["s"][lock], y=ch["T_lock"][lock], mode="markers",
                                     name=f"{r.label}: locked", legendgroup=r.label,
                                     marker={"color": r.colour, "size": 5, "symbol": "square"}),
                          row=1, col=1)
            fig.add_trace(go.Scatter(x=ch["s"], y=ch["dw"], mode="lines", name=r.label,
                                     legendgroup=r.label, showlegend=False,
                                     line={"color": r.colour}), row=2, col=1)
        fig.add_hrect(y0=-_LOCK_BAND, y1=_LOCK_BAND, fillcolor="#999", opacity=0.3,
                      line_width=0, row=2, col=1)
        fig.update_yaxes(title_text="T_lock = (T3 − T4)/2 [N m]", row=1, col=1)
        fig.update_yaxes(title_text="ω_L − ω_R [rad/s]", row=2, col=1)
        fig.update_xaxes(title_text="distance s [m]", row=2, col=1)
        fig.update_layout(height=620, title="Locking torque over the lap (squares: locked, "
                          f"|ω_L − ω_R| < {_LOCK_BAND:g} rad/s)", hovermode="x unified")
        figs.append(fig)
    ggs = [r for r in runs if isinstance(r.result, GGResult)]
    if ggs:
        fig = make_subplots(rows=2, cols=1, shared_xaxes=True, vertical_spacing=0.05)
        polar = all(r.result.envelopes.meta.get("form") == "polar" for r in ggs)
        for r in ggs:
            m = r.result.envelopes
            for k, e in enumerate(m.envelopes):
                ok = np.asarray(e.converged, bool)
                x = np.degrees(e.theta) if polar else np.asarray(e.ax, float)
                lbl = f"{r.label}, {e.speed:g} m/s"
                dash = ["solid", "dash", "dot", "dashdot", "longdash"][k % 5]
                for row, key in ((1, "T_lock"), (2, "N_diff")):
                    fig.add_trace(go.Scatter(
                        x=np.asarray(x)[ok], y=np.asarray(e.outputs[key], float)[ok],
                        mode="lines", name=lbl, legendgroup=lbl, showlegend=row == 1,
                        line={"color": r.colour, "dash": dash}), row=row, col=1)
        fig.update_yaxes(title_text="T_lock = |T_left − T_right| [N m]", row=1, col=1)
        fig.update_yaxes(title_text="N_diff [N m]", row=2, col=1)
        fig.update_xaxes(title_text="direction θ around the envelope [deg] (0 = traction, "
                         "180 = braking)" if polar else "a_x [m/s²]", row=2, col=1)
        fig.update_layout(height=620, title="Locking torque and yaw moment along the GG-V "
                                            "envelopes")
        figs.append(fig)
    return figs


# ------------------------------------------------------------------------------------------
# The page
# ------------------------------------------------------------------------------------------
#: The columns of :func:`summary_rows` (the page's table of runs).
SUMMARY = ["run", "kind", "track / car", "differential", "lap time [s]", "converged", "file"]


def summary_rows(runs: list[ReportRun]) -> list[list[str]]:
    """The table of runs of the page, one row of :data:`SUMMARY` per run (text)."""
    rows = []
    for r in runs:
        res = r.result
        if isinstance(res, QSSLap):
            kind, what, time = "QSS lap (Sec 5.3)", f"{res.name}, {res.car.name}", res.lap_time
            diff = res.differential
        elif isinstance(res, Lap):
            kind, what, time = (f"transient lap (Ch. 7), {res.mode} differential",
                                f"{res.name}, {res.car.name}", res.lap_time)
            diff = res.differential
        else:
            sp = ", ".join(f"{v:g}" for v in res.speeds)
            kind, what, time = f"GG-V map (Ch. 5), {sp} m/s", res.name, None
            diff = str(res.envelopes.meta.get("diff", ""))
        rows.append([r.label, kind, what, diff, "—" if time is None else f"{time:.3f}",
                     "yes" if res.converged else "NO", r.source or "(in memory)"])
    return rows


def _config_of(res: Result) -> tuple[str, str]:
    """(YAML text, file) the result was computed from."""
    if isinstance(res, GGResult):
        return res.car.yaml_text, "" if res.car.path is None else str(res.car.path)
    return res.config_yaml, res.config_file


_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 1.5em auto;
       max-width: 1280px; padding: 0 1em; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 2em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.3em 0.6em; text-align: left; }
th { background: #f3f3f3; }
pre { background: #f7f7f7; border: 1px solid #ddd; padding: 0.8em; overflow: auto;
      max-height: 40em; font-size: 0.8em; }
details { margin: 0.5em 0; } summary { cursor: pointer; font-weight: 600; }
.note { color: #666; font-size: 0.9em; }
"""


def report_html(results: Sequence[ReportRun | Result | str | Path], *,
                title: str | None = None) -> str:
    """The report page of ``results`` (see the module docstring) as one HTML text with
    plotly's JavaScript inlined once; nothing is written.  ``results``: results, their files
    or the runs of :func:`report_runs`.

    Raises
    ------
    InputError
        No results, a missing or unreadable file, or a result that is neither a lap nor a GG
        map (one line naming the file).
    """
    import plotly
    import plotly.offline

    from lsd_ocp import __version__

    runs = report_runs(results)
    title = title or "lsd-ocp report: " + ", ".join(r.label for r in runs)
    sections: list[str] = []
    counter = iter(range(1_000_000))

    def put(fig: Any) -> str:
        return fig.to_html(full_html=False, include_plotlyjs=False, config=_CONFIG,
                           div_id=f"figure-{next(counter)}")

    def section(heading: str, body: str) -> None:
        sections.append(f"<section><h2>{html.escape(heading)}</h2>\n{body}\n</section>")

    table = "<table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in SUMMARY) + "</tr>"
    for row in summary_rows(runs):
        table += "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>"
    section("Runs", table + "</table>")
    maps = map_figures(runs)
    if maps:
        section("Track map", "<p class='note'>Hover a point for its channels; each lap is drawn "
                "on the line it drove.</p>" + "".join(put(f) for f in maps))
    traces = traces_figure(runs)
    if traces is not None:
        section("Channels against distance", "<p class='note'>The panels share the distance "
                "axis: zoom one to zoom all; double-click to reset.</p>" + put(traces))
    env = envelopes_figure(runs)
    if env is not None:
        surf = surface_figure(runs)
        section("GG-V envelopes", put(env) + ("" if surf is None else put(surf)))
    diffs = diff_figures(runs)
    if diffs:
        section("Differential locking torque", "".join(put(f) for f in diffs))
    elif any(r.is_lap for r in runs):
        section("Differential locking torque", "<p class='note'>None of these results holds "
                "a locking torque (a QSS lap stores only its map's boundary points).</p>")
    configs = []
    for r in runs:
        text, file = _config_of(r.result)
        configs.append(f"<details><summary>{html.escape(r.label)}: "
                       f"{html.escape(file or '(no file)')}</summary>"
                       f"<pre>{html.escape(text)}</pre></details>")
    section("Configs (resolved)", "".join(configs))
    return (
        "<!DOCTYPE html>\n<html lang='en'>\n<head>\n<meta charset='utf-8'>\n"
        f"<title>{html.escape(title)}</title>\n"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>\n"
        f"<meta name='generator' content='lsd-ocp {html.escape(__version__)}, plotly "
        f"{html.escape(plotly.__version__)}'>\n"
        f"<style>{_CSS}</style>\n"
        "<script type='text/javascript'>window.PlotlyConfig = {MathJaxConfig: 'local'};"
        "</script>\n"
        f"<script type='text/javascript'>{plotly.offline.get_plotlyjs()}</script>\n"
        "</head>\n<body>\n"
        f"<h1>{html.escape(title)}</h1>\n"
        f"<p class='note'>Written by lsd-ocp {html.escape(__version__)}; opens with no network "
        "(plotly inlined).</p>\n" + "\n".join(sections) + "\n</body>\n</html>\n")


def report(results: Sequence[ReportRun | Result | str | Path], path: str | Path, *,
           title: str | None = None) -> Path:
    """Write the self-contained HTML report of ``results`` to ``path`` (atomically, as every
    lsd-ocp file: :func:`lsd_ocp.results.write_text`); returns the path.

    Parameters
    ----------
    results : list of Result or path
        QSS laps, transient laps and GG results (or their result files), in any mix; a
        single one works.
    path : str or Path
        The HTML file to write; it must end in ``.html``.
    title : str, optional
        The page title (default: the runs' labels).

    Raises
    ------
    InputError
        ``path`` does not end in ``.html`` or cannot be written; see :func:`report_html`.
    """
    from lsd_ocp.results import check_output, write_text

    items = [] if isinstance(results, str | Path | Result | ReportRun) else list(results)
    files = [r.source if isinstance(r, ReportRun) else r for r in items]
    out = check_output(path, option="path", suffixes=(".html",),
                       inputs=[p for p in files if isinstance(p, str | Path) and p])
    page = report_html(results, title=title)
    write_text(out, page)
    return out
