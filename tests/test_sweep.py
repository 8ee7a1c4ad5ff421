"""Sweeps (issue 7): Dask and process pools agree with the serial run, kill-and-resume agrees
with an uninterrupted run, the drive-ramp trend of thesis Sec 5.4.1, and bad sweep files."""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import quiet

from lsd_ocp.api.sweep import evaluate_point
from lsd_ocp.config.sweep import grid_values
from lsd_ocp.errors import ConfigError, InputError, LsdOcpError
from lsd_ocp.jobs.sweep import run_sweep
from lsd_ocp.sweeps.run import run_batch
from lsd_ocp.sweeps.spec import load_sweep
from lsd_ocp.sweeps.store import FAILED, PointRecord, SweepStore

ROOT = Path(__file__).resolve().parents[1]
CAR = ROOT / "configs" / "rwd_touring_car.yaml"
BRANDS = ROOT / "tracks" / "brands_hatch.yaml"

# A cheap GG-area sweep: 2 x 2 points, one envelope of 9 points each (about 0.5 s a point).
SMALL = f"""\
name: tiny
base: {CAR}
set:
  differential.positive_preload: 80
parameters:
  differential.ramp_angle_drive_deg: [30, 70]
  differential.friction_faces: [4, 16]
metric:
  type: gg_area
  speeds: [30.0]
  points: 9
"""


class _Stop(Exception):
    """Raised by the progress hook to simulate a sweep killed after k points."""


class _KillAfter:
    def __init__(self, k: int):
        self.k, self.n = k, 0

    def update(self, n: int) -> None:
        self.n += n
        if self.n >= self.k:
            raise _Stop

    def close(self) -> None:
        pass


def _write(tmp: Path, text: str, name: str = "sweep.yaml") -> Path:
    p = tmp / name
    p.write_text(text)
    return p


def _values(job) -> list[tuple[str, str, float, tuple[float, ...]]]:
    return [(r.key, r.status, r.objective, tuple(r.gg_area)) for r in job.records]


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("serial")
    path = _write(tmp, SMALL)
    job = run_sweep(path, workers=1, output=tmp / "serial.h5", progress_factory=quiet)
    return path, job


def test_grid_expansion_matches_thesis_ramp_range():
    # Sec 5.4.1: drive and coast ramps 30-70 deg in 5 deg increments -> 9 values each
    assert grid_values(30, 70, 5) == [30, 35, 40, 45, 50, 55, 60, 65, 70]
    assert grid_values(0.0, 0.3, 0.1) == [0.0, 0.1, 0.2, 0.3]
    sweep = load_sweep(ROOT / "configs" / "sweeps" / "ramp_9x9.yaml")
    assert sweep.shape == (9, 9) and len(sweep.points) == 81
    assert len({p.key for p in sweep.points}) == 81
    car, track = sweep.point_data(sweep.points[10])  # the fixed setup of Figs 5.6-5.8
    assert car["differential"]["friction_faces"] == 16
    assert track["vehicle"] is car


def test_serial_run_records_every_point(serial):
    _, job = serial
    assert (job.n_points, job.n_done, job.n_failed, job.n_run) == (4, 4, 0, 4)
    assert all(r.ok and math.isfinite(r.objective) and r.objective > 0 for r in job.records)
    # the objective of gg_area is the mean area over the speeds (one speed here)
    assert all(r.objective == r.gg_area[0] for r in job.records)
    best = max(job.records, key=lambda r: r.objective)
    assert job.best["objective"] == best.objective
    assert "optimum" in job.table and job.table.count("\n") == 5
    assert all(f.exists() for f in job.files)


def test_dask_local_cluster_identical_to_serial(serial, tmp_path):
    import distributed  # the test extra installs dask[distributed]

    path, ref = serial
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        job = run_sweep(path, scheduler=cluster.scheduler_address,
                        output=tmp_path / "dask.h5", progress_factory=quiet)
    assert _values(job) == _values(ref)
    assert len({r.worker for r in job.records}) >= 1


def test_process_pool_identical_to_serial(serial, tmp_path):
    path, ref = serial
    job = run_sweep(path, workers=2, output=tmp_path / "pool.h5", progress_factory=quiet)
    assert _values(job) == _values(ref)


