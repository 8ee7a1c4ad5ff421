"""The QSS lap on a racing line (issue 19 item 5): ``qss.line: centreline | min_curvature``,
``lsd-ocp lap --line`` and ``qss_lap(line=)``.

Closed forms first (a straight track's minimum-curvature line is its centreline; on a ring of
constant width it is the outermost circle the margin allows), then the shipped circuits (the
line inside the edges, less curved than the centreline, a faster QSS lap on Brands Hatch), the
HDF5 round trip and the one-line errors of a bad line.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import ROOT, one_error

import lsd_ocp
from lsd_ocp.api.lap import qss_lap
from lsd_ocp.api.track import Track
from lsd_ocp.cli import main
from lsd_ocp.errors import ConfigError
from lsd_ocp.qss.line import LINE_MARGIN, racing_line
from lsd_ocp.track import arc, straight, track_from_segments

TRACKS = ROOT / "tracks"
BRANDS = TRACKS / "brands_hatch.yaml"
CIRCUITS = ("brands_hatch", "norisring", "spielberg")


@pytest.fixture(scope="module")
def brands_laps() -> dict:
    """The QSS laps of Brands Hatch on both lines, and with the default line."""
    track = Track.load(BRANDS)
    return {line: qss_lap(track, line=line) for line in ("centreline", "min_curvature")} | {
        "default": qss_lap(track)}


# -- closed forms ----------------------------------------------------------------------------

def test_a_straight_tracks_line_is_its_centreline():
    """Nothing to straighten: n = 0, curvature 0 and the line's length is the centreline's,
    also with unequal widths (where the QP's flat objective used to stall IPOPT)."""
    tr = track_from_segments([straight(300.0)], width_left=3.0, width_right=7.0)
    line = racing_line(tr, "min_curvature")
    assert np.array_equal(line.n, np.zeros_like(tr.s))
    assert np.array_equal(line.kappa, np.zeros_like(tr.s))
    assert line.s_line == pytest.approx(tr.s, abs=1e-12)
    assert line.x == pytest.approx(tr.x, abs=1e-9) and line.y == pytest.approx(tr.y, abs=1e-9)


def test_a_rings_line_is_the_outermost_circle():
    """A closed ring of radius R, half-width w: the concentric circle of least curvature is
    the outermost one, n = -(w - margin) (the left, outer edge of a right-hand ring), with
    curvature 1 / (R + w - margin) and length 2 pi (R + w - margin)."""
    R, w = 100.0, 5.0
    ring = track_from_segments([arc(R, 2 * math.pi, "right")], width_left=w, width_right=w,
                               closed=True)
    line = racing_line(ring, "min_curvature")
    r = R + w - LINE_MARGIN
    assert line.n == pytest.approx(-(w - LINE_MARGIN), abs=1e-5)
    assert line.kappa == pytest.approx(1.0 / r, rel=1e-6)
    assert line.length == pytest.approx(2 * math.pi * r, rel=1e-6)
    # the line's points lie on that circle about the ring's centre
    cx, cy = np.mean(ring.x[:-1]), np.mean(ring.y[:-1])
    assert np.hypot(line.x - cx, line.y - cy) == pytest.approx(r, rel=1e-5)


# -- the shipped circuits --------------------------------------------------------------------

@pytest.mark.parametrize("name", CIRCUITS)
def test_the_line_stays_inside_the_edges_and_is_less_curved(name):
    """On every shipped circuit the line keeps the margin from both edges at every point
    (-w_left + margin <= n <= w_right - margin; every circuit is wider than the margin
    everywhere, so the bounds are not relaxed) and its RMS curvature is below the centreline's
    by at least 10 % (measured: 18 % Brands Hatch, 32 % Norisring, 23 % Spielberg)."""
    geo = Track.load(TRACKS / f"{name}.yaml").geometry
    assert min(geo.width_left.min(), geo.width_right.min()) > LINE_MARGIN
    line = racing_line(geo, "min_curvature")
    assert np.all(line.n <= geo.width_right - LINE_MARGIN + 1e-6)
    assert np.all(line.n >= -geo.width_left + LINE_MARGIN - 1e-6)
    # the line's position is the offset point of the centreline, inside the edges too
    d = np.hypot(line.x - geo.x, line.y - geo.y)
    assert d == pytest.approx(np.abs(line.n), abs=1e-6)
    rms = np.sqrt(np.mean(line.kappa**2))
    rms_c = np.sqrt(np.mean(geo.kappa**2))
    assert rms < 0.9 * rms_c, (rms, rms_c)


def test_brands_hatch_is_faster_on_the_min_curvature_line(brands_laps):
    """The QSS time on the minimum-curvature line is below the centreline's (measured 94.67 s
    against 104.49 s, 9 %; the issue expected 2-4 %), and the default on a closed circuit is
    the minimum-curvature line."""
    cen, mc = brands_laps["centreline"], brands_laps["min_curvature"]
    assert cen.line == "centreline" and mc.line == "min_curvature"
    assert mc.lap_time < 0.98 * cen.lap_time, (mc.lap_time, cen.lap_time)
    assert brands_laps["default"].line == "min_curvature"
    assert brands_laps["default"].lap_time == pytest.approx(mc.lap_time, rel=1e-12)
    # both on the same centreline axis s; the line's own arc length is longer than the
    # centreline's here (it swings wide), and the profile integrates along it
    assert np.array_equal(cen.s, mc.s)
    assert np.array_equal(cen.s_line, cen.s) and np.all(cen.n == 0.0)
    assert mc.s_line[-1] > mc.s[-1]
    dt = 2.0 * np.diff(mc.s_line) / (mc.U[1:] + mc.U[:-1])
    assert mc.t[1:] == pytest.approx(np.cumsum(dt), rel=1e-9)
    # the speed profile runs on the line's curvature: a_y = U^2 kappa_line
    assert mc.ay == pytest.approx(mc.U**2 * mc.kappa, rel=1e-12)
    assert not np.allclose(mc.kappa, cen.kappa)


def test_the_lap_on_a_line_round_trips_through_hdf5(brands_laps, tmp_path):
    lap = brands_laps["min_curvature"]
    back = lsd_ocp.load(lap.to_hdf5(tmp_path / "bh.h5"))
    assert back.line == "min_curvature"
    for name in ("s", "t", "U", "kappa", "n", "x", "y", "s_line"):
        assert np.array_equal(getattr(back, name), getattr(lap, name)), name
    assert back.lap_time == lap.lap_time
    figs = back.plot()  # the map draws the stored line
    assert set(figs) == {"speed", "map"}
    offsets = figs["map"].axes[0].collections[0].get_offsets()
    assert np.array_equal(np.asarray(offsets)[:, 0], lap.x)


def test_a_lap_file_without_a_line_loads_as_a_centreline_lap(brands_laps, tmp_path):
    """A QSS lap file written before the line was stored (no ``n``, ``x``, ``y``, ``s_line``,
    no ``line`` attribute) loads as a lap on the centreline, and its map still draws."""
    from lsd_ocp import results

    rf = results.read(brands_laps["centreline"].to_hdf5(tmp_path / "new.h5"))
    for name in ("n", "x", "y", "s_line"):
        del rf.groups["lap"][name]
    del rf.group_attrs["lap"]["line"]
    back = lsd_ocp.load(results.write(tmp_path / "old.h5", rf))
    assert back.line == "centreline" and back.n is None and back.s_line is None
    assert set(back.arrays()) == {"s", "t", "U", "ax", "ay", "kappa", "U_limit"}
    offsets = np.asarray(back.plot()["map"].axes[0].collections[0].get_offsets())
    geo = back.track.geometry
    assert offsets[:, 0] == pytest.approx(np.interp(back.s, geo.s, geo.x))


# -- bad input -------------------------------------------------------------------------------

def _track_file(tmp_path, extra: str = "") -> object:
    p = tmp_path / "t.yaml"
    p.write_text(f"name: t\nvehicle: {ROOT / 'configs' / 'rwd_touring_car.yaml'}\n"
                 f"source: {TRACKS / 'sources' / 'bend_90.yaml'}\n{extra}")
    return p


def test_an_unknown_line_in_the_track_file_is_one_line(tmp_path):
    track = _track_file(tmp_path, "qss:\n  points: 9\n  line: racing\n")
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["lap", str(track), "-o", str(out / "lap.h5")])
    one_error(res, "t.yaml:6", "qss.line", "centreline", "min_curvature", "racing")
    assert not out.exists()
    with pytest.raises(ConfigError, match=r"t\.yaml:6: qss\.line: .*'racing'"):
        Track.load(track)


def test_an_unknown_line_option_is_one_line(tmp_path):
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["lap", str(BRANDS), "--line", "racing", "-o",
                                    str(out / "lap.h5")])
    one_error(res, "--line", "racing", "centreline")
    assert not out.exists()


def test_the_api_rejects_an_unknown_line_naming_the_key(tmp_path):
    with pytest.raises(ConfigError, match=r"t\.yaml(:\d+)?: qss\.line: .*'racing'"):
        qss_lap(_track_file(tmp_path), line="racing")


def test_line_with_the_transient_method_is_one_line(tmp_path):
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["lap", str(BRANDS), "--method", "transient", "--line",
                                    "min_curvature", "-o", str(out / "lap.h5")])
    one_error(res, "--line", "--method qss")
    assert not out.exists()
