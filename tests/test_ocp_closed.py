"""The transient OCP on a closed circuit: periodic boundary conditions (issue 5, Tracks).

The shipped skid pan (a 150 m radius circle, 10 m wide, ``tracks/skid_pan.yaml``) is symmetric
under rotation, so the periodic minimum-time lap must be steady-state cornering on a circle
concentric with the track.  Its closed forms check the periodic transcription, and its speed is
compared with the QSS cornering limit of the car's GG-V map on the same radius (two methods).
One coarse solve (12 m, locked axle, no mesh sequence: ~5 s) is shared by the tests.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROOT

from lsd_ocp.config.ocp import TransientSettings
from lsd_ocp.config.track_file import load_lap_config
from lsd_ocp.ocp.guess import car_ggv_map
from lsd_ocp.ocp.strategy import solve_lap as solve_transient
from lsd_ocp.qss.lap import cornering_limit

RADIUS = 150.0  # m, tracks/sources/skid_pan.yaml


@pytest.fixture(scope="module")
def skid_pan():
    cfg, _ = load_lap_config(ROOT / "tracks" / "skid_pan.yaml")
    track = cfg.source.build(cfg.name)
    settings = TransientSettings(step=12.0, mesh_sequence=[])
    res, prob, _ = solve_transient(cfg.vehicle, track, settings, mode="locked",
                                   friction=cfg.friction)
    arrays = {k: np.asarray(v.data, dtype=float) for k, v in res.arrays.items()}
    return cfg, track, res, prob, arrays


def test_periodic_lap_converges_and_closes(skid_pan):
    _, track, res, prob, a = skid_pan
    assert prob.closed and track.closed
    assert res.converged, res.ipopt_status
    assert a["s"][0] == 0.0 and a["s"][-1] == pytest.approx(track.length)
    for name in ("U", "V", "r", "n", "psi", "delta", "gamma_t", "omega1", "Fz1"):
        scale = max(np.abs(a[name]).max(), 1.0)
        assert abs(a[name][-1] - a[name][0]) <= 1e-6 * scale, name


def test_periodic_optimum_is_steady_cornering(skid_pan):
    """Rotational symmetry: constant speed, offset and yaw rate round the lap."""
    _, _, _, _, a = skid_pan
    for name in ("speed", "n", "r", "V", "delta"):
        assert np.std(a[name]) <= 1e-3 * np.abs(np.mean(a[name])), name


def test_steady_circle_closed_forms(skid_pan):
    """On a circle of radius R - n at speed v (velocity tangent to the path):
    yaw rate r = v / (R - n), heading error psi = -beta = -atan(V / U), and the lap time
    2 pi (R - n) / v (Eq 7.19-7.22 integrated)."""
    _, _, res, _, a = skid_pan
    v, n = np.mean(a["speed"]), np.mean(a["n"])
    r_line = RADIUS - n
    assert np.mean(a["r"]) == pytest.approx(v / r_line, rel=1e-4)
    assert np.mean(a["psi"]) == pytest.approx(-np.arctan(np.mean(a["V"]) / np.mean(a["U"])),
                                              abs=1e-4)
    assert res.lap_time == pytest.approx(2 * np.pi * r_line / v, rel=1e-5)
    assert a["t"][-1] == pytest.approx(res.lap_time, rel=1e-9)


def test_speed_agrees_with_the_qss_cornering_limit(skid_pan):
    """The transient model's steady speed on the line's radius within 3 % of the QSS limit
    ``U^2 / R = ay_peak(U)`` of the car's GG-V map (measured: 1.1 % below; the GG-V map uses
    the car's plate LSD and the QSS point model, the lap the exactly locked axle)."""
    cfg, _, _, _, a = skid_pan
    ggv = car_ggv_map(cfg.vehicle, cfg.friction)  # the map behind the solve's QSS guess
    r_line = RADIUS - np.mean(a["n"])
    u_qss = float(cornering_limit(ggv, np.array([1.0 / r_line]))[0])
    assert np.mean(a["speed"]) == pytest.approx(u_qss, rel=0.03)
