"""Runs side by side (issue 19 item 1): :func:`lsd_ocp.compare` and ``lsd-ocp compare``.

The laps are real and cheap: QSS laps of the 90-degree bend (thesis Sec 7.2.1) and of Brands
Hatch, and transient laps of the bend on a 3 m mesh in the locked and open modes; each is
solved once for the module.  What is checked:

* the time delta of a run against itself is zero, and the delta of two runs ends at the
  difference of their lap times (the runs are aligned by distance, so ``t_i(L) - t_ref(L)``);
* sector times sum to each run's lap time, the default sectors are thirds of the lap, a track
  file's ``sectors:`` are used, and a sector time is the run's own time between boundaries;
* runs on different tracks, a non-lap file, a GG-V map among laps, empty or bad sectors are
  one-line errors (exit 2) that write nothing;
* the CLI writes the seven lap PNGs (two for GG-V maps), also for a single run.
"""

from __future__ import annotations

import contextlib

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from conftest import CONFIGS, ROOT, one_error, tree_hashes

from lsd_ocp import Comparison, compare
from lsd_ocp.api.car import Car
from lsd_ocp.api.compare import LAP_FIGURES, same_track
from lsd_ocp.api.diffmap import diff_map
from lsd_ocp.api.gg import ggv
from lsd_ocp.api.lap import min_time_lap, qss_lap
from lsd_ocp.cli import main
from lsd_ocp.config.ocp import TransientSettings
from lsd_ocp.errors import InputError

BEND = ROOT / "tracks" / "bend_90.yaml"
BRANDS = ROOT / "tracks" / "brands_hatch.yaml"
STEP = TransientSettings(step=3.0)


@pytest.fixture(scope="module")
def bend_qss():
    return qss_lap(BEND)


@pytest.fixture(scope="module")
def transient():
    return {mode: min_time_lap(BEND, diff=mode, settings=STEP) for mode in ("locked", "open")}


@pytest.fixture(scope="module")
def brands():
    return qss_lap(BRANDS)


@pytest.fixture(scope="module")
def gg_maps():
    car = Car.load(CONFIGS / "rwd_touring_car.yaml").with_values({"gg.points": 13})
    return [ggv(car, [20.0, 40.0]), ggv(car.with_diff(CONFIGS / "diffs" / "open.yaml"), [20.0])]


@pytest.fixture(scope="module")
def files(tmp_path_factory, bend_qss, transient, brands, gg_maps):
    """The result files of the runs, in one directory (written once)."""
    d = tmp_path_factory.mktemp("runs")
    out = {"qss": bend_qss.to_hdf5(d / "bend_qss.h5"),
           "locked": transient["locked"].to_hdf5(d / "bend_locked.h5"),
           "open": transient["open"].to_hdf5(d / "bend_open.h5"),
           "brands": brands.to_hdf5(d / "brands_qss.h5"),
           "gg_plate": gg_maps[0].to_hdf5(d / "gg_plate.h5"),
           "gg_open": gg_maps[1].to_hdf5(d / "gg_open.h5"),
           "diff_map": diff_map(CONFIGS / "diffs" / "vcp.yaml").to_hdf5(d / "vcp_map.h5")}
    return out


def _cli(args, cwd):
    with contextlib.chdir(cwd):
        return CliRunner().invoke(main, [str(a) for a in args])


# --------------------------------------------------------------------------------------------
# The API
# --------------------------------------------------------------------------------------------
def test_a_run_against_itself_has_zero_delta(transient, bend_qss):
    for lap in (transient["locked"], bend_qss):
        c = compare([lap, lap])
        assert isinstance(c, Comparison) and c.kind == "lap"
        assert np.array_equal(c.delta(1), np.zeros_like(c.s))
        assert c.labels[0] != c.labels[1]  # two runs of one name are numbered
        assert np.allclose(c.sector_times()[1], c.sector_times()[0], rtol=0, atol=0)


def test_the_delta_ends_at_the_lap_time_difference(transient, bend_qss):
    locked, opn = transient["locked"], transient["open"]
    c = compare([locked, opn, bend_qss])
    assert opn.lap_time > locked.lap_time  # the open diff is slower on the bend (Sec 7.2.1)
    assert c.delta(1)[-1] == pytest.approx(opn.lap_time - locked.lap_time, abs=1e-9)
    assert c.delta(2)[-1] == pytest.approx(bend_qss.lap_time - locked.lap_time, abs=1e-9)
    assert c.delta(0)[-1] == 0.0 and c.delta(1)[0] == pytest.approx(0.0, abs=1e-12)
    # the QSS reference is on a finer (1 m) grid: the transient runs are interpolated onto it
    back = compare([bend_qss, locked])
    assert np.array_equal(back.s, bend_qss.s)
    assert back.delta(1)[-1] == pytest.approx(locked.lap_time - bend_qss.lap_time, abs=1e-9)
    assert np.allclose(back.delta(1), -np.interp(back.s, c.s, c.delta(2)), atol=0.02)


