"""Red-team classes of bad track, manoeuvre, sweep and result inputs (issue 15, second pass).

Each test generates the cases of one failure class that a broader generator found after the
first pass, and runs them in-process through ``lsd_ocp.cli.main``: exit 2, exactly one
``error:`` line naming the file and the key, no traceback, nothing written, inputs unchanged.
Valid variants of the same inputs (a byte-order mark, CRLF line ends, ...) must give the
same geometry as the plain file.

Classes:

* CSV text: a size limit (``track.MAX_CSV_BYTES``; a million rows hung ``check``), NUL bytes,
  and the encodings of a valid file that were refused (UTF-8 BOM) or must stay accepted.
* Track resolution: a grid step that turns the heading by more than ``track.MAX_STEP_TURN``
  in the tightest bend (``source.step: 100`` on Brands Hatch gave a lap), and a smoothing that
  moves the centreline off the road (``source.smoothing: 1000``).
* Default output names: a config ``name`` is free text; the file stem made from it never
  leaves ``results/`` (``../../x``, ``/abs/x`` wrote outside the working directory).
* ``sim`` run length: more than ``api.sim.MAX_SIM_STEPS`` driver steps is refused
  before any work (``sim.duration: 1e5`` at ``sim.step: 1e-5`` would run for days), and so are
  ``sim.check_times`` after the end of the run (accepted silently).
* Sweeps: more than ``config.sweep.MAX_POINTS`` points is refused before any point is built
  (four 200-value grids materialised 1.6e9 points); a parameter whose values fail is one
  line, not one per value; ``output: car.yaml`` names the sweep file's ``output`` key.
"""

from __future__ import annotations

import math
import os
import typing
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from conftest import ROOT, one_error, tree_hashes

from lsd_ocp import track as track_mod
from lsd_ocp.api.sim import MAX_SIM_STEPS
from lsd_ocp.cli import main
from lsd_ocp.config import sweep as sweep_spec
from lsd_ocp.jobs import common

CAR = ROOT / "configs" / "rwd_touring_car.yaml"
CSV = ROOT / "tracks" / "data" / "BrandsHatch.csv"
SKID_PAN = ROOT / "tracks" / "manoeuvres" / "skid_pan.yaml"
HEADER = "# x_m,y_m,w_tr_right_m,w_tr_left_m"


# ---------------------------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------------------------
def _invoke(*args) -> typing.Any:
    return CliRunner().invoke(main, [str(a) for a in args])


def _rejected(d: Path, args, *needles: str) -> str:
    before = tree_hashes(d)
    line = one_error(_invoke(*args), *needles)
    assert tree_hashes(d) == before
    return line


def _track_file(d: Path, csv_text: str | bytes | None = None, **source) -> Path:
    """``d/t.yaml`` (a QSS lap of the repo's car) on ``d/c.csv`` (Brands Hatch by default)."""
    data = CSV.read_bytes() if csv_text is None else csv_text
    (d / "c.csv").write_bytes(data if isinstance(data, bytes) else data.encode("utf-8"))
    src = {"type": "csv", "file": "c.csv", "closed": True, "step": 5.0, **source}
    top = {
        "name": "t",
        "vehicle": str(CAR),
        "source": src,
        "qss": {"speeds": [15.0, 30.0, 50.0], "points": 9},
    }
    (d / "t.yaml").write_text(yaml.safe_dump(top, sort_keys=False))
    return d / "t.yaml"


def _rows() -> list[str]:
    return [ln for ln in CSV.read_text().splitlines()[1:] if ln.strip()]


# ---------------------------------------------------------------------------------------------
# CSV text
# ---------------------------------------------------------------------------------------------
def _valid_variants() -> dict[str, bytes]:
    rows = _rows()
    plain = HEADER + "\n" + "\n".join(rows) + "\n"
    return {
        "bom": b"\xef\xbb\xbf" + plain.encode(),
        "crlf": plain.replace("\n", "\r\n").encode(),
        "cr": plain.replace("\n", "\r").encode(),
        "bom_crlf": b"\xef\xbb\xbf" + plain.replace("\n", "\r\n").encode(),
        "trailing_blank_lines": (plain + "\n\n  \n").encode(),
        "comment_between_rows": (
            HEADER + "\n" + "\n".join(rows[:50]) + "\n# pit entry\n" + "\n".join(rows[50:]) + "\n"
        ).encode(),
        "header_with_spaces": plain.replace(
            HEADER, "# x_m, y_m, w_tr_right_m, w_tr_left_m"
        ).encode(),
    }


