"""The interactive HTML report (issue 19 item 2): ``lsd_ocp.api.report`` and ``lsd-ocp report``.

The page is built from real results, each solved once for the module: a QSS lap of the 90-degree
bend (Sec 5.3), a transient lap of the same bend on a coarse 3 m mesh (Ch. 7, locked
differential) and a GG-V map of the touring car at one speed (Ch. 5).  The tests read the page
as data (its tags, the figures' JSON, the table of runs and the config blocks) and compare it
with the result files; the browser tests load it in headless Chromium (the Debian package
``chromium``, which .ci/run installs) and fail, not skip, without it.
"""

from __future__ import annotations

import base64
import contextlib
import html
import json
import os
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import CONFIGS, ROOT, one_error, tree_hashes

from lsd_ocp.api.diffmap import diff_map
from lsd_ocp.api.gg import ggv
from lsd_ocp.api.lap import min_time_lap, qss_lap
from lsd_ocp.api.report import report, report_html
from lsd_ocp.api.result import load
from lsd_ocp.cli import main
from lsd_ocp.config.ocp import TransientSettings
from lsd_ocp.errors import InputError

BEND = ROOT / "tracks" / "bend_90.yaml"
CAR = CONFIGS / "rwd_touring_car.yaml"

#: Where the Debian package puts the browser.
CHROMIUM = "/usr/bin/chromium"


def _cli(args, cwd):
    with contextlib.chdir(cwd):
        return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The three result files (one solve each): ``bend_qss.h5``, ``bend_transient.h5``,
    ``car_gg.h5``."""
    d = tmp_path_factory.mktemp("report_runs")
    qss_lap(BEND).to_hdf5(d / "bend_qss.h5")
    min_time_lap(BEND, diff="locked", settings=TransientSettings(step=3.0)).to_hdf5(
        d / "bend_transient.h5")
    ggv(CAR, speeds=[20.0]).to_hdf5(d / "car_gg.h5")
    return {"qss": d / "bend_qss.h5", "transient": d / "bend_transient.h5",
            "gg": d / "car_gg.h5"}


@pytest.fixture(scope="module")
def page(runs):
    """(CLI result, HTML path, HTML text) of ``lsd-ocp report`` of the three runs."""
    d = runs["qss"].parent
    res = _cli(["report", runs["qss"], runs["transient"], runs["gg"], "-o", "all.html"], d)
    assert res.exit_code == 0, res.output
    path = d / "all.html"
    return res, path, path.read_text(encoding="utf-8")


# --------------------------------------------------------------------------------------------
# The page as data
# --------------------------------------------------------------------------------------------
class _Tags(HTMLParser):
    """Every start tag with its attributes, the <script> bodies, the table cells by row and
    the <pre> texts (unescaped)."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict]] = []
        self.scripts: list[str] = []
        self.rows: list[list[str]] = []
        self.pres: list[str] = []
        self._in: str | None = None
        self._buf: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))
        if tag == "tr":
            self.rows.append([])
        if tag in ("script", "td", "th", "pre"):
            self._in, self._buf = tag, []

    def handle_data(self, data):
        if self._in:
            self._buf.append(data)

    def handle_endtag(self, tag):
        if tag != self._in:
            return
        text = "".join(self._buf)
        if tag == "script":
            self.scripts.append(text)
        elif tag == "pre":
            self.pres.append(text)
        else:
            self.rows[-1].append(text)
        self._in = None


def _parse(text: str) -> _Tags:
    p = _Tags()
    p.feed(text)
    p.close()
    return p


def _decode(v):
    """A plotly data array: a list, or plotly >= 6's base64 typed array ``{dtype, bdata}``."""
    if isinstance(v, dict) and "bdata" in v:
        a = np.frombuffer(base64.b64decode(v["bdata"]), dtype=np.dtype(v["dtype"]))
        if "shape" in v:
            a = a.reshape([int(n) for n in str(v["shape"]).split(",")])
        return a
    return np.asarray(v, dtype=float)