def test_sector_times_sum_to_the_lap_times(transient, bend_qss):
    c = compare([transient["locked"], transient["open"], bend_qss])
    L = float(c.track.length)
    assert np.allclose(c.sectors, [L / 3, 2 * L / 3])  # no sectors in the track file: thirds
    st = c.sector_times()
    assert st.shape == (3, 3)
    assert np.allclose(st.sum(axis=1), c.lap_times, rtol=0, atol=1e-9)
    assert np.all(st > 0)
    # each run's sector times come from its own samples, not the (3 m) reference grid
    own = np.diff(np.interp([0.0, L / 3, 2 * L / 3, L], bend_qss.s, bend_qss.t))
    assert np.allclose(st[2], own, rtol=0, atol=1e-12)
    given = compare([bend_qss], sectors=[100.0, 150.0])
    t = bend_qss.t
    first = np.interp(100.0, bend_qss.s, t)
    assert given.sector_times()[0] == pytest.approx(
        [first, np.interp(150.0, bend_qss.s, t) - first, t[-1] - np.interp(150.0, bend_qss.s, t)])


def test_a_closed_lap_is_timed_to_its_end(brands):
    # a closed QSS lap stores no repeated last point; the comparison closes it at s = L
    c = compare([brands])
    assert c.s[-1] == pytest.approx(brands.track.length) and c.s[-1] > brands.s[-1]
    assert c.sector_times().sum() == pytest.approx(brands.lap_time, abs=1e-9)
    assert c.reference.channels["time"][-1] == pytest.approx(brands.lap_time, abs=1e-12)


def test_the_track_files_sectors_are_used(tmp_path, bend_qss):
    track = yaml.safe_load(BEND.read_text())
    track.update(name="bend_sectors", vehicle=str(CONFIGS / "rwd_touring_car.yaml"),
                 source=str(ROOT / "tracks" / "sources" / "bend_90.yaml"),
                 sectors=[90.0, 160.0])
    path = tmp_path / "bend_sectors.yaml"
    path.write_text(yaml.safe_dump(track))
    lap = qss_lap(path)
    c = compare([lap, bend_qss])  # a copy of the track file is the same track
    assert c.sectors.tolist() == [90.0, 160.0]
    assert c.delta(1)[-1] == pytest.approx(bend_qss.lap_time - lap.lap_time, abs=1e-12)
    back = lap.to_hdf5(tmp_path / "sectors.h5")  # read from the stored config after a load
    assert compare([back]).sectors.tolist() == [90.0, 160.0]


def _bend_with_sectors(d, sectors):
    track = yaml.safe_load(BEND.read_text())
    track.update(name="bend_bad", vehicle=str(CONFIGS / "rwd_touring_car.yaml"),
                 source=str(ROOT / "tracks" / "sources" / "bend_90.yaml"), sectors=sectors)
    path = d / "bend_bad.yaml"
    path.write_text(yaml.safe_dump(track))
    return path


def test_a_track_files_empty_sector_list_is_one_line(tmp_path):
    path = _bend_with_sectors(tmp_path, [])
    before = tree_hashes(tmp_path)
    one_error(_cli(["lap", path, "-o", tmp_path / "x.h5"], tmp_path), "sectors", "empty list")
    assert tree_hashes(tmp_path) == before


def test_a_track_files_sectors_outside_the_lap_are_refused_when_it_loads(tmp_path):
    from lsd_ocp.errors import ConfigError

    path = _bend_with_sectors(tmp_path, [100.0, 5000.0])
    with pytest.raises(ConfigError, match="sectors: expected sector boundaries inside the lap"):
        qss_lap(path)
    before = tree_hashes(tmp_path)
    line = one_error(_cli(["lap", path, "-o", tmp_path / "x.h5"], tmp_path), "sectors", "5000")
    assert one_error(_cli(["check", path], tmp_path), "sectors", "5000") == line
    assert tree_hashes(tmp_path) == before


def test_runs_on_different_tracks_are_refused(bend_qss, brands, tmp_path):
    with pytest.raises(InputError, match="same track") as exc:
        compare([bend_qss, brands])
    assert "\n" not in str(exc.value) and "closed" in str(exc.value)
    with pytest.raises(InputError, match="same track"):
        same_track(brands.track, bend_qss.track)
    same_track(bend_qss.track, bend_qss.track)  # no error


@pytest.mark.parametrize("sectors, needle", [([], "empty list"), ([150.0, 100.0], "increasing"),
                                             ([0.0, 100.0], "inside the lap"),
                                             ([100.0, 1e4], "inside the lap"),
                                             ("abc", "sector boundaries")])
def test_bad_sectors_are_one_line(bend_qss, sectors, needle):
    with pytest.raises(InputError, match=needle) as exc:
        compare([bend_qss], sectors=sectors)
    assert "\n" not in str(exc.value)


