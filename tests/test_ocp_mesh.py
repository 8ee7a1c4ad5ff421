"""The error-controlled mesh of the transient OCP (issue 18, lsd_ocp/ocp/mesh.py).

* :func:`refine_edges` splits exactly the intervals whose estimate exceeds their share of the
  tolerance, by the part count of the assumed order, keeps the end points, and merges only
  where the estimate is far below;
* on the 90-degree bend (thesis Sec 7.2.1, locked axle: one solve per mesh), the estimate
  falls with the step at (at least) the assumed order, the adaptive lap agrees with a fine
  uniform mesh within the tolerance, and its true error is within 3x its estimate;
* a mesh that cannot reach the tolerance within ``mesh_stages`` is written flagged
  (``accuracy_met`` false) and ``lsd-ocp lap`` exits 1; the mesh and its stages round-trip
  through the HDF5 file.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from conftest import ROOT

import lsd_ocp
from lsd_ocp.cli import main
from lsd_ocp.ocp.mesh import MAX_SPLIT, MERGE_FRACTION, ORDER, SAFETY, refine_edges

BEND = ROOT / "tracks" / "bend_90.yaml"


# ---------------------------------------------------------------- refine_edges (no solve)

def test_refine_splits_only_where_the_estimate_exceeds_its_share():
    edges = np.linspace(0.0, 100.0, 11)  # ten 10 m intervals
    tol = 1e-3
    share = SAFETY * tol * 10.0 / 100.0
    eta = np.full(10, 0.5 * share)  # all below their share: nothing split
    eta[3] = 2.0 ** (ORDER - 1.0) * share * 1.01  # needs 3 parts (2 would just miss)
    eta[7] = 1e6 * share  # capped at MAX_SPLIT
    new = refine_edges(edges, eta, tol, max_step=10.0)
    h = np.diff(new)
    assert new[0] == 0.0 and new[-1] == 100.0 and np.all(h > 0)
    assert np.sum(np.isclose(h, 10.0 / 3.0)) == 3
    assert np.sum(np.isclose(h, 10.0 / MAX_SPLIT)) == MAX_SPLIT
    assert new.size - 1 == 10 - 2 + 3 + MAX_SPLIT
    # the old edges all stay (none merged: the others are at half their share)
    assert np.all(np.isin(edges, new))


def test_refine_merges_pairs_far_below_their_share_within_the_coarsest_step():
    edges = np.linspace(0.0, 100.0, 21)  # twenty 5 m intervals
    tol = 1e-3
    share = SAFETY * tol * 5.0 / 100.0
    tiny = 0.1 * MERGE_FRACTION * share / 2.0 ** (ORDER - 1.0)
    new = refine_edges(edges, np.full(20, tiny), tol, max_step=10.0)
    assert np.allclose(np.diff(new), 10.0)  # pairs merged, never past max_step
    again = refine_edges(new, np.full(10, tiny), tol, max_step=10.0)
    assert np.allclose(again, new)


def test_refine_splits_where_the_heading_turns_too_much():
    edges = np.linspace(0.0, 100.0, 11)
    eta = np.zeros(10)
    kappa = lambda s: np.where((s > 40.0) & (s < 50.0), 0.05, 0.0)  # noqa: E731
    new = refine_edges(edges, eta, 1e-3, max_step=10.0, kappa=kappa, max_turn=0.2)
    h = np.diff(new)
    inside = (new[:-1] >= 40.0 - 1e-9) & (new[1:] <= 50.0 + 1e-9)
    assert np.all(0.05 * h[inside] <= 0.2 + 1e-12)
    assert np.any(h[inside] < 10.0)


# ---------------------------------------------------------------- solves on the bend

@pytest.fixture(scope="module")
def locked_laps():
    """The locked bend at 8 and 4 m (uniform), adaptive to 1e-3, and on a fine 0.5 m mesh."""
    run = lambda settings: lsd_ocp.min_time_lap(BEND, diff="locked", settings=settings)  # noqa: E731
    return {"8": run({"step": 8.0, "mesh_sequence": []}),
            "4": run({"step": 4.0, "mesh_sequence": []}),
            "adaptive": run({"accuracy": 1e-3}),
            "fine": run({"step": 0.5, "mesh_sequence": [2.0]})}


def test_the_estimate_falls_with_the_step_at_the_assumed_order(locked_laps):
    e8, e4 = locked_laps["8"].estimated_error, locked_laps["4"].estimated_error
    assert np.isfinite(e8) and np.isfinite(e4) and e8 > 0
    assert e8 / e4 >= 2.0 ** (ORDER - 1.0)


def test_adaptive_lap_agrees_with_the_fine_mesh_and_its_estimate_bounds_the_error(locked_laps):
    ad, fine = locked_laps["adaptive"], locked_laps["fine"]
    assert ad.converged and fine.converged and ad.accuracy_met is True
    true_error = abs(ad.lap_time - fine.lap_time)
    tol = 1e-3 * fine.lap_time
    assert true_error <= tol  # adaptive and fine fixed mesh agree within the tolerance
    assert true_error <= 3.0 * ad.estimated_error  # issue 18 item 2
    assert ad.estimated_error <= tol
    # non-uniform, and coarser than the fine mesh
    h = np.diff(ad["mesh_edges"])
    assert h.max() / h.min() > 1.5
    assert h.size < np.diff(fine["mesh_edges"]).size
    # the stage table: one row per mesh, the last the final one
    st = ad.mesh_stages
    assert st["intervals"][-1] == h.size and st["lap_time"][-1] == pytest.approx(ad.lap_time)
    assert int(st["iterations"].sum()) == ad.iterations
    assert np.all(np.diff(st["estimated_error"]) < 0)  # every refinement lowered it


def test_the_estimate_sums_the_interval_errors(locked_laps):
    lap = locked_laps["4"]
    eta = lap["interval_error"]
    assert eta.size == np.diff(lap["mesh_edges"]).size and np.all(eta >= 0)
    assert eta.sum() == pytest.approx(lap.estimated_error, rel=1e-12)


def test_mesh_and_stages_round_trip_through_hdf5(locked_laps, tmp_path):
    lap = locked_laps["adaptive"]
    back = lsd_ocp.load(lap.to_hdf5(tmp_path / "bend.h5"))
    assert back.accuracy_met is True and back.accuracy == pytest.approx(1e-3)
    assert back.estimated_error == pytest.approx(lap.estimated_error)
    np.testing.assert_array_equal(back["mesh_edges"], lap["mesh_edges"])
    for k, v in lap.mesh_stages.items():
        np.testing.assert_array_equal(back.mesh_stages[k], v)
    assert "mesh" in lap.plot()


def test_a_mesh_that_misses_the_tolerance_is_flagged_and_exits_1(tmp_path):
    cfg = yaml.safe_load(BEND.read_text())
    cfg.update(vehicle=str(ROOT / "configs" / "rwd_touring_car.yaml"),
               source=str(ROOT / "tracks" / "sources" / "bend_90.yaml"),
               transient={"accuracy": 1e-8, "mesh_stages": 1, "diff": "locked"})
    track = tmp_path / "bend_tight.yaml"
    track.write_text(yaml.safe_dump(cfg))
    out = tmp_path / "tight.h5"
    res = CliRunner().invoke(main, ["lap", str(track), "--method", "transient", "-o", str(out)])
    assert res.exit_code == 1, res.output
    assert "Traceback" not in res.output and "accuracy_met" in res.output
    lap = lsd_ocp.load(out)  # written, converged, flagged
    assert lap.converged and lap.accuracy_met is False
    assert lap.estimated_error > 1e-8 * lap.lap_time
    assert lap.mesh_stages["intervals"].size == 2
