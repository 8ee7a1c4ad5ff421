"""IPOPT's linear solvers: the bundled ones load, an HSL solver without its library is a
clear input error before any work is done (not an ``Invalid_Option`` solver failure)."""

from __future__ import annotations

import contextlib

from click.testing import CliRunner
from conftest import ROOT

from lsd_ocp.cli import main
from lsd_ocp.ocp.solve import linear_solver_available


def test_bundled_linear_solvers_load_and_solve():
    # the probe solves min |x - 1|^2 s.t. 0 <= x1 + x2 <= 1, whose solution is (0.5, 0.5)
    assert linear_solver_available("mumps")
    assert linear_solver_available("spral")


def test_hsl_solver_from_a_missing_library_is_not_available():
    # ma97 is the case where IPOPT, with no library, crashes the process that asked for it
    # (the probe runs in a child process): reaching the last assert is part of the test
    for name in ("ma27", "ma57", "ma97"):
        assert not linear_solver_available(name, "/nonexistent/libhsl.so")
    assert linear_solver_available("mumps")


def test_lap_rejects_an_hsl_solver_it_cannot_load(tmp_path):
    track = tmp_path / "bend_hsl.yaml"
    track.write_text(
        "name: bend_hsl\n"
        f"vehicle: {ROOT / 'configs' / 'rwd_touring_car.yaml'}\n"
        "method: transient\n"
        f"source: {ROOT / 'tracks' / 'sources' / 'bend_90.yaml'}\n"
        "transient:\n"
        "  ipopt: {linear_solver: ma57, hsllib: /nonexistent/libhsl.so}\n")
    with contextlib.chdir(tmp_path):
        result = CliRunner().invoke(main, ["lap", str(track)])
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    assert "bend_hsl.yaml" in result.output
    assert "transient.ipopt.linear_solver" in result.output and "ma57" in result.output
    assert not (tmp_path / "results").exists()  # nothing written
