"""Sweeps with the transient metric (issue 7): minimum time through the 90-degree bend
(Sec 7.2.1) against the road friction (λμ, Sec 7.3.1), each recorded time against a
direct solve of the same point, an unconverged IPOPT point recorded as failed, bad files.

Cost: a 2-point sweep on a coarse 4 m mesh with the locked axle (one solver build, reused by
the second point), two direct re-solves on the cached solver, and one 2-iteration solve of a
tiny problem.
"""

from __future__ import annotations

import contextlib
import math
import re

import pytest
import yaml
from click.testing import CliRunner
from conftest import CONFIGS, ROOT, quiet

from lsd_ocp.cli import main
from lsd_ocp.config.track_file import load_lap_config
from lsd_ocp.jobs.sweep import run_sweep
from lsd_ocp.ocp.strategy import solve_lap as solve_transient
from lsd_ocp.sweeps.spec import load_sweep
from lsd_ocp.sweeps.store import FAILED, SweepStore

BEND = ROOT / "tracks" / "bend_90.yaml"
FRICTIONS = (1.0, 0.85)  # 100 % and 85 % grip, two of the three levels of Sec 7.3.1
STEP = 4.0  # m, coarse mesh: about 15-25 s a point here
SWEEP = f"""\
name: bend_friction
parameters:
  track.friction: [{FRICTIONS[0]}, {FRICTIONS[1]}]
metric:
  type: transient
  track: {BEND}
  settings: {{step: {STEP}, diff: locked}}
"""


def _run_cli(args, cwd):
    with contextlib.chdir(cwd):
        return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("transient_sweep")
    path = tmp / "sweep.yaml"
    path.write_text(SWEEP)
    job = run_sweep(path, workers=1, output=tmp / "bend.h5", progress_factory=quiet)
    by_friction = {r.values["track.friction"]: r for r in job.records}
    return path, job, by_friction