def figures(text: str) -> dict[str, tuple[list[dict], dict]]:
    """div id -> (traces, layout) of every ``Plotly.newPlot`` call of the page."""
    out = {}
    dec = json.JSONDecoder()
    for m in re.finditer(r'Plotly\.newPlot\(\s*"([^"]+)",\s*', text):
        traces, end = dec.raw_decode(text, m.end())
        end = re.compile(r"\s*,\s*").match(text, end).end()
        layout, _ = dec.raw_decode(text, end)
        out[m.group(1)] = (traces, layout)
    return out


def _close(a, b) -> bool:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return a.shape == b.shape and np.allclose(a, b, rtol=1e-12, atol=0.0, equal_nan=True)


def test_the_page_needs_no_network(page):
    _, _, text = page
    p = _parse(text)
    external = [(t, a) for t, a in p.tags for k in ("src", "href", "data")
                if re.match(r"\s*(https?:)?//", a.get(k) or "", re.I)]
    assert external == [], external
    assert [a for t, a in p.tags if t == "script" and "src" in a] == []
    assert [a for t, a in p.tags if t in ("link", "iframe", "img", "object", "embed")] == []


def test_the_page_holds_one_plotly_bundle_and_draws_every_figure(page):
    import plotly.offline

    _, _, text = page
    bundle = plotly.offline.get_plotlyjs()
    assert len(bundle) > 1_000_000  # the whole library, not a loader
    assert text.count(bundle) == 1
    assert len(re.findall(r"\* plotly\.js v\d", text)) == 1
    figs = figures(text)
    divs = re.findall(r'<div id="(figure-\d+)"', text)
    assert sorted(figs) == sorted(divs), (sorted(figs), divs)
    titles = [layout["title"]["text"] for _, layout in figs.values()]
    # one map (both laps drive bend_90), the channels, the envelopes, the surface (the QSS
    # map has many speeds), the locking torque over the lap and along the envelopes
    assert [t.split(" (")[0].split(":")[0] for t in titles] == [
        "bend_90", "Channels against distance", "GG-V envelopes", "GG-V surface",
        "Locking torque over the lap", "Locking torque and yaw moment along the GG-V envelopes"]
    assert "line coloured by speed" in titles[0]


def test_every_lap_time_is_in_the_table_of_runs(page, runs):
    res, _, text = page
    rows = {r[0]: r for r in _parse(text).rows if r and r[0] != "run"}
    assert sorted(rows) == ["bend_qss", "bend_transient", "car_gg"]
    for label in ("bend_qss", "bend_transient"):
        lap = load(runs[label.split("_")[1]])
        assert rows[label][4] == f"{lap.lap_time:.3f}", rows[label]
        assert rows[label][5] == "yes" and rows[label][6] == str(runs[label.split("_")[1]])
        assert re.search(rf"^{label}\s.*{lap.lap_time:.3f}\s+yes$", res.output, re.M), res.output
    assert "transient lap (Ch. 7), locked differential" in rows["bend_transient"][1]
    assert rows["car_gg"][4] == "—" and "20 m/s" in rows["car_gg"][1]


def _axis_rows(layout: dict) -> dict[str, str]:
    """Trace ``yaxis`` name ('y', 'y2', ...) -> its axis title."""
    out = {}
    for k, v in layout.items():
        m = re.fullmatch(r"yaxis(\d*)", k)
        if m and isinstance(v, dict) and "title" in v:
            out[f"y{m.group(1)}"] = v["title"]["text"]
    return out


