"""Road friction along the track (issue 19 item 4): ``friction:`` as a list of sectors.

The QSS lap scales the GG-V map by λμ(s) at each point, so a wet sector slows the lap only in
and just around it; ``--friction`` multiplies the whole profile; bad sector lists give the one
line of ``lsd-ocp check`` and ``lsd-ocp lap`` (exit 2) and write nothing.
"""

from __future__ import annotations

import typing
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from conftest import ROOT, one_error, tree_hashes

import lsd_ocp
from lsd_ocp.cli import main
from lsd_ocp.config.lap import FRICTION_BLEND, friction_profile
from lsd_ocp.config.track_file import load_lap_config

TRACKS = ROOT / "tracks"
#: The wet sector on Brands Hatch: a stretch of the centreline away from the slowest apex.
WET = {"from_m": 1200.0, "to_m": 1650.0, "scale": 0.8}


def _invoke(*args) -> typing.Any:
    return CliRunner().invoke(main, [str(a) for a in args])


def _track(d: Path, name: str, **changes) -> Path:
    """tracks/<name>.yaml written to ``d`` with absolute vehicle and source paths and
    ``changes`` set at the top level."""
    top = yaml.safe_load((TRACKS / f"{name}.yaml").read_text())
    top["vehicle"] = str((TRACKS / top["vehicle"]).resolve())
    top["source"] = str((TRACKS / top["source"]).resolve())
    top.update(changes)
    d.mkdir(parents=True, exist_ok=True)
    path = d / f"{name}.yaml"
    path.write_text(yaml.safe_dump(top, sort_keys=False))
    return path


def test_profile_is_one_outside_and_the_scale_inside():
    from lsd_ocp.config.lap import FrictionSector

    sec = [FrictionSector(**WET)]
    s = np.array([0.0, WET["from_m"] - 20 * FRICTION_BLEND, 1425.0,
                  WET["to_m"] + 20 * FRICTION_BLEND, 3000.0])
    lam = friction_profile(s, sec)
    assert lam[[0, 1, 3, 4]].tolist() == [1.0] * 4  # the blend has died out in float64
    assert lam[2] == pytest.approx(0.8, abs=1e-12)
    edge = friction_profile(np.array([WET["from_m"]]), sec)[0]
    assert edge == pytest.approx(0.9, abs=1e-3)  # half-way at the edge: a smooth blend
    assert np.allclose(friction_profile(s, sec, 0.9), 0.9 * lam, rtol=0, atol=1e-15)


@pytest.fixture(scope="module")
def brands(tmp_path_factory):
    d = tmp_path_factory.mktemp("brands")
    dry = lsd_ocp.qss_lap(_track(d / "dry", "brands_hatch"), line="centreline")
    wet = lsd_ocp.qss_lap(_track(d / "wet", "brands_hatch", friction=[WET]), line="centreline")
    return dry, wet


def test_a_wet_sector_slows_the_qss_lap_only_around_it(brands):
    dry, wet = brands
    assert np.array_equal(dry.s, wet.s)
    lost = wet.lap_time - dry.lap_time
    assert lost > 0.1  # 450 m at 80 % grip: a clear loss, not noise
    assert np.all(wet.U <= dry.U + 1e-9)  # less grip never makes a point faster
    # Far from the sector the profile is the dry one: > 300 m before it (more than the
    # braking distance into the sector from the top speed of this car, ~200 m, plus the
    # 20 blend lengths in which tanh reaches 1 in float64) and > 600 m after it (the
    # acceleration back up to the dry profile ends at the next corner's limit).
    far = (dry.s < WET["from_m"] - 300.0) | (dry.s > WET["to_m"] + 600.0)
    assert far.sum() > 0.5 * dry.s.size
    np.testing.assert_allclose(wet.U[far], dry.U[far], rtol=0, atol=1e-9)
    inside = (dry.s > WET["from_m"] + 50.0) & (dry.s < WET["to_m"] - 50.0)
    assert np.all(wet.U[inside] < dry.U[inside])  # slower everywhere inside the sector


def test_friction_option_multiplies_the_sector_profile(tmp_path):
    plain = _track(tmp_path / "plain", "bend_90", friction=0.9)
    ones = _track(tmp_path / "ones", "bend_90",
                  friction=[{"from_m": 20.0, "to_m": 60.0, "scale": 1.0}])
    wet = _track(tmp_path / "wet", "bend_90",
                 friction=[{"from_m": 20.0, "to_m": 60.0, "scale": 0.8}])
    s = np.linspace(0.0, 150.0, 301)
    cfg, text = load_lap_config(wet, friction=0.9)
    base, _ = load_lap_config(wet)
    assert cfg.friction_scale == 0.9 and "friction_scale: 0.9" in text
    np.testing.assert_allclose(cfg.friction_at(s), 0.9 * base.friction_at(s), rtol=1e-15)
    # a list of scale 1 with --friction 0.9 is the plain number 0.9: the same QSS lap
    a = lsd_ocp.qss_lap(plain, line="centreline")
    b = lsd_ocp.qss_lap(ones, friction=0.9, line="centreline")
    assert b.friction == 0.9
    np.testing.assert_allclose(b.U, a.U, rtol=1e-12)
    assert b.lap_time == pytest.approx(a.lap_time, rel=1e-12)
    # and on the number form --friction still replaces the number (as before)
    assert load_lap_config(plain, friction=0.7)[0].friction == 0.7


