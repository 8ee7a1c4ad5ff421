"""Track geometry and track sources (lsd_ocp.track, lsd_ocp.config.track).

Reference values: closed forms (circle, straight-arc-straight), the centreline lengths listed in
tracks/data/SOURCE.md (TUMFTM racetrack-database), thesis Sec 7.2.1 (90-degree bend geometry),
Table 7.1 (5 m half-widths) and Eq 4.51 (kappa = a_y / U^2).
"""

from __future__ import annotations

import math
import textwrap

import casadi as ca
import numpy as np
import pytest
from conftest import ROOT
from pydantic import ValidationError
from scipy import integrate

from lsd_ocp.config.loader import load
from lsd_ocp.config.track import SegmentsSource, TrackSource
from lsd_ocp.errors import ConfigError, InputError
from lsd_ocp.track import (
    Track,
    TrackError,
    arc,
    read_tumftm_csv,
    self_crossings,
    straight,
    track_from_csv,
    track_from_curvature,
    track_from_logged,
    track_from_logged_csv,
    track_from_segments,
)

DATA = ROOT / "tracks" / "data"
SOURCES = ROOT / "tracks" / "sources"
# closed centreline lengths from tracks/data/SOURCE.md
SOURCE_LENGTHS = {"BrandsHatch": 3904.5, "Spielberg": 4315.4, "Norisring": 2295.8}


@pytest.fixture(scope="module")
def brands() -> Track:
    return track_from_csv(DATA / "BrandsHatch.csv")


def _source(name: str) -> Track:
    return load(SOURCES / f"{name}.yaml", TrackSource).build(name)


