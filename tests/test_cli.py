"""Every command runs on the shipped configs in a temporary directory (STYLE.md test ladder),
and bad input exits 2 with a one-line message and no traceback."""

from __future__ import annotations

import contextlib

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import CONFIGS, ROOT

from lsd_ocp import results
from lsd_ocp.cli import main

DIFFS = sorted((CONFIGS / "diffs").glob("*.yaml"))


def _run(args, cwd):
    with contextlib.chdir(cwd):
        return CliRunner().invoke(main, [str(a) for a in args])


@pytest.mark.parametrize("path", [*sorted(CONFIGS.glob("*.yaml")), *DIFFS,
                                  CONFIGS / "tyres" / "racing_slick.yaml",
                                  CONFIGS / "tyres" / "sample.tir",
                                  *sorted((ROOT / "tracks").glob("*.yaml"))],
                         ids=lambda p: p.name)
def test_check_accepts_every_shipped_file(path, tmp_path):
    result = _run(["check", path], tmp_path)
    assert result.exit_code == 0, result.output
    assert "valid" in result.output.splitlines()[0]


@pytest.mark.parametrize("path", DIFFS, ids=lambda p: p.name)
def test_diff_map_writes_hdf5_and_png(path, tmp_path):
    out = tmp_path / f"{path.stem}.h5"
    result = _run(["diff-map", path, "-o", out], tmp_path)
    assert result.exit_code == 0, result.output
    back = results.read(out)
    assert back.kind == "diff-map" and "config_yaml" in back.attrs
    grp = back.groups["diff_map"]
    assert all(v.units for v in grp.values())
    assert out.with_suffix(".png").stat().st_size > 10_000


def test_gg_command_writes_results_and_prints_the_table(tmp_path):
    out = tmp_path / "gg.h5"
    result = _run(["gg", CONFIGS / "rwd_touring_car.yaml", "--speeds", "20,40", "-o", out],
                  tmp_path)
    assert result.exit_code == 0, result.output
    assert "73/73" in result.output and "area" in result.output
    back = results.read(out)
    assert np.array_equal(back.groups["/"]["speeds"].data, [20.0, 40.0])
    assert back.groups["envelope"]["ax"].data.shape == (2, 73)
    assert (tmp_path / "gg.png").exists() and (tmp_path / "gg_diff.png").exists()


def test_gg_overlays_several_configs(tmp_path):
    out = tmp_path / "cmp.h5"
    result = _run(["gg", CONFIGS / "rwd_touring_car.yaml", CONFIGS / "fwd_touring_car.yaml",
                   "--speeds", "30", "-o", out], tmp_path)
    assert result.exit_code == 0, result.output
    assert (tmp_path / "cmp_rwd_touring_car.h5").exists()
    assert (tmp_path / "cmp_fwd_touring_car.h5").exists()
    assert (tmp_path / "cmp.png").exists()


def test_qss_lap_on_the_90_degree_bend(tmp_path):
    out = tmp_path / "bend.h5"
    result = _run(["lap", ROOT / "tracks" / "bend_90.yaml", "-o", out], tmp_path)
    assert result.exit_code == 0, result.output
    lap = results.read(out).groups["lap"]
    s, t, U = lap["s"].data, lap["t"].data, lap["U"].data
    assert np.all(np.diff(t) > 0) and np.all(U > 0)
    assert t[-1] == pytest.approx(np.trapezoid(1.0 / U, s), rel=1e-2)


@pytest.mark.parametrize(
    ("args", "expect"),
    [
        (["gg", CONFIGS / "rwd_touring_car.yaml", "--speeds", "20,abc"], "--speeds"),
        (["gg", CONFIGS / "rwd_touring_car.yaml", "--speeds", "40,20"], "increasing"),
        (["gg", CONFIGS / "rwd_touring_car.yaml", "--speeds", "-5"], "positive"),
        (["gg", "nowhere.yaml"], "file not found"),
        (["check", CONFIGS / "diffs"], "file not found"),
    ],
)
def test_bad_input_exits_2_without_traceback(args, expect, tmp_path):
    result = _run(args, tmp_path)
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output and expect in result.output


def test_bad_track_files(tmp_path):
    csv = tmp_path / "tiny.csv"
    csv.write_text("# x_m,y_m,w_tr_right_m,w_tr_left_m\n0,0,5,5\n1,0,5,5\n2,0,5,5\n")
    nan = tmp_path / "nan.csv"
    nan.write_text("# x_m,y_m,w_tr_right_m,w_tr_left_m\n" + "".join(
        f"{i},{'nan' if i == 5 else 0},5,5\n" for i in range(30)))
    for name, data in (("tiny", csv), ("nan", nan)):
        track = tmp_path / f"{name}.yaml"
        track.write_text(f"name: {name}\nvehicle: {CONFIGS / 'rwd_touring_car.yaml'}\n"
                         f"source: {{type: csv, file: {data.name}, closed: false}}\n")
        result = _run(["lap", track], tmp_path)
        assert result.exit_code == 2, result.output
        assert "Traceback" not in result.output and name in result.output


def test_fit_verify_failures_are_reported():
    """`fit-passive --verify` exits 1 when a verify run failed: the helper names the runs."""
    from lsd_ocp.cli import verify_failures

    assert verify_failures(None) == []
    ok = {"runs": {"locked": {"converged": True}, "passive": {"converged": True}}}
    assert verify_failures(ok) == []
    bad = {"runs": {"locked": {"converged": True}, "passive": {"converged": False}}}
    assert verify_failures(bad) == ["passive"]
    gg = {"passive": float("nan"), "open": 1.0, "locked": 2.0}
    assert verify_failures(gg) == ["passive"]


@pytest.mark.parametrize("extra", [["--diff", "configs/diffs/open.yaml"], ["--grid", "0.2"]])
def test_phases_rejects_diff_and_grid(tmp_path, monkeypatch, extra):
    """``gg --phases`` compares the setups given as CONFIGS at fixed phase points, so --diff and
    --grid, which it would ignore, are one usage line with exit 2 and nothing written."""
    monkeypatch.chdir(tmp_path)
    extra = [str(ROOT / e) if e.endswith(".yaml") else e for e in extra]
    res = CliRunner().invoke(main, ["gg", str(CONFIGS / "rwd_touring_car.yaml"),
                                    str(CONFIGS / "diffs" / "plate_setup_a.yaml"),
                                    "--phases", *extra])
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.startswith("error:")]
    assert len(lines) == 1 and extra[0] in lines[0] and "--phases" in lines[0]
    assert not any(tmp_path.iterdir())