def test_kill_and_resume_identical_to_uninterrupted(serial, tmp_path):
    path, ref = serial
    out = tmp_path / "resumed.h5"
    with pytest.raises(_Stop):
        run_sweep(path, workers=1, output=out, progress_factory=lambda n, s: _KillAfter(2))
    # the file holds exactly the points finished before the kill, nothing half-written
    store = SweepStore(out, base_hash=load_sweep(path).base_hash(),
                       parameters=list(load_sweep(path).spec.parameters))
    assert len(store.records) == 2 and all(r.ok for r in store.records.values())
    assert not list(tmp_path.glob(".*.tmp"))
    job = run_sweep(path, workers=1, output=out, progress_factory=quiet)
    assert (job.n_skipped, job.n_run, job.n_done) == (2, 2, 4)
    assert _values(job) == _values(ref)
    again = run_sweep(path, workers=1, output=out, progress_factory=quiet)
    assert (again.n_skipped, again.n_run) == (4, 0)


def test_retry_failed_reruns_only_failed_points(serial, tmp_path):
    path, ref = serial
    out = tmp_path / "retry.h5"
    sweep = load_sweep(path)
    store = SweepStore(out, base_hash=sweep.base_hash(), parameters=sweep.parameters)
    for rec in ref.records[:3]:
        store.add(rec, write=False)
    p = sweep.points[3]
    store.add(PointRecord(key=p.key, values=p.values, status=FAILED, reason="RuntimeError: x"))
    job = run_sweep(path, workers=1, output=out, progress_factory=quiet)
    assert (job.n_run, job.n_failed) == (0, 1)  # a failed point is not re-run by default
    assert "failed: RuntimeError: x" in job.table
    job = run_sweep(path, workers=1, output=out, retry_failed=True, progress_factory=quiet)
    assert (job.n_run, job.n_failed, job.n_done) == (1, 0, 4)
    assert _values(job) == _values(ref)


def test_a_failing_point_is_recorded_with_its_reason_and_the_batch_goes_on(serial):
    path, ref = serial
    sweep = load_sweep(path)
    good = sweep.points[0]
    car, _ = sweep.point_data(good)
    bad = {**car, "vehicle": {**car["vehicle"], "mass": -5.0}}  # invalid inside the worker
    metric = sweep.spec.metric.model_dump(mode="json")
    out = run_batch(evaluate_point, metric,
                    [("bad", {}, bad, None), (good.key, good.values, car, None)])
    assert out[0]["status"] == FAILED and "ValidationError" in out[0]["reason"]
    assert "mass" in out[0]["reason"]
    assert out[1]["status"] == "done" and out[1]["objective"] == ref.records[0].objective


def test_killed_process_resumes_identically(serial, tmp_path):
    # a real kill: SIGKILL a sweep running in another process once a point is in the file
    path, ref = serial
    out = tmp_path / "killed.h5"
    code = (f"from lsd_ocp.jobs.sweep import run_sweep\n"
            f"run_sweep({str(path)!r}, workers=1, output={str(out)!r})\n")
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    sweep = load_sweep(path)

    def count() -> int:
        if not out.exists():
            return 0
        return len(SweepStore(out, base_hash=sweep.base_hash(),
                              parameters=sweep.parameters).records)

    try:
        deadline = time.monotonic() + 120
        while count() < 1 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
    n = count()
    assert 1 <= n < 4, n
    job = run_sweep(path, workers=1, output=out, progress_factory=quiet)
    assert (job.n_skipped, job.n_run) == (n, 4 - n)
    assert _values(job) == _values(ref)


def test_changed_base_config_is_refused(serial, tmp_path):
    path, ref = serial
    out = tmp_path / "mixed.h5"
    sweep = load_sweep(path)
    store = SweepStore(out, base_hash=sweep.base_hash(), parameters=sweep.parameters)
    store.add(ref.records[0])
    changed = _write(tmp_path, SMALL.replace("positive_preload: 80", "positive_preload: 90"),
                     "changed.yaml")
    with pytest.raises(InputError, match="different base config"):
        run_sweep(changed, workers=1, output=out, progress_factory=quiet)
    other = _write(tmp_path, SMALL.replace("differential.friction_faces: [4, 16]",
                                           "differential.ramp_angle_coast_deg: [45]"), "o.yaml")
    with pytest.raises(InputError, match="varies"):
        run_sweep(other, workers=1, output=out, progress_factory=quiet)
    # the refused runs left the file as it was
    assert len(SweepStore(out, base_hash=sweep.base_hash(),
                          parameters=sweep.parameters).records) == 1