def _project(track: Track, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """Distance from each point to the track centreline (Newton projection on to_xy)."""
    fine = np.arange(0.0, track.length, 0.5)
    fx, fy = track.to_xy(fine, 0.0)
    d2 = (px[:, None] - fx[None, :]) ** 2 + (py[:, None] - fy[None, :]) ** 2
    s = fine[np.argmin(d2, axis=1)]
    for _ in range(4):
        cx, cy = track.to_xy(s, 0.0)
        psi = track.heading_at(s)
        s = s + (px - cx) * np.cos(psi) - (py - cy) * np.sin(psi)  # tangent (cos, -sin)
    cx, cy = track.to_xy(s, 0.0)
    return np.hypot(px - cx, py - cy)


# --------------------------------------------------------------------------------------------
# Closed forms
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("radius", [25.0, 150.0, 400.0])
@pytest.mark.parametrize("direction", ["right", "left"])
def test_circle_closed_form(radius, direction):
    """A circle of radius R: kappa = +-1/R everywhere, length 2 pi R, closes on itself."""
    tr = track_from_segments(
        [arc(radius, 2 * math.pi, direction)], width_left=5, width_right=5, closed=True
    )
    sign = 1.0 if direction == "right" else -1.0
    np.testing.assert_allclose(tr.kappa, sign / radius, rtol=1e-9)
    assert tr.length == pytest.approx(2 * math.pi * radius, rel=1e-12)
    assert tr.closed
    assert (tr.x[-1], tr.y[-1]) == pytest.approx((tr.x[0], tr.y[0]), abs=1e-9)
    assert tr.total_turning == pytest.approx(sign * 2 * math.pi, rel=1e-12)
    # starting at the origin heading +x, the centre lies on the turn's side: (0, -R) for right
    centre_y = -sign * radius
    np.testing.assert_allclose(np.hypot(tr.x, tr.y - centre_y), radius, rtol=1e-12)
    # n > 0 is to the right: inside for a right-hand circle, outside for a left-hand one
    xr, yr = tr.to_xy(tr.s, 2.0)
    np.testing.assert_allclose(np.hypot(xr, yr - centre_y), radius - sign * 2.0, rtol=1e-9)
    # the centreline polyline of a circle does not cross itself
    assert self_crossings(tr.x, tr.y, closed=True).size == 0


def test_skid_pan_source():
    """Thesis Sec 6.3.2: constant 150 m radius; one closed lap of 2 pi * 150 m."""
    tr = _source("skid_pan")
    assert tr.closed
    np.testing.assert_allclose(tr.kappa, 1 / 150.0, rtol=1e-12)
    assert tr.length == pytest.approx(300 * math.pi, rel=1e-12)
    f = tr.casadi_kappa()
    for s in (-1000.0, 10.0, 2500.0):  # periodic: any number of laps
        assert float(f(s)) == pytest.approx(1 / 150.0, rel=1e-9)


def test_bend_90_source():
    """Thesis Sec 7.2.1: 100 m straight, 90 deg arc of 30 m radius, 100 m straight, 10 m wide."""
    tr = _source("bend_90")
    assert tr.length == pytest.approx(200 + 30 * math.pi / 2, rel=1e-12)
    assert tr.total_turning == pytest.approx(math.pi / 2, rel=1e-9)
    assert np.trapezoid(tr.kappa, tr.s) == pytest.approx(math.pi / 2, rel=1e-4)
    np.testing.assert_allclose(tr.width_left, 5.0)  # Table 7.1: t_l = t_r = 5 m
    np.testing.assert_allclose(tr.width_right, 5.0)
    # the arc keeps its exact curvature away from the (5 m) transitions
    mid = (tr.s > 105) & (tr.s < 142)
    np.testing.assert_allclose(tr.kappa[mid], 1 / 30.0, rtol=1e-9)


def test_bend_exact_end_point_and_clothoid_shift():
    """Exact arcs end at (130, -130); a clothoid ramp of length T shifts the exit line by the
    classic transition-curve shift p = T^2 / (24 R) (to first order in T/R)."""
    segs = [straight(100), arc(30, math.pi / 2, "right"), straight(100)]
    exact = track_from_segments(segs, width_left=5, width_right=5)
    assert (exact.x[-1], exact.y[-1]) == pytest.approx((130.0, -130.0), abs=1e-9)
    # every sample of the arc is 30 m from its centre (100, -30)
    on_arc = (exact.s > 100) & (exact.s < 100 + 15 * math.pi)
    np.testing.assert_allclose(
        np.hypot(exact.x[on_arc] - 100, exact.y[on_arc] + 30), 30.0, rtol=1e-12
    )
    T = 5.0
    eased = track_from_segments(segs, width_left=5, width_right=5, transition=T)
    p = T**2 / (24 * 30.0)
    assert eased.x[-1] - 130.0 == pytest.approx(p, rel=0.05)
    assert -130.0 - eased.y[-1] == pytest.approx(p, rel=0.05)
    assert eased.total_turning == pytest.approx(math.pi / 2, rel=1e-12)
    assert eased.length == exact.length


def test_lane_change_source():
    """Thesis Sec 7.2.2: 100 m straight then 25 m radius turns (R 90, L 180, R 90 deg chosen)
    separated by 25 m straights; no net heading change; the first turn is a right-hander."""
    tr = _source("lane_change")
    assert tr.length == pytest.approx(150 + 50 * math.pi, rel=1e-12)
    assert tr.total_turning == pytest.approx(0.0, abs=1e-9)
    assert tr.kappa_at(110.0) == pytest.approx(1 / 25.0)  # right first
    assert tr.kappa_at(200.0) == pytest.approx(-1 / 25.0)
    assert tr.kappa_at(290.0) == pytest.approx(1 / 25.0)
    assert tr.heading[-1] == pytest.approx(0.0, abs=1e-9)


# --------------------------------------------------------------------------------------------
# Round trip: curvature -> heading -> x, y
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("transition", [0.0, 5.0])
def test_segments_round_trip(transition):
    """Integrating the sampled curvature (heading = int kappa, x' = cos psi, y' = -sin psi)
    reproduces the constructor's geometry (closed-form arcs when transition = 0)."""
    # joints on grid nodes (arc lengths 40 and 60 m) so that sampled curvature is exact
    segs = [straight(50), arc(40, 1.0, "right"), straight(30), arc(20, 3.0, "left"), straight(20)]
    tr = track_from_segments(segs, width_left=4, width_right=6, transition=transition, step=0.5)
    psi = integrate.cumulative_trapezoid(tr.kappa, tr.s, initial=0.0)
    # with exact steps, the trapezoid rule errs only at a joint node, by <= ds |dkappa| / 4
    # (the node carries the mean of both sides); with ramps it is exact up to the ramp kinks
    tol = 0.5 * (1 / 20 + 0) / 4 + 1e-9 if transition == 0.0 else 2e-4
    np.testing.assert_allclose(psi, tr.heading, atol=tol)
    fine = np.linspace(0, tr.length, 8 * (tr.s.size - 1) + 1)
    psi_f = np.interp(fine, tr.s, psi)
    x = integrate.cumulative_simpson(np.cos(psi_f), x=fine, initial=0.0)[::8]
    y = integrate.cumulative_simpson(-np.sin(psi_f), x=fine, initial=0.0)[::8]
    np.testing.assert_allclose(x, tr.x, atol=2e-2)
    np.testing.assert_allclose(y, tr.y, atol=2e-2)
    # and track_from_curvature (the other integrator) agrees closely
    again = track_from_curvature(tr.s, tr.kappa, width_left=4, width_right=6)
    np.testing.assert_allclose(again.x, tr.x, atol=5e-3)
    np.testing.assert_allclose(again.y, tr.y, atol=5e-3)


def test_resample_preserves_geometry(brands):
    """resample(): same length and turning; positions agree with the original to_xy."""
    coarse = brands.resample(2.5)
    assert coarse.length == brands.length
    assert coarse.ds == pytest.approx(2.5, rel=1e-3)
    assert coarse.total_turning == pytest.approx(brands.total_turning, rel=1e-6)
    x, y = brands.to_xy(coarse.s, 0.0)
    np.testing.assert_allclose(coarse.x, x, atol=1e-9)
    np.testing.assert_allclose(coarse.y, y, atol=1e-9)
    np.testing.assert_allclose(coarse.kappa, brands.kappa_at(coarse.s), atol=1e-12)


# --------------------------------------------------------------------------------------------
# CSV centrelines
# --------------------------------------------------------------------------------------------


def test_brands_hatch_length_turning_widths(brands):
    """SOURCE.md: 3904.5 m closed; Brands Hatch runs clockwise -> total turning +2 pi (kappa > 0
    right)."""
    assert brands.closed
    assert brands.length == pytest.approx(SOURCE_LENGTHS["BrandsHatch"], rel=0.01)
    assert np.trapezoid(brands.kappa, brands.s) == pytest.approx(2 * math.pi, rel=0.01)
    assert brands.total_turning == pytest.approx(2 * math.pi, rel=1e-9)
    assert brands.width_left.min() > 0 and brands.width_right.min() > 0
    # widths are the file's, interpolated: within the file's range
    _, _, wr, wl = read_tumftm_csv(DATA / "BrandsHatch.csv")
    assert wl.min() - 1e-9 <= brands.width_left.min() <= brands.width_left.max() <= wl.max() + 1e-9
    assert wr.min() - 1e-9 <= brands.width_right.min()
    assert brands.width_right.max() <= wr.max() + 1e-9


def test_brands_hatch_centreline_reproduces_points(brands):
    """to_xy(s, 0) passes within the smoothing's deviation of the CSV points.

    With the default smoothing (20 m wavelength) docs/tracks.md measures a maximum deviation of
    0.06 m at Brands Hatch; 0.15 m bounds it.  Without smoothing the spline interpolates, so the
    points are reproduced to the Hermite interpolation error of the 1 m grid (well below 1 mm).
    """
    x, y, _, _ = read_tumftm_csv(DATA / "BrandsHatch.csv")
    dev = _project(brands, x, y)
    assert dev.max() < 0.15
    assert np.sqrt(np.mean(dev**2)) < 0.03
    exact = track_from_csv(DATA / "BrandsHatch.csv", smoothing=0.0)
    assert _project(exact, x, y).max() < 1e-3


@pytest.mark.parametrize("name", sorted(SOURCE_LENGTHS))
def test_all_shipped_circuits(name):
    """Every shipped circuit: length within 1 % of SOURCE.md, one full turn, no crossing."""
    tr = track_from_csv(DATA / f"{name}.csv")
    assert tr.length == pytest.approx(SOURCE_LENGTHS[name], rel=0.01)
    assert abs(tr.total_turning) == pytest.approx(2 * math.pi, rel=1e-9)


def test_reverse(brands):
    """reverse: same loop driven the other way: turning negated, left and right swapped."""
    rev = track_from_csv(DATA / "BrandsHatch.csv", reverse=True)
    assert rev.length == pytest.approx(brands.length, rel=1e-6)
    assert rev.total_turning == pytest.approx(-brands.total_turning, rel=1e-9)
    s = np.linspace(10, brands.length - 10, 50)
    np.testing.assert_allclose(rev.width_left_at(brands.length - s), brands.width_right_at(s),
                               atol=0.02)
    np.testing.assert_allclose(rev.kappa_at(brands.length - s), -brands.kappa_at(s), atol=2e-3)


def test_brands_hatch_source_yaml(brands):
    """tracks/sources/brands_hatch.yaml builds the same track as the direct call."""
    tr = _source("brands_hatch")
    np.testing.assert_allclose(tr.kappa, brands.kappa)
    assert tr.name == "brands_hatch"


# --------------------------------------------------------------------------------------------
# Conventions, periodic evaluation and CasADi interpolants
# --------------------------------------------------------------------------------------------


def test_lateral_offset_positive_right():
    """On a straight heading +x, n > 0 (SAE y, right) is towards -y; the right edge is there."""
    tr = track_from_segments([straight(50)], width_left=3, width_right=4)
    x, y = tr.to_xy(20.0, 1.5)
    assert (float(x), float(y)) == pytest.approx((20.0, -1.5))
    _, yl, _, yr = tr.edges()
    np.testing.assert_allclose(yl, 3.0)
    np.testing.assert_allclose(yr, -4.0)


def test_periodic_evaluation(brands):
    """Closed tracks are periodic: kappa(s + L) = kappa(s); heading gains one lap's turning."""
    s = np.linspace(0, brands.length, 37)
    np.testing.assert_allclose(brands.kappa_at(s + brands.length), brands.kappa_at(s), atol=1e-12)
    np.testing.assert_allclose(brands.kappa_at(s - 2 * brands.length), brands.kappa_at(s),
                               atol=1e-12)
    np.testing.assert_allclose(brands.heading_at(s + brands.length),
                               brands.heading_at(s) + 2 * math.pi, atol=1e-9)


def test_casadi_interpolants(brands):
    """The B-splines interpolate the samples, are periodic and smooth across s = 0 for closed
    tracks, clamp beyond the ends of open ones, and work on floats, SX and MX."""
    f = brands.casadi_track()
    assert f.name_in() == ["s"]
    assert f.name_out() == ["kappa", "width_left", "width_right"]
    assert not f.has_free()
    idx = np.arange(0, brands.s.size, 97)
    out = f(brands.s[idx])
    np.testing.assert_allclose(np.asarray(out[0]).ravel(), brands.kappa[idx], atol=1e-9)
    np.testing.assert_allclose(np.asarray(out[1]).ravel(), brands.width_left[idx], atol=1e-9)
    np.testing.assert_allclose(np.asarray(out[2]).ravel(), brands.width_right[idx], atol=1e-9)
    k = brands.casadi_kappa()
    L = brands.length
    for s in (3.3, 1234.5):
        assert float(k(s + L)) == pytest.approx(float(k(s)), abs=1e-10)
    # continuous value and slope across the start line
    sx = ca.SX.sym("s")
    dk = ca.Function("dk", [sx], [ca.jacobian(k(sx), sx)])
    assert float(k(-1e-6)) == pytest.approx(float(k(1e-6)), abs=1e-8)
    assert float(dk(L - 1e-6)) == pytest.approx(float(dk(1e-6)), abs=1e-6)
    mx = ca.MX.sym("s")
    g = ca.Function("g", [mx], [k(mx)])
    assert float(g(100.0)) == pytest.approx(float(k(100.0)))
    # open track: constant continuation, never the spline's silent zero
    bend = _source("bend_90")
    kb = bend.casadi_kappa()
    assert float(kb(120.0)) == pytest.approx(1 / 30.0, rel=1e-9)
    assert float(kb(bend.length + 500.0)) == pytest.approx(bend.kappa[-1], abs=1e-12)
    wl = bend.casadi_width_left()
    assert wl.name_out() == ["width_left"]
    assert float(wl(-300.0)) == pytest.approx(5.0)


# --------------------------------------------------------------------------------------------
# Logged data (thesis Sec 4.2.1, Eq 4.51)
# --------------------------------------------------------------------------------------------


def _synthetic_log(noise_u: float, noise_ay: float, seed: int = 7):
    """Known curvature and speed profiles -> (time, U, a_y) sampled at 40 Hz (thesis rate)."""
    s = np.linspace(0.0, 600.0, 60001)
    kappa = 0.03 * np.exp(-(((s - 150) / 25) ** 2)) - 0.02 * np.exp(-(((s - 380) / 35) ** 2))
    speed = 30.0 - 8.0 * np.exp(-(((s - 150) / 60) ** 2)) - 5.0 * np.exp(-(((s - 380) / 70) ** 2))
    t = integrate.cumulative_trapezoid(1.0 / speed, s, initial=0.0)
    tt = np.arange(0.0, t[-1], 1.0 / 40.0)
    d = np.interp(tt, t, s)
    U = np.interp(d, s, speed)
    ay = np.interp(d, s, kappa) * U**2  # Eq 4.51 read backwards
    rng = np.random.default_rng(seed)
    return tt, d, U + rng.normal(0, noise_u, U.size), ay + rng.normal(0, noise_ay, U.size), (
        lambda q: np.interp(q, s, kappa)
    )


def test_logged_reconstructs_known_curvature():
    """Noise-free log: kappa = a_y / U^2 after the filter matches the known profile; distance
    integrated from speed matches the known path length."""
    tt, d, U, ay, kappa_true = _synthetic_log(0.0, 0.0)
    tr = track_from_logged(speed=U, ay=ay, time=tt, width_left=5, width_right=5)
    assert tr.length == pytest.approx(d[-1], rel=1e-4)
    np.testing.assert_allclose(tr.kappa, kappa_true(tr.s), atol=3e-4)
    by_distance = track_from_logged(speed=U, ay=ay, distance=d, width_left=5, width_right=5)
    np.testing.assert_allclose(by_distance.kappa, tr.kappa, atol=1e-4)


def test_logged_filter_removes_noise():
    """With noise, the Chebyshev II filter at least halves the curvature error, and removes
    the error's content beyond the stopband edge (10 m wavelength) almost entirely."""
    tt, d, U, ay, kappa_true = _synthetic_log(0.2, 1.0)
    tr = track_from_logged(speed=U, ay=ay, time=tt, width_left=5, width_right=5)
    err = tr.kappa - kappa_true(tr.s)
    raw = np.interp(tr.s, d, ay / U**2) - kappa_true(tr.s)
    assert np.sqrt(np.mean(err**2)) < 0.5 * np.sqrt(np.mean(raw**2))
    assert np.sqrt(np.mean(err**2)) < 1e-3
    freq = np.fft.rfftfreq(tr.s.size, tr.ds)
    high = freq > 1.0 / 10.0
    win = np.hanning(tr.s.size)  # against leakage of the (non-periodic) low-frequency error
    p_err = np.sum(np.abs(np.fft.rfft(win * err))[high] ** 2)
    p_raw = np.sum(np.abs(np.fft.rfft(win * raw))[high] ** 2)
    assert p_err < 1e-4 * p_raw  # at least the 40 dB stopband attenuation
    # the sign convention of the log
    left = track_from_logged(speed=U, ay=-ay, time=tt, width_left=5, width_right=5,
                             ay_positive="left")
    np.testing.assert_allclose(left.kappa, tr.kappa, atol=1e-12)


def test_logged_example_source():
    """The shipped synthetic log was made from the 90-degree bend (247.1 m, 90 deg)."""
    tr = _source("logged_example")
    assert tr.length == pytest.approx(200 + 15 * math.pi, rel=0.01)
    assert tr.total_turning == pytest.approx(math.pi / 2, rel=0.02)
    assert tr.kappa_at(123.0) == pytest.approx(1 / 30.0, rel=0.15)


def test_logged_closed_lap():
    """A logged closed lap is closed: the total turning becomes exactly 2 pi."""
    R = 100.0
    U = np.full(400, 25.0)
    d = np.linspace(0.0, 2 * math.pi * R, U.size)
    rng = np.random.default_rng(3)
    ay = U**2 / R + rng.normal(0, 0.3, U.size)
    tr = track_from_logged(speed=U, ay=ay, distance=d, width_left=5, width_right=5, closed=True)
    assert tr.total_turning == pytest.approx(2 * math.pi, rel=1e-12)
    assert (tr.x[-1], tr.y[-1]) == pytest.approx((tr.x[0], tr.y[0]), abs=1e-9)
    np.testing.assert_allclose(tr.kappa, 1 / R, rtol=0.05)


# --------------------------------------------------------------------------------------------
# Self-crossing detection
# --------------------------------------------------------------------------------------------


def _brute_force_crossings(x, y, closed):
    pts = np.column_stack([x, y])
    n = len(pts) - 1
    out = set()

    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    for i in range(n):
        for j in range(i + 2, n):
            if closed and i == 0 and j == n - 1:
                continue
            a, b, c, d = pts[i], pts[i + 1], pts[j], pts[j + 1]
            if orient(a, b, c) * orient(a, b, d) < 0 and orient(c, d, a) * orient(c, d, b) < 0:
                out.add((i, j))
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_self_crossings_agree_with_brute_force(seed):
    """The binned sweep finds exactly the crossings that the O(n^2) test finds."""
    rng = np.random.default_rng(seed)
    steps = rng.normal(0, 1, (150, 2)) * rng.uniform(0.2, 2.0, (150, 1))
    p = np.vstack([[0, 0], np.cumsum(steps, axis=0)])
    got = {tuple(map(int, r)) for r in self_crossings(p[:, 0], p[:, 1], closed=False)}
    assert got == _brute_force_crossings(p[:, 0], p[:, 1], closed=False)
    assert len(got) > 0  # random walks do cross


# --------------------------------------------------------------------------------------------
# Bad inputs -> TrackError naming the file and the problem
# --------------------------------------------------------------------------------------------

HEADER = "# x_m,y_m,w_tr_right_m,w_tr_left_m\n"


def _circle_rows(n=40, radius=50.0, wr=4.0, wl=4.0):
    a = np.linspace(0, 2 * math.pi, n, endpoint=False)
    return [f"{radius * math.cos(t):.4f},{radius * math.sin(t):.4f},{wr},{wl}" for t in a]


def _write(tmp_path, rows, header=HEADER, name="bad.csv"):
    p = tmp_path / name
    p.write_text(header + "\n".join(rows) + "\n")
    return p


def test_good_csv_circle(tmp_path):
    """A hand-made CSV circle of radius 50 m: kappa ~ -1/50 (counter-clockwise = left)."""
    tr = track_from_csv(_write(tmp_path, _circle_rows(), name="circle.csv"), smoothing=0.0)
    # 40 points 7.9 m apart: the interpolating cubic spline of a circle errs by ~0.2 % in kappa
    np.testing.assert_allclose(tr.kappa, -1 / 50.0, rtol=5e-3)
    assert tr.name == "circle"


@pytest.mark.parametrize(
    ("mutate", "expected"),
    [
        (lambda r: r[:9], "too few centreline points: 9"),
        (lambda r: [*r[:5], "nan,1.0,4,4", *r[6:]], "NaN or infinite"),
        (lambda r: [*r[:5], "1.0,inf,4,4", *r[6:]], "NaN or infinite"),
        (lambda r: [*r[:5], "1.0,2.0,0,4", *r[6:]], "widths must be > 0"),
        (lambda r: [*r[:5], "1.0,2.0,4,-1", *r[6:]], "widths must be > 0"),
        (lambda r: [*r[:5], "1.0,2.0,4", *r[6:]], "expected 4 comma-separated values"),
        (lambda r: [*r[:5], "1.0,2.0,4,4,9", *r[6:]], "expected 4 comma-separated values"),
        (lambda r: [*r[:5], "1.0,abc,4,4", *r[6:]], "not a number"),
    ],
)
def test_bad_csv(tmp_path, mutate, expected):
    path = _write(tmp_path, mutate(_circle_rows()))
    with pytest.raises(TrackError, match=expected) as info:
        track_from_csv(path)
    assert "bad.csv" in str(info.value)
    assert isinstance(info.value, ValueError) and isinstance(info.value, InputError)


def test_bad_csv_header(tmp_path):
    path = _write(tmp_path, _circle_rows(), header="x,y,wr,wl\n")
    with pytest.raises(TrackError, match=r"bad.csv: line 1: expected the header"):
        track_from_csv(path)


def test_self_crossing_csv(tmp_path):
    """A figure-of-eight centreline is rejected unless allowed."""
    a = np.linspace(0, 2 * math.pi, 80, endpoint=False)
    rows = [f"{100 * math.sin(t):.4f},{50 * math.sin(2 * t):.4f},4,4" for t in a]
    path = _write(tmp_path, rows, name="eight.csv")
    with pytest.raises(TrackError, match=r"eight.csv: the centreline crosses itself"):
        track_from_csv(path)
    tr = track_from_csv(path, allow_self_crossing=True)
    assert tr.total_turning == pytest.approx(0.0, abs=1e-6)  # a figure eight has no net turn


def test_missing_file(tmp_path):
    with pytest.raises(TrackError, match="file not found"):
        track_from_csv(tmp_path / "nope.csv")


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        ({"speed": "zero"}, "speed must be > 0"),
        ({"speed": "negative"}, "speed must be > 0"),
        ({"distance": "repeat"}, "distance must increase strictly"),
        ({"distance": "backwards"}, "distance must increase strictly"),
        ({"ay": "nan"}, "ay is NaN"),
        ({"short": True}, "too few samples"),
    ],
)
def test_bad_logged(tmp_path, change, expected):
    n = 50
    d = np.linspace(0, 200, n)
    U = np.full(n, 20.0)
    ay = np.zeros(n)
    if change.get("speed") == "zero":
        U[10] = 0.0
    if change.get("speed") == "negative":
        U[10] = -3.0
    if change.get("distance") == "repeat":
        d[20] = d[19]
    if change.get("distance") == "backwards":
        d[20] = d[18]
    if change.get("ay") == "nan":
        ay[5] = np.nan
    if change.get("short"):
        d, U, ay = d[:5], U[:5], ay[:5]
    path = tmp_path / "log.csv"
    rows = "\n".join(f"{a},{b},{c}" for a, b, c in zip(d, U, ay, strict=True))
    path.write_text("# test log\ndistance_m,speed_m_s,ay_m_s2\n" + rows + "\n")
    with pytest.raises(TrackError, match=expected) as info:
        track_from_logged_csv(path, width_left=5, width_right=5)
    assert "log.csv" in str(info.value)