def test_the_traces_are_the_result_arrays(page, runs):
    _, _, text = page
    figs = figures(text)
    qss, tr, gg = load(runs["qss"]), load(runs["transient"]), load(runs["gg"])
    # the channels against distance: the one figure with a 'steer' row
    (traces, layout), = [f for f in figs.values()
                         if any("steer" in t for t in _axis_rows(f[1]).values())]
    titles = _axis_rows(layout)
    want = {"bend_transient": {"speed": tr["speed"], "a_x": tr["ax"], "a_y": tr["ay"],
                               "steer": np.degrees(tr["delta"]), "T_lock": tr["T_lock"],
                               "N_diff": tr["N_diff"]},
            "bend_qss": {"speed": qss.U, "a_x": qss.ax, "a_y": qss.ay}}
    s = {"bend_transient": tr["s"], "bend_qss": qss.s}
    seen = set()
    for t in traces:
        channel = titles[t.get("yaxis", "y")].split(" ")[0]
        assert _close(_decode(t["x"]), s[t["name"]]), (t["name"], channel)
        assert _close(_decode(t["y"]), want[t["name"]][channel]), (t["name"], channel)
        seen.add((t["name"], channel))
    assert seen == {(n, c) for n, chans in want.items() for c in chans}
    # the transient lap's racing line on its map, each point coloured by its speed
    line = [t for f in figs.values() for t in f[0] if t.get("name") == "bend_transient"
            and t.get("mode") == "lines+markers"]
    assert len(line) == 1
    assert _close(_decode(line[0]["x"]), tr["x"]) and _close(_decode(line[0]["y"]), tr["y"])
    assert _close(_decode(line[0]["marker"]["color"]), tr["speed"])
    # the GG envelope at 20 m/s, closed by its mirror image
    (env,) = [t for f in figs.values() for t in f[0] if t.get("name") == "car_gg"
              and str(t.get("hovertemplate", "")).count("a_y")]
    e = gg.envelopes.envelopes[0]
    ok = np.asarray(e.converged, bool)
    ay, ax = np.asarray(e.ay)[ok], np.asarray(e.ax)[ok]
    assert _close(_decode(env["x"]), np.r_[ay, -ay[::-1]])
    assert _close(_decode(env["y"]), np.r_[ax, ax[::-1]])
    # the locking torque over the lap
    (tl,) = [t for f in figs.values() for t in f[0] if t.get("name") == "bend_transient"
             and t.get("yaxis", "y") == "y" and "T_lock" in json.dumps(f[1].get("yaxis", {}))]
    assert _close(_decode(tl["y"]), tr["T_lock"])


def test_a_qss_lap_is_drawn_on_the_line_it_drove():
    # Brands Hatch: closed, so the QSS lap runs on the minimum-curvature line by default
    lap = qss_lap(ROOT / "tracks" / "brands_hatch.yaml")
    assert lap.line == "min_curvature" and np.max(np.abs(lap.n)) > 1.0
    figs = figures(report_html([lap]))
    (line,) = [t for f in figs.values() for t in f[0] if t.get("mode") == "lines+markers"]
    assert _close(_decode(line["x"]), lap.x) and _close(_decode(line["y"]), lap.y)
    assert _close(_decode(line["marker"]["color"]), lap.U)


def test_the_config_of_every_run_is_on_the_page(page, runs):
    _, _, text = page
    pres = _parse(text).pres
    for key in ("qss", "transient"):
        lap = load(runs[key])
        assert lap.config_yaml.strip() and lap.config_yaml in pres
        assert "bend_90" in lap.config_yaml
    gg = load(runs["gg"])
    assert gg.car.yaml_text in pres and "differential" in gg.car.yaml_text
    assert len(pres) == 3
    assert html.escape(load(runs["qss"]).config_yaml) in text


def test_a_single_run_writes_its_default_report(runs, tmp_path):
    shutil.copy(runs["qss"], tmp_path / "one.h5")
    res = _cli(["report", "one.h5"], tmp_path)
    assert res.exit_code == 0, res.output
    assert "wrote one_report.html" in res.output
    text = (tmp_path / "one_report.html").read_text(encoding="utf-8")
    rows = [r for r in _parse(text).rows if r and r[0] == "one"]
    assert len(rows) == 1 and rows[0][4] == f"{load(tmp_path / 'one.h5').lap_time:.3f}"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["one.h5", "one_report.html"]


def test_the_api_writes_the_page_the_cli_writes(runs, tmp_path):
    out = report([runs["qss"]], tmp_path / "api.html")
    assert out == tmp_path / "api.html" and out.read_text(encoding="utf-8") == report_html(
        [runs["qss"]])
    lap = load(runs["qss"])
    assert f"{lap.lap_time:.3f}" in report_html([lap])  # a result in memory works too
    with pytest.raises(InputError, match=r"expected a list"):
        report_html(runs["qss"])


# --------------------------------------------------------------------------------------------
# Bad input: exit 2, one line, nothing written
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def bad_files(runs):
    d = runs["qss"].parent
    import h5py

    with h5py.File(d / "plain.h5", "w") as f:
        f["x"] = [1.0, 2.0]
    diff_map(CONFIGS / "diffs" / "vcp.yaml").to_hdf5(d / "vcp_map.h5")
    return d