def test_gg_maps_are_overlaid_per_speed(gg_maps, bend_qss):
    c = compare(gg_maps)
    assert c.kind == "gg" and c.figure_names == ("envelopes", "diff")
    lines = c.table().splitlines()
    assert "A(20)" in lines[1] and "A(40)" in lines[1] and len(lines) == 4
    # the area delta at 20 m/s is the difference of the maps' own areas
    d = gg_maps[1].area(20.0) - gg_maps[0].area(20.0)
    assert f"{d:+7.2f}" in lines[3]
    figs = c.plot()
    assert set(figs) == {"envelopes", "diff"}
    assert len(figs["envelopes"].axes) >= 2  # one panel per speed
    with pytest.raises(InputError, match="not both"):
        compare([bend_qss, gg_maps[0]])
    with pytest.raises(InputError, match="no lap times"):
        c.sector_times()


def test_the_table_has_a_row_per_run(transient, bend_qss):
    c = compare([transient["locked"], bend_qss])
    lines = c.table().splitlines()
    assert len(lines) == 2 + 2
    assert f"{transient['locked'].lap_time:9.3f}" in lines[2]
    assert f"{bend_qss.lap_time - transient['locked'].lap_time:+8.3f}" in lines[3]


def test_plots_write_nothing_and_name_the_missing_channels(transient, bend_qss, tmp_path):
    import matplotlib.pyplot as plt

    c = compare([transient["locked"], bend_qss])
    figs = c.plot()
    try:
        assert tuple(figs) == LAP_FIGURES
        labels = [t.get_text() for t in figs["steer"].axes[0].get_legend().get_texts()]
        assert any("no steer" in lab for lab in labels)  # a QSS lap has no steer
        traces = [ln for ln in figs["steer"].axes[0].get_lines()
                  if len(ln.get_xdata()) == c.s.size]
        assert len(traces) == 1  # the transient run's steer only
    finally:
        for f in figs.values():
            plt.close(f)
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------------------------
# The CLI
# --------------------------------------------------------------------------------------------
def test_cli_compare_prints_the_table_and_writes_the_pngs(files, tmp_path):
    res = _cli(["compare", files["locked"], files["open"], files["qss"], "-o",
                tmp_path / "out" / "cmp"], tmp_path)
    assert res.exit_code == 0, res.output
    assert "bend_locked (transient, locked)" in res.stdout and "S3 [s]" in res.stdout
    wrote = [ln.removeprefix("wrote ") for ln in res.stdout.splitlines() if ln.startswith("wrote")]
    assert wrote == [str(tmp_path / "out" / f"cmp_{n}.png") for n in LAP_FIGURES]
    assert all((tmp_path / "out" / f"cmp_{n}.png").stat().st_size > 10_000 for n in LAP_FIGURES)


def test_cli_compare_of_one_run_and_the_default_stem(files, tmp_path):
    res = _cli(["compare", files["brands"]], tmp_path)
    assert res.exit_code == 0, res.output
    assert "1 run(s)" in res.stdout
    made = sorted(p.name for p in (tmp_path / "results").iterdir())
    assert made == sorted(f"brands_qss_compare_{n}.png" for n in LAP_FIGURES)


def test_cli_compare_of_gg_maps(files, tmp_path):
    res = _cli(["compare", files["gg_plate"], files["gg_open"], "-o", tmp_path / "gg.png"],
               tmp_path)
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gg_diff.png", "gg_envelopes.png"]


def test_cli_sectors_option(files, tmp_path):
    res = _cli(["compare", files["qss"], "--sectors", "100,150", "-o", tmp_path / "c"], tmp_path)
    assert res.exit_code == 0, res.output
    assert "sector boundaries at 100, 150 m" in res.stdout


@pytest.mark.parametrize("case, needle", [
    ("missing", "not found"),
    ("diff_map", "kind"),
    ("mixed_tracks", "same track"),
    ("lap_and_gg", "not both"),
    ("empty_sectors", "empty list"),
    ("bad_sectors", "--sectors"),
    ("outside_sectors", "inside the lap"),
])
def test_cli_compare_bad_input_is_one_line_and_writes_nothing(files, tmp_path, case, needle):
    args = {"missing": [files["qss"], tmp_path / "nope.h5"],
            "diff_map": [files["qss"], files["diff_map"]],
            "mixed_tracks": [files["qss"], files["brands"]],
            "lap_and_gg": [files["qss"], files["gg_plate"]],
            "empty_sectors": [files["qss"], "--sectors", ""],
            "bad_sectors": [files["qss"], "--sectors", "10,x"],
            "outside_sectors": [files["qss"], "--sectors", "100,5000"]}[case]
    before = tree_hashes(tmp_path)
    res = _cli(["compare", *args, "-o", tmp_path / "cmp"], tmp_path)
    one_error(res, needle)
    assert tree_hashes(tmp_path) == before


def test_cli_compare_checks_its_input_before_making_the_output_directory(files, tmp_path):
    res = _cli(["compare", files["qss"], "-o", tmp_path / "sub" / "x", "--sectors", ""],
               tmp_path)
    one_error(res, "empty list")
    assert not (tmp_path / "sub").exists()