def test_lap_time_falls_with_drive_ramp_then_saturates(tmp_path):
    # Sec 5.4.1 / Fig 5.7: lower drive ramp angles cut the lap time until saturation below
    # about 40 deg.  Cheap setup that shows it: 4 friction faces and no preload (so the 70 deg
    # ramp is far from locked), a 5-speed x 17-point GG-V map.
    text = f"""\
name: drive_ramp
base: {CAR}
set:
  differential.friction_faces: 4
  differential.positive_preload: 0
  differential.negative_preload_drive: 0
parameters:
  differential.ramp_angle_drive_deg: {{start: 30, stop: 70, step: 10}}
metric:
  type: qss_lap
  track: {BRANDS}
  points: 17
  speeds: [10.0, 23.36, 36.72, 50.08, 63.44]
"""
    job = run_sweep(_write(tmp_path, text), workers=2, output=tmp_path / "ramp.h5",
                    progress_factory=quiet)
    assert job.n_done == 5
    t = {r.values["differential.ramp_angle_drive_deg"]: r.objective for r in job.records}
    assert t[70] > t[60] > t[50]
    drop = t[70] - t[40]
    assert drop > 0.2  # a visible gain from the ramp (the thesis has ~1.5 s over 70-40 deg)
    assert abs(t[30] - t[40]) < 0.05 * drop  # saturated below 40 deg
    assert job.best["values"]["differential.ramp_angle_drive_deg"] <= 50
    assert any(f.name.endswith("_vs_ramp_angle_drive_deg.png") for f in job.files)


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        (("differential.friction_faces: [4, 16]", "differential.ramp_angel_deg: [4, 16]"),
         r"sweep\.yaml:\d+: parameters\.differential\.ramp_angel_deg: unknown key; valid keys"),
        (("[4, 16]", "{start: 16, stop: 4, step: 2}"),
         r"sweep\.yaml:\d+: parameters\.differential\.friction_faces: empty grid: stop \(4\) "
         r"is below start \(16\)"),
        (("[4, 16]", "[]"),
         r"sweep\.yaml:\d+: parameters\.differential\.friction_faces: empty list of values"),
        (("[4, 16]", "{start: 4, stop: 16, step: 0}"),
         r"parameters\.differential\.friction_faces: step must be > 0, got 0"),
        (("[4, 16]", "[4, 7]"),
         r"sweep\.yaml:\d+: parameters\.differential\.friction_faces: must be a positive even "
         r"integer, got 7"),
        (("[30, 70]", "[30, 95]"),
         r"sweep\.yaml:\d+: parameters\.differential\.ramp_angle_drive_deg: must be < .*got 95"),
        (("type: gg_area", "type: gg_areas"), r"sweep\.yaml:\d+: metric.*gg_areas"),
        (("differential.positive_preload: 80", "vehicle.mass.value: 3"),
         r"sweep\.yaml:\d+: set\.vehicle\.mass\.value: vehicle\.mass is a value .*not a "
         r"section"),
    ],
)
def test_bad_sweep_files_get_clear_errors(tmp_path, change, expected):
    path = _write(tmp_path, SMALL.replace(*change))
    with pytest.raises(ConfigError) as info:
        load_sweep(path)
    assert isinstance(info.value, LsdOcpError)  # the CLI turns these into exit code 2
    assert any(__import__("re").search(expected, m) for m in info.value.messages), \
        info.value.messages
    # one line per problem, each beginning with the sweep file
    assert all(m.startswith("sweep.yaml") or "sweep.yaml" in m.split(": ")[0]
               for m in info.value.messages)


def test_shipped_small_example_validates():
    sweep = load_sweep(ROOT / "configs" / "sweeps" / "small_example.yaml")
    assert sweep.shape == (3, 2)
    assert np.all(np.array(sweep.spec.parameters["differential.friction_faces"]) % 2 == 0)


@pytest.mark.parametrize(("file", "key", "value"), [
    ("rwd_touring_car.yaml", "  mass:", "1.0e30"),
    ("rwd_touring_car.yaml", "  cg_height:", ".nan"),
    ("diffs/plate.yaml", "ramp_angle_coast_deg:", "-5"),
    ("diffs/plate.yaml", "friction_faces:", "true"),
])
def test_bad_base_car_is_reported_in_its_own_file(tmp_path, file, key, value):
    """A bad value in the sweep's base car (or a file it embeds) names that file, its line and
    the key, as ``lsd-ocp check`` on the car does, not only the sweep file's ``base:``."""
    import shutil

    root = Path(__file__).resolve().parents[1] / "configs"
    shutil.copytree(root, tmp_path / "configs")
    target = tmp_path / "configs" / file
    lines = target.read_text().splitlines()
    n = next(i for i, s in enumerate(lines) if s.startswith(key))
    lines[n] = f"{key} {value}"
    target.write_text("\n".join(lines) + "\n")
    with pytest.raises(ConfigError) as err:
        load_sweep(tmp_path / "configs" / "sweeps" / "small_example.yaml")
    (msg,) = err.value.messages
    assert f"{Path(file).name}:{n + 1}: " in msg and key.strip(" :") in msg, msg
