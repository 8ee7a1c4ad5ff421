"""Generated bad tracks and fit sources (issue 15 items 5, 10, 11).

Tracks: copies of the shipped track files (``tracks/*.yaml``, their source files and CSVs) are
mutated -- CSV scaled to mm or km, NaN/inf/1e300 cells, shuffled or duplicated rows, an open
gap under ``closed: true``, bad widths, too few rows, wrong column counts, non-text bytes,
an empty ``qss.speeds`` -- and run through ``check`` and ``lap`` in-process.  Every case must
exit 2 with exactly one ``error:`` line naming the YAML file and the key, no traceback and no
file written, and ``lap`` must reject it with the same line as ``check`` (``check`` builds the
geometry with the function ``lap`` uses).

Fit sources: a synthetic ``gg`` result (the layout of ``lsd_ocp/jobs/gg.py``) and a ``lap``
result (``lsd_ocp/jobs/lap_transient.py``) are written with h5py and damaged -- a dataset
removed or of the wrong shape or type, ``config_yaml`` corrupt or missing, no locking torque.
"""

from __future__ import annotations

import math
import re
import shutil
import typing
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from conftest import ROOT, one_error, tree_hashes

from lsd_ocp import results
from lsd_ocp.cli import main
from lsd_ocp.config.differential import PlateConfig
from lsd_ocp.config.plate_params import PlateParams
from lsd_ocp.fit.plate_fit import fit_plate, predict
from lsd_ocp.track import LENGTH_RANGE, MAX_COORDINATE

TRACKS = ROOT / "tracks"
CSV_TRACKS = ("brands_hatch", "norisring", "spielberg")
HEADER = "# x_m,y_m,w_tr_right_m,w_tr_left_m"


# ---------------------------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------------------------
def _invoke(*args) -> typing.Any:
    return CliRunner().invoke(main, [str(a) for a in args])


def _copy_track(name: str, d: Path) -> dict[str, Path]:
    """tracks/<name>.yaml with its source file and data under ``d`` (vehicle: the repo's)."""
    (d / "sources").mkdir(parents=True)
    (d / "data").mkdir()
    top = yaml.safe_load((TRACKS / f"{name}.yaml").read_text())
    top["vehicle"] = str((TRACKS / top["vehicle"]).resolve())
    (d / f"{name}.yaml").write_text(yaml.safe_dump(top, sort_keys=False))
    src_text = (TRACKS / "sources" / f"{name}.yaml").read_text()
    (d / "sources" / f"{name}.yaml").write_text(src_text)
    out = {"track": d / f"{name}.yaml", "source": d / "sources" / f"{name}.yaml"}
    src = yaml.safe_load(src_text)
    if "file" in src:
        data = (TRACKS / "sources" / src["file"]).resolve()
        target = (d / "sources" / src["file"]).resolve()
        shutil.copy(data, target)
        out["data"] = target
    return out


def _rows(path: Path) -> list[list[str]]:
    return [ln.split(",") for ln in path.read_text().splitlines()[1:] if ln.strip()]


def _write_rows(path: Path, rows: list[list[str]], header: str = HEADER) -> None:
    path.write_text(header + "\n" + "\n".join(",".join(r) for r in rows) + "\n")


def _scaled(rows, f, cols=(0, 1, 2, 3)):
    return [[f"{float(v) * f:.6f}" if i in cols else v for i, v in enumerate(r)] for r in rows]


def _cell(rows, row, col, value):
    out = [list(r) for r in rows]
    out[row][col] = value
    return out