@pytest.mark.parametrize("case", sorted(_valid_variants()))
def test_valid_csv_encodings_give_the_plain_geometry(tmp_path, case):
    ref = track_mod.track_from_csv(CSV, step=5.0)
    p = tmp_path / "c.csv"
    p.write_bytes(_valid_variants()[case])
    got = track_mod.track_from_csv(p, step=5.0)
    assert got.length == pytest.approx(ref.length, rel=1e-12)
    np.testing.assert_allclose(got.kappa, ref.kappa, rtol=0, atol=1e-12)
    np.testing.assert_allclose(got.width_left, ref.width_left, rtol=0, atol=1e-12)


def test_a_bom_csv_passes_check(tmp_path):
    res = _invoke("check", _track_file(tmp_path, _valid_variants()["bom"]))
    assert res.exit_code == 0, res.output


def _bad_text() -> dict[str, tuple[bytes, str]]:
    rows = _rows()
    plain = HEADER + "\n" + "\n".join(rows) + "\n"
    return {
        "nul_in_row": (plain[:400].encode() + b"\x00" + plain[400:].encode(), "NUL"),
        "nul_first": (b"\x00" + plain.encode(), "NUL"),
        "utf16": (("\ufeff" + plain).encode("utf-16-le"), "NUL"),
        "latin1_byte": (plain[:300].encode() + b"\xe9" + plain[300:].encode(), "UTF-8"),
    }


@pytest.mark.parametrize("case", sorted(_bad_text()))
def test_csv_that_is_not_text_is_one_line(tmp_path, case):
    data, what = _bad_text()[case]
    t = _track_file(tmp_path, data)
    line = _rejected(tmp_path, ["check", t], "t.yaml", "source.file", "c.csv", what)
    assert _rejected(tmp_path, ["lap", t, "-o", tmp_path / "o.h5"]) == line


@pytest.mark.parametrize("rows", [10**5, 3 * 10**5])
def test_oversized_csv_is_refused_before_parsing(tmp_path, monkeypatch, rows):
    """A CSV over MAX_CSV_BYTES is refused by its size: the limit is stated, nothing parsed
    (the limit is lowered here so the generated file stays small)."""
    limit = 40 * rows // 10
    monkeypatch.setattr(track_mod, "MAX_CSV_BYTES", limit)
    t = np.linspace(0.0, 2.0 * np.pi, rows, endpoint=False)
    text = (
        HEADER
        + "\n"
        + "\n".join(f"{500 * math.cos(a):.4f},{500 * math.sin(a):.4f},5,5" for a in t)
        + "\n"
    )
    assert len(text) > limit
    tr = _track_file(tmp_path, text)
    _rejected(
        tmp_path, ["check", tr], "t.yaml", "source.file", "c.csv", f"at most {limit / 1e6:g} MB"
    )


def test_the_csv_size_limit_admits_the_longest_circuit():
    """The limit holds a 100 km centreline (LENGTH_RANGE) at 1 m spacing, 40 bytes a row."""
    assert track_mod.MAX_CSV_BYTES >= 40 * track_mod.LENGTH_RANGE[1] / 1.0 * 2


