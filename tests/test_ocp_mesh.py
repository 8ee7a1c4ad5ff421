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

import itertools

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from conftest import ROOT

import lsd_ocp
from lsd_ocp.cli import main
from lsd_ocp.ocp.mesh import (
    MARK_FRACTION,
    MAX_SPLIT,
    MERGE_FRACTION,
    MIN_STEP,
    ORDER,
    refine_edges,
)

BEND = ROOT / "tracks" / "bend_90.yaml"


# ---------------------------------------------------------------- refine_edges (no solve)

def test_refine_marks_the_smallest_set_holding_the_mark_fraction():
    edges = np.linspace(0.0, 100.0, 11)  # ten 10 m intervals
    eta = np.array([1.0, 1.0, 1.0, 60.0, 1.0, 1.0, 1.0, 3.75, 1.0, 1.0])
    new = refine_edges(edges, eta, max_step=10.0)
    h = np.diff(new)
    assert new[0] == 0.0 and new[-1] == 100.0 and np.all(h > 0)
    # 60 alone is 60/72 > MARK_FRACTION of the sum: only interval 3 is split, in 2 parts
    assert 60.0 / eta.sum() >= MARK_FRACTION
    assert np.allclose(new[(new > 30.0) & (new < 40.0)], 35.0)
    assert new.size - 1 == 11
    # with the 60 lowered to 8, more are marked; parts = 2 (eta / floor)^(1/ORDER)
    eta[3] = 8.0
    new = refine_edges(edges, eta, max_step=10.0)
    cum = np.cumsum(np.sort(eta)[::-1])
    n_mark = int(np.searchsorted(cum, MARK_FRACTION * eta.sum()) + 1)
    assert n_mark >= 2
    parts = np.array([np.sum((new > a + 1e-9) & (new < b - 1e-9)) + 1  # per old interval
                      for a, b in itertools.pairwise(edges)])
    marked = np.argsort(-eta, kind="stable")[:n_mark]
    floor = eta[marked].min()
    expect = np.ones(10, dtype=int)
    expect[marked] = np.clip(np.ceil(2.0 * (eta[marked] / floor) ** (1.0 / ORDER) - 1e-12),
                             1, MAX_SPLIT).astype(int)
    np.testing.assert_array_equal(parts, expect)
    assert np.all(np.isin(edges, new))  # nothing merged: no indicator is far below the mean


def test_refine_never_makes_a_part_shorter_than_the_floor():
    edges = np.array([0.0, 10.0, 10.15, 10.35, 20.0])  # 10, 0.15, 0.2 and 9.65 m
    eta = np.array([1.0, 1e6, 1e6, 1.0])  # the two short ones hold almost everything
    new = refine_edges(edges, eta, max_step=10.0)
    h = np.diff(new)
    assert h.min() >= MIN_STEP - 1e-12
    assert np.sum((new > 10.0 + 1e-9) & (new < 10.15 - 1e-9)) == 0  # 0.15 m: no split
    assert np.sum((new > 10.15 + 1e-9) & (new < 10.35 - 1e-9)) == 1  # 0.2 m: in two


def test_refine_merges_pairs_far_below_the_mean_within_the_coarsest_step():
    edges = np.linspace(0.0, 100.0, 21)  # twenty 5 m intervals
    eta = np.full(20, 1e-9)
    eta[0] = 1.0  # the mean is 0.05; the others are far below MERGE_FRACTION of it
    assert 2e-9 < MERGE_FRACTION * eta.mean()
    new = refine_edges(edges, eta, max_step=10.0)
    h = np.diff(new)
    assert np.allclose(h[:2], 2.5)  # the first interval split
    # the other 19 merged in pairs, never past max_step; the odd one out stays
    assert np.allclose(h[2:-1], 10.0) and h[-1] == pytest.approx(5.0)
    assert new[-1] == 100.0


def test_refine_splits_where_the_heading_turns_too_much():
    edges = np.linspace(0.0, 100.0, 11)
    eta = np.zeros(10)
    kappa = lambda s: np.where((s > 40.0) & (s < 50.0), 0.05, 0.0)  # noqa: E731
    new = refine_edges(edges, eta, max_step=10.0, kappa=kappa, max_turn=0.2)
    h = np.diff(new)
    inside = (new[:-1] >= 40.0 - 1e-9) & (new[1:] <= 50.0 + 1e-9)
    assert np.all(0.05 * h[inside] <= 0.2 + 1e-12)
    assert np.any(h[inside] < 10.0)


# ---------------------------------------------------------------- solves on the bend

@pytest.fixture(scope="module")
def locked_laps():
    """The locked bend at 4 and 2 m (uniform), adaptive to 1e-4, and on a fine 0.5 m mesh."""
    run = lambda settings: lsd_ocp.min_time_lap(BEND, diff="locked", settings=settings)  # noqa: E731
    return {"4": run({"step": 4.0, "mesh_sequence": []}),
            "2": run({"step": 2.0, "mesh_sequence": [4.0]}),
            "adaptive": run({"accuracy": 1e-4}),
            "fine": run({"step": 0.5, "mesh_sequence": [2.0]})}


def test_the_estimate_of_a_uniform_mesh_is_the_size_of_its_true_error(locked_laps):
    fine = locked_laps["fine"].lap_time
    for key in ("4", "2"):
        lap = locked_laps[key]
        true = abs(lap.lap_time - fine)
        assert np.isfinite(lap.estimated_error) and lap.estimated_error > 0
        assert true <= 3.0 * lap.estimated_error, key
        assert lap.estimated_error <= 10.0 * true + 1e-5, key  # not a loose bound


def test_adaptive_lap_agrees_with_the_fine_mesh_and_its_estimate_bounds_the_error(locked_laps):
    ad, fine = locked_laps["adaptive"], locked_laps["fine"]
    assert ad.converged and fine.converged and ad.accuracy_met is True
    true_error = abs(ad.lap_time - fine.lap_time)
    tol = 1e-4 * fine.lap_time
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
    assert st["intervals"].size >= 2  # a first mesh is never accepted
    assert st["estimated_error"][-1] == pytest.approx(ad.estimated_error)


def test_the_interval_indicators_bound_the_estimate(locked_laps):
    lap = locked_laps["4"]  # a fixed mesh: the estimate is the mesh's own
    eta = lap["interval_error"]
    assert eta.size == np.diff(lap["mesh_edges"]).size and np.all(eta >= 0)
    # |sum e_k| + sum c_k <= sum (|e_k| + c_k): the indicators bound the estimate
    assert lap.estimated_error <= eta.sum() * (1.0 + 1e-12)


def test_mesh_and_stages_round_trip_through_hdf5(locked_laps, tmp_path):
    lap = locked_laps["adaptive"]
    back = lsd_ocp.load(lap.to_hdf5(tmp_path / "bend.h5"))
    assert back.accuracy_met is True and back.accuracy == pytest.approx(1e-4)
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