@pytest.mark.parametrize(
    ("friction", "key", "needle"),
    [
        ([], "friction", "empty"),
        ([{"from_m": 50.0, "to_m": 50.0, "scale": 0.8}], "friction[0].to_m", "after its start"),
        ([{"from_m": 50.0, "to_m": 20.0, "scale": 0.8}], "friction[0].to_m", "after its start"),
        ([{"from_m": 20.0, "to_m": 60.0, "scale": 0.0}], "friction[0].scale", "0.05"),
        ([{"from_m": 20.0, "to_m": 60.0, "scale": -0.5}], "friction[0].scale", "0.05"),
        ([{"from_m": 20.0, "to_m": 60.0, "scale": 0.8, "wet": True}], "friction[0]", "wet"),
        ([{"from_m": 20.0, "to_m": 60.0, "scale": 0.8},
          {"from_m": 40.0, "to_m": 80.0, "scale": 0.9}], "friction", "overlapping"),
        # the bend is 247 m long: a sector from 900 m would change nothing (needs the geometry)
        ([{"from_m": 20.0, "to_m": 60.0, "scale": 0.8},
          {"from_m": 900.0, "to_m": 1000.0, "scale": 0.8}], "friction[1].from_m", "247.1"),
    ],
)
def test_bad_sector_lists_give_one_line(tmp_path, friction, key, needle):
    path = _track(tmp_path / "t", "bend_90", friction=friction)
    before = tree_hashes(tmp_path)
    line = one_error(_invoke("check", path), "bend_90.yaml", key, needle)
    out = tmp_path / "out"
    assert one_error(_invoke("lap", path, "-o", out / "lap.h5")) == line
    assert tree_hashes(tmp_path) == before
    assert not out.exists()


# --------------------------------------------------------------------------------------------
# The transient OCP: λμ is a per-point NLP parameter (friction times friction_profile)
# --------------------------------------------------------------------------------------------
COARSE = {"step": 4.0, "mesh_sequence": []}
#: A wet stretch on the bend's entry straight (0-100 m), where the car brakes for the corner.
WET_ENTRY = [{"from_m": 40.0, "to_m": 95.0, "scale": 0.7}]
_SPACES = ("ocp_model", "ocp_nlp", "ocp_solver")


def _misses() -> dict[str, int]:
    from lsd_ocp.cache import CACHE

    stats = CACHE.stats()
    return {ns: stats[ns].misses for ns in _SPACES}


@pytest.fixture(scope="module")
def bend_laps(tmp_path_factory):
    from lsd_ocp.cache import CACHE

    d = tmp_path_factory.mktemp("bend")
    plain = _track(d / "plain", "bend_90", friction=0.9)
    ones = _track(d / "ones", "bend_90", friction=[{"from_m": 40.0, "to_m": 95.0, "scale": 1.0}])
    wet = _track(d / "wet", "bend_90", friction=WET_ENTRY)
    out = {}
    CACHE.clear("locked_solution")  # each lap solved here, none reused from another
    out["plain"] = lsd_ocp.min_time_lap(plain, diff="locked", settings=COARSE)
    CACHE.clear("locked_solution")
    out["ones"] = lsd_ocp.min_time_lap(ones, diff="locked", settings=COARSE, friction=0.9)
    CACHE.clear("locked_solution")
    out["dry"] = lsd_ocp.min_time_lap(ones, diff="locked", settings=COARSE)
    CACHE.clear("locked_solution")
    mark = _misses()
    out["wet"] = lsd_ocp.min_time_lap(wet, diff="locked", settings=COARSE)
    out["wet_misses"] = {k: v - mark[k] for k, v in _misses().items()}
    return out


def test_uniform_sectors_equal_the_scalar_friction(bend_laps):
    a, b = bend_laps["plain"], bend_laps["ones"]
    assert a.converged and b.converged
    assert b.lap_time == pytest.approx(a.lap_time, rel=1e-9)
    assert bend_laps["dry"].lap_time < a.lap_time  # 0.9 everywhere is slower than dry


def test_wet_entry_is_slower_and_re_solves_without_a_build(bend_laps):
    dry, wet = bend_laps["dry"], bend_laps["wet"]
    assert dry.converged and wet.converged
    assert wet.lap_time > dry.lap_time + 1e-2  # braking on 70 % grip into the corner
    # the same built model, NLP graph and solver: only the parameter vector changed
    assert bend_laps["wet_misses"] == {ns: 0 for ns in _SPACES}
    assert wet.result.attrs["solver_build_time"] == 0.0


def test_point_parameters_scale_only_the_friction_row():
    from lsd_ocp.models.parameters import ParameterLayout
    from lsd_ocp.ocp.problem import point_parameters

    layout = ParameterLayout((("friction", 1), ("eps_dw", 1), ("mass", 1)))
    out = point_parameters(layout, np.array([0.9, 0.05, 1200.0]), np.array([1.0, 0.5, 2.0]))
    assert out.shape == (3, 3)
    assert out[0].tolist() == [0.9, 0.45, 1.8]
    assert out[1].tolist() == [0.05] * 3 and out[2].tolist() == [1200.0] * 3


def test_the_error_controlled_mesh_sees_the_wet_sector(tmp_path):
    # the mesh's error estimate evaluates the model between the collocation points with the
    # friction profile there: the adaptive lap agrees with a fine uniform one within its
    # tolerance, and its estimate bounds the true error (issue 18's check, now with a sector)
    wet = _track(tmp_path / "wet", "bend_90", friction=WET_ENTRY)
    adaptive = lsd_ocp.min_time_lap(wet, diff="locked", settings={"accuracy": 1e-4})
    fine = lsd_ocp.min_time_lap(wet, diff="locked", settings={"step": 1.0})
    assert adaptive.converged and fine.converged and adaptive.accuracy_met is True
    true = abs(adaptive.lap_time - fine.lap_time)
    assert true <= 1e-4 * fine.lap_time
    assert true <= 3.0 * adaptive.estimated_error