# ---------------------------------------------------------------------------------------------
# track resolution: step and smoothing
# ---------------------------------------------------------------------------------------------
def test_step_limit_follows_the_tightest_bend(tmp_path):
    """The largest step accepted is MAX_STEP_TURN / kappa_max of the smoothed centreline:
    just above it is one line naming source.step, just below it builds."""
    fine = track_mod.track_from_csv(CSV, step=0.25)
    kmax = float(np.max(np.abs(fine.kappa)))
    limit = track_mod.MAX_STEP_TURN / kmax
    ok = track_mod.track_from_csv(CSV, step=0.9 * limit)
    assert ok.length == pytest.approx(fine.length, rel=1e-3)
    for f in (1.3, 2.0, 4.0):
        d = tmp_path / f"s{f}"
        d.mkdir()
        t = _track_file(d, step=round(f * limit, 3))
        line = _rejected(d, ["check", t], "t.yaml", "source.step", "tightest bend")
        assert _rejected(d, ["lap", t, "-o", d / "o.h5"]) == line


@pytest.mark.parametrize("smoothing", [400.0, 1000.0])
def test_smoothing_that_leaves_the_road_is_one_line(tmp_path, smoothing):
    t = _track_file(tmp_path, smoothing=smoothing)
    line = _rejected(tmp_path, ["check", t], "t.yaml", "source.smoothing", "leaves the road")
    assert _rejected(tmp_path, ["lap", t, "-o", tmp_path / "o.h5"]) == line


def test_default_smoothing_stays_within_the_half_width():
    """The accepted line: every point of the file lies within its half-width of it."""
    x, y, wr, wl = track_mod.read_tumftm_csv(CSV)
    tr = track_mod.track_from_csv(CSV, step=1.0)
    d = np.min(np.hypot(x[:, None] - tr.x[None, :], y[:, None] - tr.y[None, :]), axis=1)
    assert np.all(d <= 0.5 * (wr + wl))


# ---------------------------------------------------------------------------------------------
# default output names
# ---------------------------------------------------------------------------------------------
_NAMES = [
    "../../escape",
    "/abs/x",
    "a\nb",
    "x" * 300,
    "",
    ".",
    "..",
    "a/b/c",
    "tab\tx",
    "C:\\win\\x",
    "ünïcode",
    " spaced name ",
    ".hidden",
    "-dash",
]


@pytest.mark.parametrize("name", _NAMES)
def test_default_output_stays_in_results(name):
    longest = "_transient_optimal_traces.png"
    p = common.default_output(name, longest, "track")
    assert p.parent == Path("results")
    assert "/" not in p.name and "\n" not in p.name and not p.name.startswith(".")
    assert len(p.name.encode()) <= 255
    assert p.name.endswith(longest) and len(p.name) > len(longest)


def test_a_track_name_with_a_path_writes_under_results(tmp_path, monkeypatch):
    d = tmp_path / "w"
    d.mkdir()
    t = _track_file(d)
    data = yaml.safe_load(t.read_text())
    data["name"] = "../../escape"
    data["source"]["step"] = 10.0
    data["qss"] = {"speeds": [20.0, 40.0], "points": 9}
    t.write_text(yaml.safe_dump(data))
    monkeypatch.chdir(d)
    res = _invoke("lap", t)
    assert res.exit_code == 0, res.output
    written = sorted(p for p in tmp_path.rglob("*") if p.is_file())
    assert {p.parent for p in written} - {d} == {d / "results"}
    assert not list(tmp_path.parent.glob("escape*"))


# ---------------------------------------------------------------------------------------------
# sim run length
# ---------------------------------------------------------------------------------------------
def _manoeuvre(d: Path, **changes) -> Path:
    m = yaml.safe_load(SKID_PAN.read_text())
    m["vehicle"] = str(CAR)
    m["path"] = str(ROOT / "tracks" / "sources" / "skid_pan.yaml")
    for k, v in changes.items():
        sec, _, key = k.partition("__")
        if key:
            m.setdefault(sec, {})[key] = v
        elif v is None:
            m.pop(sec, None)
        else:
            m[sec] = v
    p = d / "m.yaml"
    p.write_text(yaml.safe_dump(m, sort_keys=False))
    return p


