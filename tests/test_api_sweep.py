"""The sweep of the study API (issue 16): ``lsd_ocp.api.sweep.sweep`` in memory agrees with the
CLI's result file, ``SweepResult`` round-trips through HDF5, ``best()`` is the optimum of the
objective, and a worker builds one GG solver per distinct car across points that differ only
in the road friction.

Cost: two 2-point GG-area sweeps (one envelope of 9 points each, about 0.5 s a point) and a
4-point QSS-lap sweep on the 90-degree bend (3 speeds x 9 points per map).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import CONFIGS, ROOT

from lsd_ocp.api.result import load
from lsd_ocp.api.sweep import SweepResult, sweep
from lsd_ocp.cache import CACHE
from lsd_ocp.cli import main
from lsd_ocp.sweeps.spec import load_sweep
from lsd_ocp.sweeps.store import SweepStore

CAR = CONFIGS / "rwd_touring_car.yaml"
BEND = ROOT / "tracks" / "bend_90.yaml"

SMALL = f"""\
name: tiny
base: {CAR}
set:
  differential.positive_preload: 80
parameters:
  differential.ramp_angle_drive_deg: [30, 70]
metric:
  type: gg_area
  speeds: [30.0]
  points: 9
"""

# two cars (drive ramp) x two road frictions: the friction is an argument of the GG solves,
# not part of the solver, so each car's solver serves both of its points
FRICTION = f"""\
name: reuse
base: {CAR}
set:
  differential.friction_faces: 4
parameters:
  differential.ramp_angle_drive_deg: [40, 70]
  track.friction: [1.0, 0.8]
metric:
  type: qss_lap
  track: {BEND}
  points: 9
  speeds: [10.0, 30.0, 50.0]
"""


@pytest.fixture(scope="module")
def small(tmp_path_factory) -> tuple[Path, SweepResult]:
    tmp = tmp_path_factory.mktemp("api_sweep")
    path = tmp / "sweep.yaml"
    path.write_text(SMALL)
    return path, sweep(path)


def _same_arrays(a: SweepResult, b: SweepResult, *, timing: bool = True) -> None:
    """Equal arrays, units and dimensions (``timing=False``: but for the wall times, which
    differ between two runs of the same points)."""
    va, vb = a.arrays(), b.arrays()
    assert sorted(va) == sorted(vb)
    for name, x in va.items():
        y = vb[name]
        if not timing and name == "wall_time":
            assert x.units == y.units == "s"
            continue
        assert (x.units, x.dims) == (y.units, y.dims), name
        if np.asarray(x.data).dtype.kind in "OUS":
            assert np.array_equal(np.asarray(x.data, dtype=str), np.asarray(y.data, dtype=str))
        else:
            assert np.allclose(x.data, y.data, rtol=0, atol=0, equal_nan=True), name


def test_in_memory_sweep_writes_nothing_and_converges(small, tmp_path):
    path, res = small
    assert res.path is None and res.converged
    assert res.stats["points"] == res.stats["done"] == 2 and res.stats["failed"] == 0
    assert res.stats["run"] == 2 and res.stats["skipped"] == 0
    # the objective of gg_area is the mean area over the speeds (one speed here)
    grid = res.arrays()
    assert grid["objective"].units == "(m/s^2)^2"
    assert grid["objective"].dims == ("differential.ramp_angle_drive_deg",)
    assert np.array_equal(grid["objective"].data, grid["gg_area"].data[:, 0])
    assert list(grid["differential.ramp_angle_drive_deg"].data) == [30.0, 70.0]
    assert not list(path.parent.glob("*.h5"))


def test_round_trip_through_hdf5(small, tmp_path):
    _, res = small
    back = load(res.to_hdf5(tmp_path / "tiny.h5"))
    assert isinstance(back, SweepResult) and back.sweep is None
    _same_arrays(res, back)
    assert back.best() == res.best()
    assert back.table == res.table
    assert back.converged and back.stats["done"] == res.stats["done"]
    assert back.grid.values == res.grid.values and back.grid.objective == res.grid.objective
    assert [r.outputs for r in back.records] == [r.outputs for r in res.records]
    # written again, the file holds the same points in the same layout
    again = load(back.to_hdf5(tmp_path / "again.h5"))
    _same_arrays(back, again)
    assert set(back.plot()) == {"vs_ramp_angle_drive_deg", "gg_area"}


def test_api_sweep_equals_the_cli_result_file(small, tmp_path):
    path, res = small
    out = tmp_path / "cli.h5"
    with contextlib.chdir(tmp_path):
        run = CliRunner().invoke(main, ["sweep", str(path), "--workers", "1", "-o", str(out)])
    assert run.exit_code == 0, run.output
    assert res.table in run.output
    sw = load_sweep(path)
    store = SweepStore(out, base_hash=sw.base_hash(), parameters=sw.parameters)
    for rec in res.records:
        cli = store.get(rec.key)
        assert cli is not None and cli.ok
        assert cli.objective == rec.objective and cli.gg_area == rec.gg_area
        assert cli.outputs == rec.outputs
    # the CLI's PNGs are the result's figures under its names
    assert sorted(p.name for p in tmp_path.glob("cli_*.png")) == [
        "cli_gg_area.png", "cli_vs_ramp_angle_drive_deg.png"]
    # the API resumes the CLI's file: every point is in it, none is run again
    resumed = sweep(path, output=out)
    assert resumed.stats["skipped"] == 2 and resumed.stats["run"] == 0
    _same_arrays(resumed, res, timing=False)


def test_best_is_the_optimum_of_the_objective(small):
    _, res = small
    objective = [r.objective for r in res.records]
    best = res.best()
    assert best["sense"] == "max" and best["objective"] == max(objective)
    assert res.records[best["index"]].values == best["values"]
    assert best["labels"] == {"differential.ramp_angle_drive_deg":
                              str(best["values"]["differential.ramp_angle_drive_deg"])}
    name, units, _ = res.grid.objective
    as_min = dataclasses.replace(res, grid=dataclasses.replace(res.grid,
                                                               objective=(name, units, "min")))
    assert as_min.best()["objective"] == min(objective)
    assert as_min.best()["index"] != best["index"]


def test_a_worker_builds_one_gg_solver_per_car(tmp_path):
    path = tmp_path / "reuse.yaml"
    path.write_text(FRICTION)
    CACHE.clear("gg_solver")
    before = CACHE.stats()["gg_solver"]
    res = sweep(path, workers=1)
    after = CACHE.stats()["gg_solver"]
    assert res.converged and res.stats["done"] == 4
    # 4 points, 2 cars: each car's solver is built once and reused at the other friction
    assert after.misses - before.misses == 2
    assert after.hits - before.hits == 2
    assert after.groups == 2
    t = res.arrays()["objective"].data  # [ramp, friction]
    assert t.shape == (2, 2) and np.all(np.isfinite(t))
    # less grip, a slower lap (Sec 7.3.1), for both cars
    assert np.all(t[:, 1] > t[:, 0])
    assert res.best()["objective"] == pytest.approx(float(np.min(t)), rel=0, abs=0)
    assert math.isclose(res.best()["values"]["track.friction"], 1.0)