# (id, mutation of the rows or None, raw bytes instead, what the message must contain)
_CSV_CASES = [
    ("mm", lambda r: _scaled(r, 1000.0), None, "unit looks wrong"),
    ("mm_xy", lambda r: _scaled(r, 1000.0, (0, 1)), None, "unit looks wrong"),
    ("km", lambda r: _scaled(r, 1e-3, (0, 1)), None, "unit looks wrong"),
    ("nan_x", lambda r: _cell(r, 7, 0, "nan"), None, "NaN or infinite"),
    ("nan_w", lambda r: _cell(r, 9, 3, "NaN"), None, "NaN or infinite"),
    ("inf_y", lambda r: _cell(r, 11, 1, "inf"), None, "NaN or infinite"),
    ("minus_inf_w", lambda r: _cell(r, 13, 2, "-inf"), None, "NaN or infinite"),
    ("huge_x", lambda r: _cell(r, 15, 0, "1e300"), None, "from the origin"),
    ("huge_y", lambda r: _cell(r, 17, 1, "-1e300"), None, "from the origin"),
    ("far_point", lambda r: _cell(r, 19, 0, "2e5"), None, "from the origin"),
    ("huge_width", lambda r: _cell(r, 21, 2, "1e300"), None, "at most"),
    ("wide_mm", lambda r: _scaled(r, 1000.0, (2, 3)), None, "unit looks wrong"),
    ("negative_width", lambda r: _cell(r, 23, 3, "-2.5"), None, "widths must be > 0"),
    ("zero_width", lambda r: _cell(r, 25, 2, "0"), None, "widths must be > 0"),
    ("shuffled", lambda r: [r[i] for i in np.random.default_rng(1).permutation(len(r))], None,
     "rows out of order"),
    ("duplicate_row", lambda r: [*r[:30], r[30], *r[30:]], None, "coincide"),
    ("row_moved", lambda r: [*r[:30], r[len(r) // 2], *r[30:]], None,
     "rows out of order|crosses itself"),
    ("open_gap", lambda r: r[: int(0.85 * len(r))], None, "closed: true"),
    ("half_lap", lambda r: r[: len(r) // 2], None, "closed: true"),
    ("too_few", lambda r: r[:5], None, "too few centreline points"),
    ("three_columns", lambda r: [*r[:4], r[4][:3], *r[5:]], None, "expected 4"),
    ("five_columns", lambda r: [*r[:4], [*r[4], "1.0"], *r[5:]], None, "expected 4"),
    ("not_a_number", lambda r: _cell(r, 6, 1, "abc"), None, "not a number"),
    ("no_header", None, "1.0,2.0,3.0,4.0\n", "expected the header"),
    ("empty", None, "", "expected the header"),
    ("binary", None, b"\x89PNG\r\n\x1a\n\x00\xff\xfe" * 20, "UTF-8"),
]


@pytest.mark.parametrize("name", CSV_TRACKS)
@pytest.mark.parametrize(("case", "mutate", "raw", "expected"), _CSV_CASES,
                         ids=[c[0] for c in _CSV_CASES])
def test_bad_csv_tracks_rejected_by_check_and_lap_alike(tmp_path, name, case, mutate, raw,
                                                        expected):
    paths = _copy_track(name, tmp_path / "t")
    csv = paths["data"]
    if raw is not None:
        csv.write_bytes(raw if isinstance(raw, bytes) else raw.encode())
    else:
        _write_rows(csv, mutate(_rows(csv)))
    before = tree_hashes(tmp_path)
    key = "source.closed" if expected == "closed: true" else "source.file"
    line = one_error(_invoke("check", paths["track"]), f"sources/{name}.yaml", key, expected,
                      csv.name)
    out = tmp_path / "out"
    if name == CSV_TRACKS[0]:  # lap on one circuit per case (the YAML parse is the cost)
        lap = _invoke("lap", paths["track"], "-o", out / "lap.h5")
        assert one_error(lap) == line  # the same function builds the geometry
    assert tree_hashes(tmp_path) == before  # nothing written, the inputs unchanged
    assert not out.exists()


def _set_key(path: Path, dotted: str, value) -> None:
    data = yaml.safe_load(path.read_text())
    *head, last = dotted.split(".")
    node = data
    for k in head:
        node = node.setdefault(k, {})
    node[last] = value
    path.write_text(yaml.safe_dump(data, sort_keys=False))


_SHIPPED = sorted(p.stem for p in TRACKS.glob("*.yaml"))

@pytest.mark.parametrize("name", _SHIPPED)
def test_empty_qss_speeds_is_an_error(tmp_path, name):
    paths = _copy_track(name, tmp_path / "t")
    _set_key(paths["track"], "qss.speeds", [])
    before = tree_hashes(tmp_path)
    line = one_error(_invoke("check", paths["track"]), f"{name}.yaml", "qss.speeds", "empty")
    assert "sources/" not in line  # the key lives in the track file itself
    assert one_error(_invoke("lap", paths["track"], "-o", tmp_path / "o" / "x.h5")) == line
    assert tree_hashes(tmp_path) == before


@pytest.mark.parametrize("name", _SHIPPED)
def test_shipped_tracks_pass_check_with_their_geometry(name):
    res = _invoke("check", TRACKS / f"{name}.yaml")
    assert res.exit_code == 0, res.output
    m = re.search(r"derived\.track_length\s+([0-9.e+]+)\s+m", res.stdout)
    assert m is not None
    lo, hi = LENGTH_RANGE
    assert 100.0 < float(m.group(1)) < hi and lo < float(m.group(1))


def _segment_case(tmp_path, name, key, value):
    paths = _copy_track(name, tmp_path / "t")
    _set_key(paths["source"], key, value)
    return paths


@pytest.mark.parametrize(("name", "key", "value", "named", "expected"), [
    ("bend_90", "closed", True, "source.segments", "do not close the loop"),
    ("lane_change", "closed", True, "source.segments", "do not close the loop"),
    ("logged_example", "closed", True, "source.closed", "does not close"),
    ("bend_90", "step", 99.0, "source.step", "longer than a third of the line"),
])
def test_yaml_source_geometry_errors_name_the_source_file_and_key(tmp_path, name, key, value,
                                                                  named, expected):
    paths = _segment_case(tmp_path, name, key, value)
    before = tree_hashes(tmp_path)
    line = one_error(_invoke("check", paths["track"]), f"sources/{name}.yaml", named, expected)
    assert one_error(_invoke("lap", paths["track"], "-o", tmp_path / "o" / "x.h5")) == line
    assert tree_hashes(tmp_path) == before


@pytest.mark.parametrize(("case", "expected"), [
    ("distance_km", "unit looks wrong"),
    ("nan", "NaN or infinite"),
    ("binary", "UTF-8"),
    ("too_few", "too few samples"),
])
def test_bad_logged_tracks(tmp_path, case, expected):
    paths = _copy_track("logged_example", tmp_path / "t")
    log = paths["data"]
    lines = log.read_text().splitlines()
    comments = [ln for ln in lines if ln.startswith("#")]
    header, *rows = [ln for ln in lines if ln.strip() and not ln.startswith("#")]
    cols = header.split(",")
    if case == "distance_km":
        k = cols.index("distance_m") if "distance_m" in cols else cols.index("time_s")
        rows = [",".join(f"{float(v) * (1e4 if i == k else 1):.6g}"
                         for i, v in enumerate(r.split(","))) for r in rows]
    elif case == "nan":
        r = rows[20].split(",")
        r[cols.index("ay_m_s2")] = "nan"
        rows[20] = ",".join(r)
    elif case == "too_few":
        rows = rows[:4]
    if case == "binary":
        log.write_bytes(b"\xff\xfe\x00\x81" * 50)
    else:
        log.write_text("\n".join([*comments, header, *rows]) + "\n")
    before = tree_hashes(tmp_path)
    line = one_error(_invoke("check", paths["track"]), "sources/logged_example.yaml",
                      "source.file", expected, log.name)
    assert one_error(_invoke("lap", paths["track"], "-o", tmp_path / "o" / "x.h5")) == line
    assert tree_hashes(tmp_path) == before


def test_mm_csv_is_caught_before_any_solve_and_limits_are_plausible():
    # a racetrack-database circuit in mm: coordinates of ~1e6 "m" are beyond the 100 km limit
    x = np.array([float(r[0]) for r in _rows(TRACKS / "data" / "BrandsHatch.csv")])
    assert np.abs(x).max() < MAX_COORDINATE < 1000.0 * np.abs(x).max()


# ---------------------------------------------------------------------------------------------
# Fit sources
# ---------------------------------------------------------------------------------------------
TRUTH = {"ramp_angle_drive": math.radians(40.0), "ramp_angle_coast": math.radians(55.0),
         "friction_faces": 12, "preload_torque": 40.0, "negative_preload_drive": 150.0,
         "negative_preload_coast": -100.0}


def _car() -> dict:
    """The shipped car, resolved as a result file stores it, with the active differential."""
    from lsd_ocp.config.loader import load_data

    car, _ = load_data(ROOT / "configs" / "rwd_touring_car.yaml")
    return {**car, "differential": {"type": "active"}}


def _gg_source(path: Path, bias_scale: float = 1.0) -> Path:
    """A fittable synthetic gg result (2 speeds x 40 points)."""
    rng = np.random.default_rng(3)
    n = 40
    speeds = np.array([20.0, 60.0])
    T = np.stack([np.r_[np.linspace(-1500, -20, n // 2), np.linspace(20, 2500, n // 2)]] * 2)
    dw = rng.uniform(0.5, 5.0, T.shape)
    omega = np.zeros((*T.shape, 4))
    omega[..., 2] = 100.0 + dw
    omega[..., 3] = 100.0
    truth = PlateParams(**TRUTH)
    bias = -bias_scale * predict(truth, T.ravel(), dw.ravel()).reshape(T.shape)
    V = results.Var
    rf = results.ResultFile(
        kind="gg",
        groups={"/": {"speeds": V(speeds, "m/s", ("speeds",))},
                "envelope": {"converged": V(np.ones(T.shape, bool), "1", ("speeds", "point")),
                             "area": V(np.array([400.0, 300.0]), "m^2/s^4", ("speeds",))},
                "points": {"T_in": V(T, "N m", ("speeds", "point")),
                           "T_bias": V(bias, "N m", ("speeds", "point")),
                           "omega": V(omega, "rad/s", ("speeds", "point", "wheel"))}},
        attrs={"config_yaml": yaml.safe_dump(_car()), "name": "synthetic",
               "differential": "active"},
    )
    return results.write(path, rf)


def _lap_source(path: Path) -> Path:
    """A synthetic transient-lap result (kind lap, group lap with the bias history)."""
    n = 60
    rng = np.random.default_rng(4)
    gamma = np.r_[np.linspace(-0.9, -0.05, n // 2), np.linspace(0.05, 0.9, n // 2)]
    dw = rng.uniform(0.5, 4.0, n)
    V = results.Var
    track = yaml.safe_load((TRACKS / "bend_90.yaml").read_text())
    track["vehicle"] = _car()
    rf = results.ResultFile(
        kind="lap",
        groups={"lap": {"gamma_t": V(gamma, "1", ("s",)),
                        "T_bias": V(800.0 * gamma + 30.0, "Nm", ("s",)),
                        "dw": V(dw, "rad/s", ("s",)),
                        "speed": V(np.full(n, 25.0), "m/s", ("s",))}},
        group_attrs={"lap": {"converged": True, "closed": True, "lap_time": 10.0}},
        attrs={"config_yaml": yaml.safe_dump(track), "name": "synthetic_lap"},
    )
    return results.write(path, rf)


def _delete(name):
    def f(h5):
        del h5[name]
    return f


def _replace(name, data):
    def f(h5):
        del h5[name]
        h5[name] = data
    return f


def _attr(name, value):
    def f(h5):
        if value is None:
            del h5.attrs[name]
        else:
            h5.attrs[name] = value
    return f


_BAD_CONFIG = "{{{: [unbalanced"
# (id, source kind, damage, what the message must name)
_FIT_CASES = [
    ("no_T_in", "gg", _delete("points/T_in"), "T_in"),
    ("no_T_bias", "gg", _delete("points/T_bias"), "T_bias"),
    ("no_omega", "gg", _delete("points/omega"), "omega"),
    ("no_converged", "gg", _delete("envelope/converged"), "converged"),
    ("no_speeds", "gg", _delete("speeds"), "speeds"),
    ("T_in_1d", "gg", _replace("points/T_in", np.zeros(80)), "points/T_in"),
    ("T_in_transposed", "gg", _replace("points/T_in", np.zeros((40, 2))), "points/T_in"),
    ("T_bias_short", "gg", _replace("points/T_bias", np.zeros((2, 39))), "points/T_bias"),
    ("omega_3_wheels", "gg", _replace("points/omega", np.zeros((2, 40, 3))), "points/omega"),
    ("converged_wrong", "gg", _replace("envelope/converged", np.ones(5, bool)),
     "envelope/converged"),
    ("speeds_2d", "gg", _replace("speeds", np.zeros((2, 2))), "speeds"),
    ("T_bias_text", "gg", _replace("points/T_bias", np.array([["a"] * 40] * 2, dtype="S1")),
     "points/T_bias"),
    ("config_corrupt", "gg", _attr("config_yaml", _BAD_CONFIG), "config_yaml"),
    ("config_missing", "gg", _attr("config_yaml", None), "config_yaml"),
    ("config_empty", "gg", _attr("config_yaml", " "), "config_yaml"),
    ("config_list", "gg", _attr("config_yaml", "- a\n- b\n"), "config_yaml"),
    ("config_no_drivetrain", "gg", _attr("config_yaml", "vehicle: {mass: 1200}\n"),
     "drivetrain"),
    ("config_layout_awd", "gg", _attr("config_yaml", "drivetrain: {layout: awd}\n"),
     "drivetrain.layout"),
    ("no_locking_torque", "gg", _replace("points/T_bias", np.zeros((2, 40))),
     "no locking torque"),
    ("kind_diff_map", "gg", _attr("kind", "diff-map"), "cannot be fitted"),
    ("lap_no_gamma", "lap", _delete("lap/gamma_t"), "gamma_t"),
    ("lap_dw_short", "lap", _replace("lap/dw", np.zeros(59)), "lap/dw"),
    ("lap_speed_2d", "lap", _replace("lap/speed", np.zeros((60, 2))), "lap/speed"),
    ("lap_config_corrupt", "lap", _attr("config_yaml", _BAD_CONFIG), "config_yaml"),
    ("lap_config_missing", "lap", _attr("config_yaml", None), "config_yaml"),
    ("lap_no_vehicle", "lap", _attr("config_yaml", "name: x\n"), "vehicle"),
]


@pytest.mark.parametrize(("case", "kind", "damage", "named"), _FIT_CASES,
                         ids=[c[0] for c in _FIT_CASES])
def test_fit_passive_on_an_unfittable_source(tmp_path, case, kind, damage, named):
    src = (_gg_source if kind == "gg" else _lap_source)(tmp_path / f"{case}.h5")
    with h5py.File(src, "r+") as h5:
        damage(h5)
    before = tree_hashes(tmp_path)
    out = tmp_path / "out"
    one_error(_invoke("fit-passive", src, "-o", out / "fit.yaml"), src.name, named)
    assert tree_hashes(tmp_path) == before and not out.exists()


@pytest.mark.parametrize(("case", "content"), [
    ("text", b"not an hdf5 file\n"), ("empty", b""), ("png", b"\x89PNG\r\n\x1a\n" * 8),
])
def test_fit_passive_on_a_file_that_is_not_hdf5(tmp_path, case, content):
    src = tmp_path / f"{case}.h5"
    src.write_bytes(content)
    one_error(_invoke("fit-passive", src, "-o", tmp_path / "o" / "fit.yaml"), src.name,
               "not an lsd-ocp result file")
    assert not (tmp_path / "o").exists()


def test_the_undamaged_sources_fit(tmp_path):
    # the cases above fail because of their damage: the same sources, intact, are fitted
    for maker in (_gg_source, _lap_source):
        src = maker(tmp_path / f"{maker.__name__}.h5")
        res = _invoke("fit-passive", src, "-o", tmp_path / f"{maker.__name__}_fit.yaml")
        assert res.exit_code == 0, res.output
        PlateConfig.model_validate(yaml.safe_load(
            (tmp_path / f"{maker.__name__}_fit.yaml").read_text()))


def test_open_differential_gg_result_has_no_locking_torque(tmp_path):
    """A real gg run of the open differential (one speed, 13 points): one line, exit 2."""
    from lsd_ocp.jobs import gg as gg_job

    car = yaml.safe_load((ROOT / "configs" / "rwd_touring_car.yaml").read_text())
    car["tyre"] = str(ROOT / "configs" / "tyres" / "racing_slick.yaml")
    car["differential"] = {"type": "open"}
    car["gg"] = {"points": 13}
    cfg = tmp_path / "car.yaml"
    cfg.write_text(yaml.safe_dump(car))
    job = gg_job.run([cfg], speeds=[30.0], output=tmp_path / "open.h5")
    assert job.n_failed == 0
    before = tree_hashes(tmp_path)
    one_error(_invoke("fit-passive", job.files[0], "-o", tmp_path / "o" / "fit.yaml"),
               "open.h5", "no locking torque", "'open'")
    assert tree_hashes(tmp_path) == before


def test_fit_keeps_the_ramp_gradient_above_the_preload_gradient():
    """A cloud locking less than nabla_pp |T_in| (slope 0.02, nabla_pp = 0.12): the ramp
    angles stop where the plate schema's nabla_r > nabla_pp (Eq 3.5) still holds, so the fitted
    plate loads (with the fixed 20-80 deg bounds alone the fit ends at 80 deg with nabla_r =
    0.036, which the schema rejects)."""
    rng = np.random.default_rng(7)
    T_in = np.r_[np.linspace(-1500, -50, 40), np.linspace(50, 2500, 40)]
    dw = rng.uniform(0.5, 5.0, T_in.size)
    base = PlateParams(math.radians(45.0), math.radians(45.0), 12, preload_gradient=0.12)
    fit = fit_plate(T_in, 0.02 * np.abs(T_in) + 5.0, dw, base=base)
    p = fit.params
    g_drive, g_coast = (float(g) for g in p.gradients())
    assert min(g_drive, g_coast) > p.preload_gradient
    # the data ask for less: the angles end on the schema-derived bound, not inside
    assert max(g_drive, g_coast) < 1.05 * p.preload_gradient
    deg = math.degrees
    PlateConfig.model_validate({
        "type": "plate", "ramp_angle_drive_deg": round(deg(p.ramp_angle_drive), 2),
        "ramp_angle_coast_deg": round(deg(p.ramp_angle_coast), 2),
        "friction_faces": int(p.friction_faces), "preload_gradient": 0.12})


# ---------------------------------------------------------------------------------------------
# Item 11: lap --diff optimal, the QSS map's speed range, sweep --help
# ---------------------------------------------------------------------------------------------
def test_diff_optimal_implies_the_transient_method(monkeypatch, tmp_path):
    import lsd_ocp.jobs.lap as lap_job
    import lsd_ocp.jobs.lap_transient as lt

    calls = []

    class _Done(Exception):
        pass

    def fake_transient(track, **kw):
        calls.append((track, kw))
        raise _Done

    def no_qss(*a, **k):
        raise AssertionError("the QSS lap must not run with --diff optimal")

    monkeypatch.setattr(lt, "run_transient", fake_transient)
    monkeypatch.setattr(lap_job, "run_qss", no_qss)
    track = TRACKS / "bend_90.yaml"  # method: qss in the file
    res = _invoke("lap", track, "--diff", "optimal", "-o", tmp_path / "x.h5")
    assert isinstance(res.exception, _Done), res.output
    assert len(calls) == 1 and calls[0][1]["diff"] == "optimal"


def test_diff_optimal_with_method_qss_is_one_line(tmp_path):
    res = _invoke("lap", TRACKS / "bend_90.yaml", "--method", "qss", "--diff", "optimal",
                  "-o", tmp_path / "x.h5")
    one_error(res, "--diff optimal", "--method transient")
    assert not list(tmp_path.iterdir())


def test_qss_lap_warns_once_when_it_leaves_the_map_speed_range(tmp_path):
    paths = _copy_track("bend_90", tmp_path / "t")
    _set_key(paths["track"], "qss", {"speeds": [25.0, 30.0], "points": 9})
    out = tmp_path / "o" / "lap.h5"
    res = _invoke("lap", paths["track"], "-o", out)
    assert res.exit_code == 0, res.output
    warn = [ln for ln in res.stderr.splitlines() if ln.startswith("warning:")]
    assert len(warn) == 1, res.stderr
    U = results.read(out).groups["lap"]["U"].data
    below, above = int(np.sum(U < 25.0 - 1e-9)), int(np.sum(U > 30.0 + 1e-9))
    assert below > 0  # the 30 m bend's apex is far below 25 m/s
    assert f"{below + above} of {U.size} points" in warn[0]
    assert f"{below} below 25 m/s" in warn[0]
    assert "25-30 m/s" in warn[0]


def test_sweep_help_names_every_metric():
    from pydantic import TypeAdapter

    from lsd_ocp.config.sweep import Metric

    schema = TypeAdapter(Metric).json_schema()
    names = set(schema["discriminator"]["mapping"])
    assert len(names) >= 3
    res = _invoke("sweep", "--help")
    assert res.exit_code == 0
    section = res.output.split("Metrics (metric.type):", 1)[1]
    listed = {ln.split()[0] for ln in section.splitlines() if ln.startswith("  ") and
              not ln.startswith("   ")}
    assert listed == names