@pytest.mark.parametrize(
    ("duration", "step"),
    [
        (1.0e5, 1.0e-5),
        (1.0e5, 0.01),
        (3600.0, 0.01),
        (700.0, 0.01),
        (1.0, 1.0e-5),
    ],
)
def test_sim_longer_than_the_step_limit_is_refused_before_work(tmp_path, duration, step):
    assert duration / step > MAX_SIM_STEPS
    p = _manoeuvre(
        tmp_path,
        sim__duration=duration,
        sim__step=step,
        sim__check_times=[],
        sim__linearise_every=max(step, 1e-3),
    )
    line = _rejected(
        tmp_path,
        ["sim", p, "-o", tmp_path / "o.h5"],
        "m.yaml",
        "sim.duration",
        f"at most {MAX_SIM_STEPS:,}",
    )
    assert _rejected(tmp_path, ["check", p]) == line  # check refuses what sim refuses


def test_sim_profile_end_sets_the_run_length(tmp_path):
    """Without sim.duration the run lasts to the end of speed.time: that key is named."""
    end = 1.0e5
    p = _manoeuvre(
        tmp_path,
        sim__duration=None,
        sim__check_times=[],
        speed={"kind": "time", "time": [0.0, end], "speed": [20.0, 20.0]},
    )
    m = yaml.safe_load(p.read_text())
    m["sim"].pop("duration")
    p.write_text(yaml.safe_dump(m))
    _rejected(
        tmp_path,
        ["sim", p, "-o", tmp_path / "o.h5"],
        "m.yaml",
        "speed.time",
        f"at most {MAX_SIM_STEPS:,}",
    )


@pytest.mark.parametrize("late", [21.5, 100.0, 1.0e4])
def test_sim_check_time_after_the_end_is_one_line(tmp_path, late):
    p = _manoeuvre(tmp_path, sim__check_times=[1.0, late])
    _rejected(
        tmp_path, ["sim", p, "-o", tmp_path / "o.h5"], "m.yaml", "sim.check_times", f"{late:g} s"
    )


def test_shipped_manoeuvres_are_inside_the_step_limit():
    for f in (ROOT / "tracks" / "manoeuvres").glob("*.yaml"):
        m = yaml.safe_load(f.read_text())
        sim = m.get("sim", {})
        if "duration" in sim:
            assert sim["duration"] / sim["step"] <= MAX_SIM_STEPS / 10, f


# ---------------------------------------------------------------------------------------------
# sweeps
# ---------------------------------------------------------------------------------------------
def _sweep(d: Path, parameters: dict, **extra) -> Path:
    s = {
        "name": "s",
        "base": str(CAR),
        "parameters": parameters,
        "metric": {"type": "gg_area", "speeds": [20.0], "points": 9},
        **extra,
    }
    p = d / "s.yaml"
    p.write_text(yaml.safe_dump(s, sort_keys=False))
    return p


_KEYS = [
    "differential.ramp_angle_drive_deg",
    "differential.ramp_angle_coast_deg",
    "differential.positive_preload",
    "differential.ramp_friction",
]
_RANGES = {
    _KEYS[0]: (30.0, 60.0),
    _KEYS[1]: (30.0, 60.0),
    _KEYS[2]: (10.0, 100.0),
    _KEYS[3]: (0.05, 0.2),
}


def _grid(key: str, n: int) -> dict:
    a, b = _RANGES[key]
    return {"start": a, "stop": b, "step": (b - a) / (n - 1)}


@pytest.mark.parametrize(
    "counts", [(200, 200, 200, 200), (400, 400), (1000, 101), (50, 50, 50), (10_000, 11)]
)
def test_sweep_over_the_point_limit_is_refused_before_work(tmp_path, counts):
    assert math.prod(counts) > sweep_spec.MAX_POINTS
    p = _sweep(tmp_path, {k: _grid(k, n) for k, n in zip(_KEYS, counts, strict=False)})
    _rejected(
        tmp_path,
        ["sweep", p, "-o", tmp_path / "o.h5"],
        "s.yaml",
        "parameters",
        f"at most {sweep_spec.MAX_POINTS:,}",
    )