@pytest.mark.parametrize("args, needles", [
    (["missing.h5"], ["missing.h5: file not found"]),
    (["plain.h5"], ["plain.h5: kind: expected a result file of lsd-ocp"]),
    (["vcp_map.h5"], ["vcp_map.h5: kind: expected a lap", "got kind 'diff-map'"]),
    (["bend_90.yaml"], ["bend_90.yaml: not an lsd-ocp result file"]),
    (["bend_qss.h5", "vcp_map.h5"], ["vcp_map.h5", "expected a lap"]),
    (["bend_qss.h5", "missing.h5"], ["missing.h5: file not found"]),
    (["bend_qss.h5", "-o", "out.h5"], ["-o/--output", "expected a file name ending in .html"]),
    (["bend_qss.h5", "-o", "alias.html"], ["-o/--output", "alias.html is an input of this run"]),
    ([], ["Missing argument"]),
], ids=["missing", "not-a-result", "not-a-lap", "yaml", "good-then-not-a-lap",
        "good-then-missing", "h5-output", "output-is-an-input", "no-file"])
def test_bad_input_is_one_line_and_writes_nothing(bad_files, runs, tmp_path, args, needles):
    for name in ("bend_qss.h5", "plain.h5", "vcp_map.h5"):
        shutil.copy(bad_files / name, tmp_path / name)
    shutil.copy(BEND, tmp_path / "bend_90.yaml")
    (tmp_path / "alias.html").symlink_to("bend_qss.h5")
    before = tree_hashes(tmp_path)
    out = [] if "-o" in args or not args else ["-o", "out.html"]
    one_error(_cli(["report", *args, *out], tmp_path), *needles)
    assert tree_hashes(tmp_path) == before  # no report, no temporary left behind


# --------------------------------------------------------------------------------------------
# In a real browser (headless Chromium)
# --------------------------------------------------------------------------------------------
#: Put first in <head> of a copy of the page: records every console.error and console.warn,
#: uncaught exception, unhandled promise rejection and failed resource load, then (after the
#: load event) writes them and the number of drawn plotly figures into <pre id=browser-log>.
_PROBE = """<script>
(function () {
  var log = [];
  ["error", "warn"].forEach(function (level) {
    var orig = console[level];
    console[level] = function () {
      log.push(level + ": " + Array.prototype.map.call(arguments, String).join(" "));
      return orig.apply(console, arguments);
    };
  });
  window.addEventListener("error", function (e) {
    var t = e.target;
    if (t && t !== window && (t.src || t.href)) { log.push("resource: " + (t.src || t.href)); }
    else { log.push("uncaught: " + e.message); }
  }, true);
  window.addEventListener("unhandledrejection", function (e) {
    log.push("unhandledrejection: " + String(e.reason));
  });
  window.addEventListener("load", function () {
    setTimeout(function () {
      var pre = document.createElement("pre");
      pre.id = "browser-log";
      var figs = document.querySelectorAll("div[id^=figure-]");
      var drawn = Array.prototype.filter.call(figs, function (d) {
        return d.classList.contains("js-plotly-plot") && d.querySelector(".main-svg");
      });
      pre.textContent = JSON.stringify({log: log, drawn: drawn.length});
      document.body.appendChild(pre);
    }, 3000);
  });
})();
</script>"""


def chromium() -> str:
    """The headless browser; the test fails (does not skip) without it."""
    exe = shutil.which("chromium") or (CHROMIUM if os.access(CHROMIUM, os.X_OK) else None)
    if exe is None:
        pytest.fail("chromium not found: the report's browser test needs headless Chromium "
                    "(Debian: apt-get install chromium; .ci/run installs it)", pytrace=False)
    return exe


def _browse(html_file: Path, profile: Path, *extra: str) -> subprocess.CompletedProcess:
    cmd = [chromium(), "--headless", "--disable-gpu", "--no-sandbox", "--no-first-run",
           "--disable-extensions", "--enable-logging=stderr", "--v=0",
           f"--user-data-dir={profile}", *extra, html_file.resolve().as_uri()]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, f"{cmd}: exit {p.returncode}\n{p.stderr[-3000:]}"
    return p


