"""HDF5 result files round-trip, carry units and provenance, and are written atomically."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from lsd_ocp import results


def _sample() -> results.ResultFile:
    speeds = np.array([20.0, 40.0])
    ax = np.arange(6.0).reshape(2, 3)
    return results.ResultFile(
        kind="test",
        groups={
            "envelope": {
                "speed": results.Var(speeds, "m/s", ("speed",)),
                "ax": results.Var(ax, "m/s^2", ("speed", "point"), "longitudinal accel."),
                "converged": results.Var(np.array([[True, False, True]] * 2)),
                "label": results.Var(np.array(["a", "b"]), "1", ("speed",)),
            }
        },
        group_attrs={"envelope": {"method": "polar"}},
        attrs={"config_yaml": "name: x\n", "n": 3},
    )


def test_round_trip(tmp_path):
    path = results.write(tmp_path / "r.h5", _sample())
    back = results.read(path)
    assert back.kind == "test"
    assert back.attrs["config_yaml"] == "name: x\n"
    for key in ("lsd_ocp_version", "casadi_version", "ipopt_version", "created"):
        assert back.attrs[key]
    env = back.groups["envelope"]
    assert np.array_equal(env["ax"].data, _sample().groups["envelope"]["ax"].data)
    assert env["ax"].units == "m/s^2" and env["ax"].dims == ("speed", "point")
    assert env["converged"].data.dtype == bool
    assert list(env["label"].data) == ["a", "b"]
    assert back.group_attrs["envelope"]["method"] == "polar"
    with h5py.File(path) as h5:  # the speed axis is an HDF5 dimension scale of ax
        assert h5["envelope/ax"].dims[0][0].name == "/envelope/speed"


def test_failed_write_leaves_no_file(tmp_path):
    bad = _sample()
    bad.groups["envelope"]["oops"] = results.Var(np.zeros(3), "1", ("a", "b"))  # wrong dims
    with pytest.raises(ValueError):
        results.write(tmp_path / "r.h5", bad)
    assert list(tmp_path.iterdir()) == []


def test_existing_file_survives_a_failed_overwrite(tmp_path):
    path = results.write(tmp_path / "r.h5", _sample())
    before = path.read_bytes()
    bad = _sample()
    bad.groups["envelope"]["oops"] = results.Var(np.zeros(3), "1", ("a", "b"))
    with pytest.raises(ValueError):
        results.write(path, bad)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.h5"]