@pytest.mark.parametrize(
    ("values", "first"),
    [
        (["a", "b", "c"], "'a'"),
        ([95.0, 120.0, 30.0], "95"),
        ([[1], [2]], "list"),
    ],
)
def test_sweep_parameter_with_bad_values_is_one_line(tmp_path, values, first):
    p = _sweep(tmp_path, {_KEYS[0]: values})
    line = _rejected(tmp_path, ["sweep", p, "-o", tmp_path / "o.h5"], "s.yaml", _KEYS[0], first)
    bad = sum(1 for v in values if not (isinstance(v, float) and 0 < v < 90))
    assert (f"and {bad - 1} more" in line) == (bad > 1)


def test_sweep_unknown_key_is_one_line(tmp_path):
    p = _sweep(tmp_path, {"nosuch.thing": [1, 2, 3, 4]})
    _rejected(tmp_path, ["sweep", p, "-o", tmp_path / "o.h5"], "s.yaml", "nosuch")


@pytest.mark.parametrize("out", ["car.yaml", "s.yaml", "x.yml", "x.png", "x"])
def test_sweep_output_key_that_is_not_h5_names_the_sweep_file(tmp_path, out):
    (tmp_path / "car.yaml").write_text(CAR.read_text())
    p = _sweep(tmp_path, {_KEYS[0]: [30.0]}, output=out)
    _rejected(tmp_path, ["sweep", p], "s.yaml", "output", ".h5")