def test_time_rises_as_friction_falls(swept):
    _, job, rec = swept
    assert (job.n_done, job.n_failed) == (2, 0), job.table
    for r in rec.values():
        assert r.outputs["converged"] == 1.0
        assert r.info["ipopt_status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
        assert r.info["mode"] == "locked" and r.outputs["iterations"] >= 1
        assert r.outputs["mesh_step"] == pytest.approx(STEP, rel=0.05)
    friction = FRICTIONS[1]
    t_hi, t_lo = rec[FRICTIONS[0]].objective, rec[friction].objective
    # Sec 7.3.1: less grip, earlier braking and a lower apex speed -> a slower manoeuvre
    assert t_lo > t_hi
    # Upper bound: the lambda = 1 trajectory with every speed scaled by sqrt(lambda) needs
    # lambda times the tyre forces (this car has no downforce, drag ~ U^2) and less power, so
    # it is feasible at lambda and takes T(1) / sqrt(lambda); the optimum can only be faster.
    # (Equality would mean a purely friction-limited manoeuvre; the straights are power-
    # limited, so the time rises by less.)
    assert t_lo < t_hi / math.sqrt(friction)
    # the apex is friction-limited: v_apex = sqrt(lambda mu g R) on the same line.  The thesis
    # reports 29 -> 25 m/s from 100 % to 70 % grip (ratio 0.86 against sqrt(0.7) = 0.84).
    ratio = rec[friction].outputs["min_speed"] / rec[FRICTIONS[0]].outputs["min_speed"]
    assert ratio == pytest.approx(math.sqrt(friction), rel=0.02)
    assert job.best["values"] == {"track.friction": FRICTIONS[0]}
    # the friction is an NLP parameter: the second point reused the first point's solver
    assert job.records[1].outputs["solver_build_time"] == 0.0
    assert any(f.name.endswith("_vs_friction.png") for f in job.files)


def test_store_round_trip_keeps_status_and_outputs(swept):
    path, job, _ = swept
    sweep = load_sweep(path)
    store = SweepStore(job.files[0], base_hash=sweep.base_hash(), parameters=sweep.parameters)
    for r in job.records:
        back = store.get(r.key)
        assert back.objective == r.objective and back.info == r.info
        assert back.outputs == r.outputs


def test_recorded_times_equal_direct_solves(swept):
    # the sweep's path (key path -> point data -> worker) against loading the track file with
    # the friction option and calling solve_transient directly
    _, _, rec = swept
    for friction in FRICTIONS:
        cfg, _ = load_lap_config(BEND, friction=friction)
        st = cfg.transient.model_copy(update={"step": STEP, "diff": "locked"})
        res, _, _ = solve_transient(cfg.vehicle, cfg.source.build(cfg.name), st,
                                    mode="locked", friction=cfg.friction)
        assert res.converged, res.ipopt_status
        assert rec[friction].objective == pytest.approx(res.lap_time, rel=1e-6)
        assert rec[friction].outputs["iterations"] == res.iterations
        assert rec[friction].outputs["min_speed"] == pytest.approx(res["speed"].min(), rel=1e-6)


def test_unconverged_point_is_recorded_failed_with_its_status(tmp_path):
    # a real IPOPT stop at the iteration limit, on a tiny problem (40 m straight, 10 intervals)
    track = tmp_path / "straight.yaml"
    track.write_text(yaml.safe_dump({
        "name": "straight", "vehicle": str(CONFIGS / "rwd_touring_car.yaml"),
        "source": {"type": "segments", "segments": [{"straight": 40}], "width": 10.0,
                   "closed": False, "step": 1.0}}))
    sweep = tmp_path / "fail.yaml"
    sweep.write_text(f"""\
name: fail
parameters:
  track.friction: [1.0]
metric:
  type: transient
  track: {track}
  settings: {{step: {STEP}, diff: locked, guess: simple, mesh_sequence: [], ipopt: {{max_iter: 2}}}}
""")
    out = tmp_path / "fail.h5"
    result = _run_cli(["sweep", sweep, "--workers", "1", "-o", out], tmp_path)
    assert result.exit_code == 1, result.output  # failed points: SolverError, exit code 1
    assert "Traceback" not in result.output
    assert re.search(r"failed: NotConverged: IPOPT did not converge \(Maximum_Iterations"
                     r"_Exceeded, 2 iterations, locked mode\)", result.output), result.output
    assert "optimum: none" in result.output
    s = load_sweep(sweep)
    (rec,) = SweepStore(out, base_hash=s.base_hash(), parameters=s.parameters).records.values()
    assert rec.status == FAILED and math.isnan(rec.objective)  # never a result
    assert rec.info["ipopt_status"] == "Maximum_Iterations_Exceeded"
    assert rec.outputs["iterations"] == 2 and rec.outputs["converged"] == 0.0
    assert math.isfinite(rec.outputs["unconverged_time"])


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        (("track.friction:", "track.frictoin:"),
         r"sweep\.yaml:3: parameters\.track\.frictoin: unknown key; valid keys here: .*friction"),
        (("track.friction: [1.0, 0.85]", "differential.preload: [0, 100]"),
         r"sweep\.yaml:3: parameters\.differential\.preload: unknown key; valid keys here: "
         r".*positive_preload"),
        (("track.friction: [1.0, 0.85]", "track.transient.stepp: [3, 4]"),
         r"sweep\.yaml:3: parameters\.track\.transient\.stepp: unknown key; valid keys here: "
         r".*step"),
        (("step: 4.0", "stepp: 4.0"),
         r"sweep\.yaml:\d+: metric\.settings: stepp: unknown key; valid keys here: .*step"),
        (("[1.0, 0.85]", "[1.0, 2.5]"),
         r"sweep\.yaml:3: parameters\.track\.friction: must be <= 2\.0, got 2\.5"),
    ],
)
def test_bad_transient_sweep_exits_2_with_one_line(tmp_path, change, expected):
    path = tmp_path / "sweep.yaml"
    path.write_text(SWEEP.replace(*change))
    result = _run_cli(["sweep", path, "--workers", "1", "-o", tmp_path / "x.h5"], tmp_path)
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and re.search(expected, lines[0]), result.output
    assert not (tmp_path / "x.h5").exists()  # refused before anything ran


@pytest.mark.parametrize("path", sorted((CONFIGS / "sweeps").glob("*.yaml")),
                         ids=lambda p: p.name)
def test_shipped_sweeps_validate(path):
    sweep = load_sweep(path)
    assert sweep.points and len({p.key for p in sweep.points}) == len(sweep.points)


def test_transient_example_settings_reach_every_point():
    sweep = load_sweep(CONFIGS / "sweeps" / "transient_example.yaml")
    assert sweep.shape == (3,) and sweep.spec.metric.type == "transient"
    frictions = []
    for p in sweep.points:
        _, track = sweep.point_data(p)
        # the metric's settings are merged into the track file's transient section
        assert track["transient"]["step"] == 4.0 and track["transient"]["diff"] == "locked"
        frictions.append(track["friction"])
    assert frictions == [1.0, 0.85, 0.7]  # the grip levels of Sec 7.3.1 (Table 7.5)