def browser_log(html_file: Path, tmp: Path) -> dict:
    """Load a copy of ``html_file`` with :data:`_PROBE` in Chromium: what it logged."""
    text = html_file.read_text(encoding="utf-8")
    probed = tmp / f"probed_{html_file.name}"
    probed.write_text(text.replace("<head>", "<head>\n" + _PROBE, 1), encoding="utf-8")
    p = _browse(probed, tmp / "profile_dom", "--virtual-time-budget=30000", "--dump-dom")
    m = re.search(r'<pre id="browser-log">(.*?)</pre>', p.stdout, re.S)
    assert m, f"the page never finished loading:\n{p.stdout[-2000:]}\n{p.stderr[-2000:]}"
    return json.loads(html.unescape(m.group(1)))


def console_errors(stderr: str) -> list[str]:
    """The page's console messages in Chromium's log that are errors (``Uncaught ...``,
    ``...Error: ...``); Chromium logs every console message at INFO, so this reads the text."""
    msgs = re.findall(r":CONSOLE[:(]\d+\)?\]\s*(.*)", stderr)
    return [m for m in msgs if re.search(r"Uncaught|\b\w*Error\b", m)]


def test_the_browser_probe_sees_errors(tmp_path):
    # the probe and the log reader are not vacuous: a page with a console error, an uncaught
    # exception and a missing script fails them
    bad = tmp_path / "bad.html"
    bad.write_text("<!DOCTYPE html><html><head><title>bad</title></head><body><p>bad</p>"
                   "<script>console.error('an error');</script>"
                   "<script>undefinedFunction();</script>"
                   "<script src='missing.js'></script></body></html>")
    log = browser_log(bad, tmp_path)["log"]
    assert any(m == "error: an error" for m in log), log
    assert any(m.startswith("uncaught:") and "undefinedFunction" in m for m in log), log
    assert any(m.startswith("resource:") and "missing.js" in m for m in log), log
    p = _browse(bad, tmp_path / "profile_shot", f"--screenshot={tmp_path / 'bad.png'}",
                "--window-size=400,300")
    assert any("undefinedFunction is not defined" in m for m in console_errors(p.stderr))


def _blankness(png: Path) -> tuple[float, int]:
    """(share of pixels that are not near-white, distinct colours at 4 bits per channel)."""
    import matplotlib.image

    img = matplotlib.image.imread(png)[..., :3]
    img = img.astype(float) / (255.0 if img.dtype == np.uint8 else 1.0)
    ink = float(np.mean(img.min(axis=2) < 0.92))
    q = (img * 15).round().astype(int).reshape(-1, 3)
    colours = len(np.unique(q[:, 0] * 256 + q[:, 1] * 16 + q[:, 2]))
    return ink, colours


def test_the_report_opens_in_a_browser_without_errors_and_shows_the_plots(page, tmp_path):
    _, path, text = page
    got = browser_log(path, tmp_path)
    assert got["log"] == [], got["log"]
    n_figures = len(re.findall(r'<div id="figure-\d+"', text))
    assert got["drawn"] == n_figures == 6, got  # every figure drawn by plotly (its SVG)
    png = tmp_path / "report.png"
    p = _browse(path, tmp_path / "profile_shot", f"--screenshot={png}",
                "--window-size=1400,3000", "--virtual-time-budget=30000")
    assert console_errors(p.stderr) == []
    assert png.is_file(), p.stderr[-2000:]
    ink, colours = _blankness(png)
    # a blank or unstyled page is > 97 % white with a handful of colours; the table, the
    # speed-coloured map and the channels ink about a third of it in hundreds of colours
    assert ink > 0.15 and colours > 200, (ink, colours)


def test_the_blankness_measure_sees_a_blank_page(tmp_path):
    import matplotlib.pyplot as plt

    white = tmp_path / "white.png"
    img = np.ones((300, 400, 3))
    img[10:20, 10:200] = 0.0  # one line of text
    plt.imsave(white, img)
    ink, colours = _blankness(white)
    assert ink < 0.05 and colours < 5, (ink, colours)


def test_without_chromium_the_browser_tests_fail_not_skip(monkeypatch):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    monkeypatch.setattr(f"{__name__}.CHROMIUM", "/nonexistent/chromium")
    with pytest.raises(pytest.fail.Exception, match=r"chromium not found.*apt-get install"):
        chromium()