def test_bad_logged_header(tmp_path):
    path = tmp_path / "log.csv"
    path.write_text("t,v,a\n" + "\n".join(f"{i},20,0" for i in range(20)) + "\n")
    with pytest.raises(TrackError, match="header must name the columns"):
        track_from_logged_csv(path, width_left=5, width_right=5)


@pytest.mark.parametrize(
    ("segments", "expected"),
    [
        ([(0.0, 0.0)], "length must be > 0"),
        ([(-5.0, 0.0)], "length must be > 0"),
        ([], "segment list is empty"),
    ],
)
def test_bad_segments(segments, expected):
    with pytest.raises(TrackError, match=expected):
        track_from_segments(segments, width_left=5, width_right=5)


@pytest.mark.parametrize("radius", [0.0, -10.0])
def test_bad_arc_radius(radius):
    with pytest.raises(TrackError, match="radius must be > 0"):
        arc(radius, 1.0, "left")


def test_segments_not_closing():
    """A 'closed' loop that misses its start is rejected with the size of the miss."""
    segs = [straight(100), arc(20, math.pi, "right"), straight(90), arc(20, math.pi, "right")]
    with pytest.raises(TrackError, match=r"do not close the loop: the end is 10\.000 m"):
        track_from_segments(segs, width_left=5, width_right=5, closed=True)
    # a stadium that does close is accepted and periodic
    ok = [straight(100), arc(20, math.pi, "right"), straight(100), arc(20, math.pi, "right")]
    tr = track_from_segments(ok, width_left=5, width_right=5, closed=True, transition=4.0)
    assert tr.total_turning == pytest.approx(2 * math.pi, rel=1e-12)
    assert tr.length == pytest.approx(200 + 40 * math.pi, rel=1e-12)