# ---------------------------------------------------------------------------------------------
# result files: every array a fit point uses is finite
# ---------------------------------------------------------------------------------------------
def _gg_result(path: Path, damage: str | None = None, where: slice | None = None) -> Path:
    """A synthetic gg result (2 speeds x 40 points); ``damage`` sets that dataset to inf at
    ``where`` (all points by default)."""
    from lsd_ocp import results
    from lsd_ocp.config.loader import load_data

    car, _ = load_data(CAR)
    n = 40
    speeds = np.array([20.0, 60.0])
    T = np.stack([np.r_[np.linspace(-1500, -20, n // 2), np.linspace(20, 2500, n // 2)]] * 2)
    dw = np.random.default_rng(3).uniform(0.5, 5.0, T.shape)
    omega = np.zeros((*T.shape, 4))
    omega[..., 2] = 100.0 + dw
    omega[..., 3] = 100.0
    data = {"T_in": T, "T_bias": -(0.3 * np.abs(T) + 50.0), "omega": omega, "speeds": speeds}
    if damage is not None:
        arr = data[damage] = np.array(data[damage], float)
        if damage == "speeds":
            arr[where if where is not None else slice(None)] = np.inf
        else:
            arr[:, where if where is not None else slice(None)] = np.inf
    V = results.Var
    rf = results.ResultFile(
        kind="gg",
        groups={
            "/": {"speeds": V(data["speeds"], "m/s", ("speeds",))},
            "envelope": {"converged": V(np.ones(T.shape, bool), "1", ("speeds", "point"))},
            "points": {
                "T_in": V(data["T_in"], "N m", ("speeds", "point")),
                "T_bias": V(data["T_bias"], "N m", ("speeds", "point")),
                "omega": V(data["omega"], "rad/s", ("speeds", "point", "wheel")),
            },
        },
        attrs={
            "config_yaml": yaml.safe_dump({**car, "differential": {"type": "active"}}),
            "name": "synthetic",
            "differential": "active",
        },
    )
    return results.write(path, rf)


@pytest.mark.parametrize("name", ["T_in", "T_bias", "omega", "speeds"])
def test_fit_source_with_no_finite_point_is_one_line(tmp_path, name):
    src = _gg_result(tmp_path / "r.h5", name)
    _rejected(tmp_path, ["fit-passive", src, "-o", tmp_path / "fit.yaml"], "r.h5", "too few points")


@pytest.mark.parametrize("name", ["T_in", "T_bias", "omega"])
def test_fit_source_drops_exactly_its_non_finite_points(tmp_path, name):
    from lsd_ocp.fit.extract import extract_cloud

    good = extract_cloud(_gg_result(tmp_path / "a.h5"))
    bad = extract_cloud(_gg_result(tmp_path / "b.h5", name, slice(3, 7)))
    assert good.n - bad.n == 2 * 4
    assert np.all(np.isfinite(bad.T_in)) and np.all(np.isfinite(bad.dw))
    assert np.all(np.isfinite(bad.T_lock)) and np.all(np.isfinite(bad.speed))


# ---------------------------------------------------------------------------------------------
# output names the file system cannot hold
# ---------------------------------------------------------------------------------------------
def _name_room(d: Path, suffix: str = ".h5") -> int:
    from lsd_ocp import results

    return int(os.pathconf(d, "PC_NAME_MAX")) - results.TMP_NAME_EXTRA - len(suffix)


def test_output_name_limit_is_exact(tmp_path):
    from lsd_ocp import results

    room = _name_room(tmp_path)
    ok = tmp_path / ("x" * (room - 3) + ".h5")
    assert results.check_output(ok) == ok
    for n in (room - 2, room + 10, 300, 1000):
        with pytest.raises(results.InputError, match="bytes"):
            results.check_output(tmp_path / ("x" * n + ".h5"))
    # multi-byte characters count as bytes
    with pytest.raises(results.InputError, match="bytes"):
        results.check_output(tmp_path / ("\u00e9" * (room // 2 + 1) + ".h5"))


@pytest.mark.parametrize("extra", [0, 40, 200])
def test_long_output_names_are_refused_before_work(tmp_path, extra):
    """The derived PNG names (``<stem>_speed.png``) are checked too."""
    t = _track_file(tmp_path)
    stem = "y" * (_name_room(tmp_path) - 3 - len("_speed.png") + len(".h5") + 1 + extra)
    _rejected(tmp_path, ["lap", t, "-o", tmp_path / f"{stem}.h5"], "-o/--output", "bytes")


def test_a_deep_output_path_is_refused_before_work(tmp_path):
    from lsd_ocp import results

    t = _track_file(tmp_path)
    deep = tmp_path.joinpath(*(["d" * 200] * (results.PATH_MAX // 200 + 1))) / "o.h5"
    _rejected(tmp_path, ["lap", t, "-o", deep], "-o/--output", "path is longer")


@pytest.mark.parametrize("kind", ["directory", "fifo", "dangling_symlink", "missing"])
def test_fit_source_that_is_not_a_regular_file_says_what_it_is(tmp_path, kind):
    p = tmp_path / "r.h5"
    if kind == "directory":
        p.mkdir()
        want = "is a directory"
    elif kind == "fifo":
        os.mkfifo(p)
        want = "not a regular file"
    elif kind == "dangling_symlink":
        p.symlink_to(tmp_path / "gone.h5")
        want = "not found"
    else:
        want = "not found"
    _rejected(tmp_path, ["fit-passive", p, "-o", tmp_path / "f.yaml"], "r.h5", want)


@pytest.mark.parametrize("value", [7, 2.5, np.array([1.0, np.nan])])
def test_fit_source_config_yaml_of_the_wrong_type_says_its_type(tmp_path, value):
    import h5py

    src = _gg_result(tmp_path / "r.h5")
    with h5py.File(src, "a") as f:
        f.attrs["config_yaml"] = value
    line = _rejected(
        tmp_path,
        ["fit-passive", src, "-o", tmp_path / "f.yaml"],
        "r.h5",
        "config_yaml",
        "expected the source's config as YAML text",
    )
    assert "empty" not in line


# ---------------------------------------------------------------------------------------------
# sweeps over track geometry: what lap would reject is refused before any point runs
# ---------------------------------------------------------------------------------------------
def _lap_sweep(d: Path, parameters: dict) -> Path:
    t = _track_file(d, step=10.0)
    s = {
        "name": "s",
        "parameters": parameters,
        "metric": {"type": "qss_lap", "track": str(t), "speeds": [20.0, 40.0], "points": 9},
    }
    p = d / "s.yaml"
    p.write_text(yaml.safe_dump(s, sort_keys=False))
    return p


@pytest.mark.parametrize(
    ("key", "values", "why"),
    [
        ("track.source.step", [10.0, 60.0], "tightest bend"),
        ("track.source.step", [90.0, 10.0], "tightest bend"),
        ("track.source.smoothing", [20.0, 1000.0], "leaves the road"),
        ("track.source.smoothing", [500.0], "leaves the road"),
    ],
)
def test_sweep_point_whose_track_lap_rejects_is_refused_up_front(tmp_path, key, values, why):
    p = _lap_sweep(tmp_path, {key: values})
    bad = next(i for i, v in enumerate(values) if v in (60.0, 90.0, 1000.0, 500.0))
    line = _rejected(
        tmp_path,
        ["sweep", p, "-o", tmp_path / "o.h5", "--workers", "1"],
        "s.yaml",
        f"parameters.{key}",
        why,
        f"point {bad + 1}",
    )
    assert line.split(" (point ")[0].count("source.") == 1  # the key once, not twice


@pytest.mark.parametrize("kind", ["fifo", "dev_zero", "directory"])
def test_csv_reader_refuses_what_is_not_a_regular_file(tmp_path, kind):
    """The reader never blocks on a FIFO or reads /dev/zero without end (the loader refuses
    them first on the command line; this is the library call)."""
    p = tmp_path / "c.csv"
    if kind == "fifo":
        os.mkfifo(p)
    elif kind == "dev_zero":
        p.symlink_to("/dev/zero")
    else:
        p.mkdir()
    with pytest.raises(track_mod.TrackError, match="not a regular file"):
        track_mod.read_tumftm_csv(p)
    with pytest.raises(track_mod.TrackError, match="not a regular file"):
        track_mod.read_logged_csv(p)


@pytest.mark.parametrize(("scale", "why"), [(1000.0, "unit looks wrong"), (1e-3, "unit looks")])
def test_sim_path_geometry_is_checked_by_check_and_sim_alike(tmp_path, scale, why):
    rows = [r.split(",") for r in _rows()]
    text = (
        HEADER
        + "\n"
        + "\n".join(
            f"{float(x) * scale:.6f},{float(y) * scale:.6f},{wr},{wl}" for x, y, wr, wl in rows
        )
    )
    (tmp_path / "c.csv").write_text(text + "\n")
    p = _manoeuvre(
        tmp_path,
        path={"type": "csv", "file": "c.csv", "closed": True, "step": 5.0},
        sim__check_times=[],
    )
    line = _rejected(tmp_path, ["check", p], "m.yaml", "path.file", "c.csv", why)
    assert _rejected(tmp_path, ["sim", p, "-o", tmp_path / "o.h5"]) == line


@pytest.mark.parametrize("factor", [1.2, 2.0, 4.0])
def test_transient_mesh_coarser_than_the_tightest_bend_is_refused_before_the_solve(
    tmp_path, factor
):
    """The OCP mesh obeys the track grid's MAX_STEP_TURN rule; check (method: transient)
    and lap --method transient give the same line, before any NLP is built."""
    kmax = float(np.max(np.abs(track_mod.track_from_csv(CSV, step=5.0).kappa)))
    t = _track_file(tmp_path)
    data = yaml.safe_load(t.read_text())
    data["method"] = "transient"
    data["transient"] = {"step": round(factor * track_mod.MAX_STEP_TURN / kmax, 2)}
    t.write_text(yaml.safe_dump(data, sort_keys=False))
    line = _rejected(tmp_path, ["check", t], "t.yaml", "transient.step", "tightest bend")
    assert _rejected(tmp_path, ["lap", t, "-o", tmp_path / "o.h5"]) == line


@pytest.mark.parametrize(("every", "step"), [(1e-3, 0.01), (0.005, 0.01), (1e-3, 0.05)])
def test_sim_linearised_more_often_than_it_steps_is_one_line(tmp_path, every, step):
    p = _manoeuvre(tmp_path, sim__linearise_every=every, sim__step=step)
    line = _rejected(
        tmp_path,
        ["sim", p, "-o", tmp_path / "o.h5"],
        "m.yaml",
        "sim.linearise_every",
        "shorter than sim.step",
    )
    assert _rejected(tmp_path, ["check", p]) == line