def test_transition_too_long():
    with pytest.raises(TrackError, match="transition 30 m is longer than segment"):
        track_from_segments([straight(20), arc(30, 1.0, "left")], width_left=5, width_right=5,
                            transition=30.0)


# --------------------------------------------------------------------------------------------
# Config schema
# --------------------------------------------------------------------------------------------


def test_config_rejects_bad_values(tmp_path):
    """Schema errors reach the user as 'file: key.path: message' lines (via the loader)."""
    bad = tmp_path / "bad.yaml"
    bad.write_text(textwrap.dedent("""\
        type: segments
        segments:
          - straight: 100
          - arc: {radius: -30, angle_deg: 90, direction: right}
        width: 10
    """))
    with pytest.raises(ConfigError, match=r"\[1\]\.arc\.radius: must be > 0"):
        load(bad, TrackSource)
    bad.write_text("type: segments\nsegments: [{straight: 10}, {bend: 3}]\nwidth: 10\n")
    with pytest.raises(ConfigError, match=r"\[1\]\.bend: unknown key; valid keys here: arc, "):
        load(bad, TrackSource)
    bad.write_text("type: segments\nsegments: [{straight: 10, arc: {radius: 9, angle_deg: 9,"
                   " direction: left}}]\nwidth: 10\n")
    with pytest.raises(ConfigError, match=r"\[0\]: each segment must be \{straight: LENGTH\}"):
        load(bad, TrackSource)
    bad.write_text("type: segments\nsegments: [{straight: 10}]\n")
    with pytest.raises(ConfigError, match="give the track width"):
        load(bad, TrackSource)
    bad.write_text("type: segments\nsegments: [{straight: 10}]\nwidth: 10\nwidth_left: 3\n")
    with pytest.raises(ConfigError, match="not both"):
        load(bad, TrackSource)
    bad.write_text("type: csv\nfile: missing.csv\n")
    with pytest.raises(ConfigError, match="file not found"):
        load(bad, TrackSource)
    bad.write_text("type: oval\n")
    with pytest.raises(ConfigError, match="expected one of"):
        load(bad, TrackSource)


def test_config_model_validate_and_conversions():
    """Without the loader (model_validate): angle_deg -> rad, width -> equal halves."""
    src = SegmentsSource.model_validate({
        "type": "segments",
        "segments": [{"straight": 10}, {"arc": {"radius": 30, "angle_deg": 45,
                                                  "direction": "left"}}],
        "width": 12,
        "closure_tolerance_deg": 1.0,
    })
    assert src.segments[1].arc.angle == pytest.approx(math.pi / 4)
    assert src.half_widths == (6.0, 6.0)
    assert src.closure_tolerance_angle == pytest.approx(math.radians(1.0))
    tr = src.build()
    assert tr.total_turning == pytest.approx(-math.pi / 4)
    with pytest.raises(ValidationError, match="longer than the shortest segment"):
        SegmentsSource.model_validate({"type": "segments", "segments": [{"straight": 10}],
                                       "width": 10, "transition": 20})
    with pytest.raises(ValidationError):
        SegmentsSource.model_validate({"type": "segments", "segments": [{"straight": 10}],
                                       "width": 10, "typo": 1})
