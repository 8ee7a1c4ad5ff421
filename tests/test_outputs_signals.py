"""Output paths, full disks, unreachable schedulers, Ctrl-C and the numeric command-line
options (issue 15, items 2, 6 and 7).

* Every numeric option of every command (found by walking the click command tree) refuses
  NaN, infinities, 1e30, 0, negative and out-of-range values with exit 2 and one line naming
  the option, before anything is written.
* An output path that is empty, a directory, under /proc or /sys, behind a regular file, of the
  wrong suffix, or one of the run's inputs (a symbolic or hard link to the config, to a section
  file it embeds, to the ``.tir`` it names, ...) is refused the same way.
* A full disk (ENOSPC, raised in-process where the HDF5, the PNG or the final rename is
  written) is exit 1 with one line; the old files stay byte-identical and no temporary remains.
* A sweep whose Dask scheduler cannot be reached writes no file.
* One SIGINT stops ``gg`` during its IPOPT solves with exit 130, one line, and the old result
  unchanged (a real subprocess).
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import typing
from pathlib import Path

import click
import pytest
from click.testing import CliRunner
from conftest import CONFIGS, ROOT

from lsd_ocp import cli
from lsd_ocp.cli import FiniteFloat, FiniteInt, SpeedList, main

CAR = CONFIGS / "rwd_touring_car.yaml"


def _run(args, cwd):
    with contextlib.chdir(cwd):
        return CliRunner().invoke(main, [str(a) for a in args])


def _snapshot(root: Path) -> dict[str, str]:
    """Every file under ``root`` (relative name -> sha256, or link target for symlinks)."""
    out = {}
    for p in sorted(root.rglob("*")):
        key = str(p.relative_to(root))
        if p.is_symlink():
            out[key] = "-> " + os.readlink(p)
        elif p.is_file():
            out[key] = hashlib.sha256(p.read_bytes()).hexdigest()
        else:
            out[key] = "dir"
    return out


def _one_error_line(result) -> str:
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1, result.output
    assert lines[0].startswith("error: ") and "Traceback" not in result.output, result.output
    return lines[0]


# --------------------------------------------------------------------------------------------
# numeric options, walked from the command tree
# --------------------------------------------------------------------------------------------
NUMERIC = (FiniteFloat, FiniteInt, SpeedList)


def _numeric_options() -> list[tuple[str, click.Option]]:
    return [(name, p) for name, cmd in sorted(main.commands.items()) for p in cmd.params
            if isinstance(p, click.Option) and isinstance(p.type, NUMERIC)]


def test_every_numeric_option_has_a_finite_range_type():
    """No option takes a bare click float/int (those accept nan, inf and 1e30), and the known
    numeric options are all found by the walk."""
    for name, cmd in main.commands.items():
        for p in cmd.params:
            assert not isinstance(p.type, click.types.FloatParamType | click.types.IntParamType), (
                f"{name} {p.name}: use cli.FiniteFloat / FiniteInt")
    found = {(c, p.name) for c, p in _numeric_options()}
    assert {("gg", "speeds"), ("gg", "grid"), ("lap", "friction"), ("sweep", "workers")} <= found


def test_option_ranges_agree_with_the_schema():
    """The command-line limits are those of the config keys they override."""
    from lsd_ocp.api.gg import MAX_GRID_STEP, MIN_GRID_STEP
    from lsd_ocp.config._base import bounds_of
    from lsd_ocp.config.lap import LapConfig

    # --friction replaces a number ``friction`` or, on a sector list, sets ``friction_scale``
    number = typing.get_args(LapConfig.model_fields["friction"].annotation)[0]  # the number form
    for meta in (number.__metadata__, LapConfig.model_fields["friction_scale"].metadata):
        b = bounds_of(meta)
        assert (b.lo, b.hi) == cli.FRICTION_RANGE
    assert (MIN_GRID_STEP, MAX_GRID_STEP) == cli.GRID_RANGE


_BAD = ["nan", "NaN", "-nan", "inf", "-inf", "+inf", "Infinity", "1e30", "-1e30", "1e300",
        "1e400", "1e-300", "0", "-0", "-1", "-1e-3", "", " ", "abc", "1,,2", "0x10", "--"]
_BAD_SPEEDS = ["20,nan", "20,inf", "20,1e30", "20,,30", "30,20", "20,20", "20,-5", ",", "20,",
               "1e-300", "0.5"]
_BAD_INTS = ["2.5", "1e3", "100000"]


def _cases():
    for cname, p in _numeric_options():
        values = list(_BAD)
        t = p.type
        if isinstance(t, FiniteFloat):
            values += [repr(t.hi * 1.001), repr(t.lo * 0.999 if t.lo > 0 else t.lo - 1.0)]
        elif isinstance(t, FiniteInt):
            values += [*_BAD_INTS, str(t.hi + 1), str(t.lo - 1)]
        else:
            values += [*_BAD_SPEEDS, repr(cli.SPEED_RANGE[1] * 1.001)]
        for v in dict.fromkeys(values):
            yield pytest.param(cname, p, v, id=f"{cname}-{p.name}-{v!r}")


CASES = list(_cases())


def test_enough_generated_cases():
    assert len(CASES) >= 100


@pytest.mark.parametrize(("cname", "param", "value"), CASES)
def test_bad_numeric_option_exits_2_naming_it(cname, param, value, tmp_path):
    cmd = main.commands[cname]
    dummies = ["missing_input.yaml" for p in cmd.params if isinstance(p, click.Argument)]
    long = max(param.opts, key=len)
    result = _run([cname, f"{long}={value}", *dummies], tmp_path)
    assert result.exit_code == 2, result.output
    line = _one_error_line(result)
    assert long in line, line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("value", ["20", "20,30.5,40", " 20 , 40 ", "1,150"])
def test_good_speeds_parse(value):
    speeds = SpeedList().convert(value, None, None)
    assert speeds == [float(v) for v in value.split(",")]
    assert all(math.isfinite(v) for v in speeds)


# --------------------------------------------------------------------------------------------
# output paths refused while the options are parsed
# --------------------------------------------------------------------------------------------
OUTPUT_COMMANDS = [(n, c) for n, c in sorted(main.commands.items())
                   if any(p.name == "output" for p in c.params)]


def _suffix(cmd: click.Command) -> str:
    """The first suffix the command's ``-o`` takes; "" for a stem (``compare``'s PNG prefix)."""
    suffixes = next(p for p in cmd.params if p.name == "output").type.suffixes
    return suffixes[0] if suffixes else ""


def _bad_outputs(suffix: str) -> list[str]:
    if not suffix:  # a stem: every name is allowed, so only the unwritable places
        return ["", "  ", "adir", "/proc/x", "/sys/x", "afile/x", "afile/deeper/x", "x/"]
    other = ".png" if suffix == ".h5" else ".h5"
    return ["", "  ", "adir", f"adir{suffix}", f"/proc/x{suffix}", f"/sys/x{suffix}",
            f"afile/x{suffix}", f"afile/deeper/x{suffix}", f"x{other}", "x", f"x{suffix}/"]


@pytest.mark.parametrize(
    ("cname", "value"),
    [pytest.param(n, v, id=f"{n}-{v!r}") for n, c in OUTPUT_COMMANDS
     for v in _bad_outputs(_suffix(c))],
)
def test_bad_output_path_exits_2_before_any_work(cname, value, tmp_path):
    suffix = _suffix(main.commands[cname])
    (tmp_path / "adir").mkdir()
    if suffix:
        (tmp_path / f"adir{suffix}").mkdir()
    (tmp_path / "afile").write_text("a regular file\n")
    before = _snapshot(tmp_path)
    cmd = main.commands[cname]
    dummies = ["missing_input.yaml" for p in cmd.params if isinstance(p, click.Argument)]
    result = _run([cname, "-o", value, *dummies], tmp_path)
    assert result.exit_code == 2, result.output
    line = _one_error_line(result)
    assert "-o/--output" in line, line
    assert _snapshot(tmp_path) == before


def test_every_writing_command_has_a_checked_output_option():
    assert {n for n, _ in OUTPUT_COMMANDS} >= {"diff-map", "gg", "sim", "lap", "fit-passive",
                                               "sweep"}
    for _, c in OUTPUT_COMMANDS:
        assert isinstance(next(p for p in c.params if p.name == "output").type, cli.OutputPath)


# --------------------------------------------------------------------------------------------
# an output that is one of the inputs (checked by the job, after loading, before solving)
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    """A copy of configs/ and tracks/ (so hard links to them work), plus a car whose tyre is a
    ``.tir`` file."""
    d = tmp_path_factory.mktemp("tree")
    shutil.copytree(CONFIGS, d / "configs")
    shutil.copytree(ROOT / "tracks", d / "tracks")
    text = (d / "configs" / "rwd_touring_car.yaml").read_text()
    assert "tyre: tyres/racing_slick.yaml" in text
    (d / "configs" / "tir_car.yaml").write_text(
        text.replace("tyre: tyres/racing_slick.yaml", "tyre: {model: mf, tir: tyres/sample.tir}"))
    (d / "in.h5").write_bytes(b"not really a result, never read: the output check comes first")
    return d


def _link(kind: str, target: Path, name: Path) -> Path:
    name.unlink(missing_ok=True)
    if kind == "sym":
        name.symlink_to(target)
    else:
        os.link(target, name)
    return name


INPUT_CASES = [
    # (command args, file the output aliases, output name)
    (["gg", "configs/rwd_touring_car.yaml"], "configs/rwd_touring_car.yaml", "o.h5"),
    (["gg", "configs/rwd_touring_car.yaml"], "configs/tyres/racing_slick.yaml", "o.h5"),
    (["gg", "configs/rwd_touring_car.yaml"], "configs/diffs/plate.yaml", "o.h5"),
    (["gg", "configs/rwd_touring_car.yaml", "--diff", "configs/diffs/open.yaml"],
     "configs/diffs/open.yaml", "o.h5"),
    (["gg", "configs/tir_car.yaml"], "configs/tyres/sample.tir", "o.h5"),
    (["gg", "configs/rwd_touring_car.yaml", "--grid", "0.5"], "configs/rwd_touring_car.yaml",
     "o.h5"),
    (["gg", "configs/rwd_touring_car.yaml", "configs/diffs/open.yaml", "--phases"],
     "configs/diffs/open.yaml", "o.h5"),
    (["diff-map", "configs/diffs/plate.yaml"], "configs/diffs/plate.yaml", "o.h5"),
    (["diff-map", "configs/rwd_touring_car.yaml"], "configs/diffs/plate.yaml", "o.h5"),
    (["lap", "tracks/bend_90.yaml"], "tracks/bend_90.yaml", "o.h5"),
    (["lap", "tracks/bend_90.yaml"], "configs/rwd_touring_car.yaml", "o.h5"),
    (["lap", "tracks/bend_90.yaml"], "tracks/sources/bend_90.yaml", "o.h5"),
    (["lap", "tracks/bend_90.yaml", "--method", "transient"], "tracks/bend_90.yaml", "o.h5"),
    (["lap", "tracks/brands_hatch.yaml"], "tracks/data/BrandsHatch.csv", "o.h5"),
    (["sim", "tracks/manoeuvres/skid_pan.yaml"], "tracks/manoeuvres/skid_pan.yaml", "o.h5"),
    (["sweep", "configs/sweeps/small_example.yaml"], "configs/sweeps/small_example.yaml",
     "o.h5"),
    (["fit-passive", "in.h5"], "in.h5", "o.yaml"),
]


@pytest.mark.parametrize("kind", ["sym", "hard"])
@pytest.mark.parametrize(("args", "target", "name"), INPUT_CASES,
                         ids=[f"{a[0]}-{Path(t).name}-{i}" for i, (a, t, _) in
                              enumerate(INPUT_CASES)])
def test_output_that_is_an_input_is_refused(args, target, name, kind, tree):
    out = _link(kind, tree / target, tree / name)
    try:
        before = _snapshot(tree)
        result = _run([*args, "-o", name], tree)
        assert result.exit_code == 2, result.output
        line = _one_error_line(result)
        assert "-o/--output" in line and "is an input of this run" in line, line
        assert _snapshot(tree) == before
    finally:
        out.unlink()


def test_fit_output_whose_hdf5_would_overwrite_the_input(tree):
    """``fit-passive in.h5 -o in.yaml`` would write its HDF5 to in.h5, the input."""
    before = _snapshot(tree)
    result = _run(["fit-passive", "in.h5", "-o", "in.yaml"], tree)
    assert result.exit_code == 2, result.output
    line = _one_error_line(result)
    assert "in.h5" in line and "is an input of this run" in line, line
    assert _snapshot(tree) == before


# --------------------------------------------------------------------------------------------
# a full disk while the results are written
# --------------------------------------------------------------------------------------------
def _enospc(path="") -> OSError:
    return OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))


@pytest.fixture
def old_result(tmp_path):
    """out.h5 and out.png of an earlier run (known bytes) beside a stray file."""
    (tmp_path / "out.h5").write_bytes(b"old hdf5 result")
    (tmp_path / "out.png").write_bytes(b"old png figure")
    (tmp_path / "notes.txt").write_text("unrelated\n")
    return tmp_path


def _assert_untouched(d: Path, before: dict[str, str]) -> None:
    assert _snapshot(d) == before
    assert not [p for p in d.iterdir() if ".tmp" in p.name]


def test_enospc_in_the_hdf5_writer(old_result, monkeypatch):
    import h5py

    real = h5py.File

    def full(name, mode="r", *a, **k):
        if mode != "r":
            raise _enospc(name)
        return real(name, mode, *a, **k)

    monkeypatch.setattr(h5py, "File", full)
    before = _snapshot(old_result)
    result = _run(["diff-map", CONFIGS / "diffs" / "plate.yaml", "-o", "out.h5"], old_result)
    assert result.exit_code == 1, result.output
    assert _one_error_line(result) == "error: cannot write out.h5: No space left on device"
    _assert_untouched(old_result, before)


def test_enospc_in_the_png_after_the_hdf5(old_result, monkeypatch):
    """The HDF5 is complete (as a temporary) when the PNG fails: neither file is replaced."""
    from matplotlib.figure import Figure

    def full(self, fname, *a, **k):
        Path(fname).write_bytes(b"half a png")
        raise _enospc(fname)

    monkeypatch.setattr(Figure, "savefig", full)
    before = _snapshot(old_result)
    result = _run(["diff-map", CONFIGS / "diffs" / "plate.yaml", "-o", "out.h5"], old_result)
    assert result.exit_code == 1, result.output
    assert _one_error_line(result) == "error: cannot write out.png: No space left on device"
    _assert_untouched(old_result, before)


def test_failed_rename_puts_the_renamed_files_back(old_result, monkeypatch):
    """The second rename of the set fails: the first file, already renamed, gets its old
    content back, so the pair on disk is the old pair."""
    real = os.replace
    calls = []

    def flaky(src, dst, *a, **k):
        calls.append(Path(dst).name)
        if len(calls) == 2:
            raise _enospc(dst)
        return real(src, dst, *a, **k)

    monkeypatch.setattr(os, "replace", flaky)
    before = _snapshot(old_result)
    result = _run(["diff-map", CONFIGS / "diffs" / "plate.yaml", "-o", "out.h5"], old_result)
    assert result.exit_code == 1, result.output
    assert _one_error_line(result) == "error: cannot write out.png: No space left on device"
    assert calls[:2] == ["out.h5", "out.png"] and len(calls) == 3  # the third restores out.h5
    _assert_untouched(old_result, before)


def test_enospc_with_no_earlier_result_leaves_nothing(tmp_path, monkeypatch):
    import h5py

    def full(name, mode="r", *a, **k):
        raise _enospc(name)

    monkeypatch.setattr(h5py, "File", full)
    result = _run(["diff-map", CONFIGS / "diffs" / "plate.yaml", "-o", "sub/out.h5"], tmp_path)
    assert result.exit_code == 1, result.output
    assert _one_error_line(result) == "error: cannot write sub/out.h5: No space left on device"
    assert not [p for p in tmp_path.rglob("*") if p.is_file()]


def test_valid_run_writes_the_whole_set(old_result):
    """The same command without a fault replaces both files and leaves no temporary."""
    before = _snapshot(old_result)
    result = _run(["diff-map", CONFIGS / "diffs" / "plate.yaml", "-o", "out.h5"], old_result)
    assert result.exit_code == 0, result.output
    after = _snapshot(old_result)
    assert after["out.h5"] != before["out.h5"] and after["out.png"] != before["out.png"]
    assert after["notes.txt"] == before["notes.txt"]
    assert (old_result / "out.h5").read_bytes()[:8] == b"\x89HDF\r\n\x1a\n"
    assert not [p for p in old_result.iterdir() if ".tmp" in p.name]


# --------------------------------------------------------------------------------------------
# a sweep that cannot reach its scheduler
# --------------------------------------------------------------------------------------------
def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_unreachable_scheduler_writes_no_file(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    import lsd_ocp.sweeps.run as sweep_run

    monkeypatch.setattr(sweep_run, "SCHEDULER_TIMEOUT", "1s")
    address = f"tcp://127.0.0.1:{_closed_port()}"
    result = _run(["sweep", CONFIGS / "sweeps" / "small_example.yaml", "--scheduler", address,
                   "-o", "s.h5"], tmp_path)
    assert result.exit_code == 2, result.output
    line = _one_error_line(result)
    assert "cannot reach the Dask scheduler" in line and address in line, line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("value", ["nonsense", "", " ", "tcp://127.0.0.1", "tcp://h:0",
                                   "tcp://h:65536", "tcp://h:99999", "tcp://h:-1", "tcp://h:1e3",
                                   "tcp://h:nan", "127.0.0.1:8786", "tcp://[::1]:8786x",
                                   "tcp://h:8786/extra"])
def test_bad_scheduler_address_exits_2_at_once(value, tmp_path):
    """Dask itself would wait for its timeout, or end in a traceback after 60 s."""
    t0 = time.perf_counter()
    result = _run(["sweep", CONFIGS / "sweeps" / "small_example.yaml", "--scheduler", value,
                   "-o", "s.h5"], tmp_path)
    assert result.exit_code == 2, result.output
    assert "--scheduler" in _one_error_line(result)
    assert time.perf_counter() - t0 < 5.0
    assert list(tmp_path.iterdir()) == []


def test_scheduler_address_of_the_sweep_file_is_checked_too(tmp_path):
    text = (CONFIGS / "sweeps" / "small_example.yaml").read_text()
    sweep = tmp_path / "sw.yaml"
    sweep.write_text(text.replace("base: ../rwd_touring_car.yaml", f"base: {CAR}")
                     + "scheduler: tcp://nowhere\n")
    before = _snapshot(tmp_path)
    result = _run(["sweep", sweep, "-o", "s.h5"], tmp_path)
    assert result.exit_code == 2, result.output
    line = _one_error_line(result)
    assert "sw.yaml" in line and "scheduler" in line, line
    assert _snapshot(tmp_path) == before


# --------------------------------------------------------------------------------------------
# Ctrl-C during IPOPT solves (a real process and a real SIGINT)
# --------------------------------------------------------------------------------------------
def _cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _interrupt(args: list[str], cwd: Path, cpu_after: float, after_line: str = ""):
    """Start ``lsd-ocp ARGS``; once it has printed a stderr line containing ``after_line``
    (if given) and then used ``cpu_after`` more CPU seconds (past imports, loading and the
    model build, so inside the solves), send one SIGINT and wait.

    Returns the completed process (stderr without the progress lines seen before the signal)
    and the seconds from the signal to its end."""
    import threading

    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}
    p = subprocess.Popen([sys.executable, "-m", "lsd_ocp.cli", *args], cwd=cwd, env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(iter(p.stderr.readline, "")),
                              daemon=True)
    reader.start()
    try:
        t0 = time.monotonic()
        while after_line and p.poll() is None and not any(after_line in ln for ln in lines):
            assert time.monotonic() - t0 < 180, "the run never got going"
            time.sleep(0.05)
        seen = len(lines)
        cpu0 = _cpu_seconds(p.pid)
        while p.poll() is None and _cpu_seconds(p.pid) < cpu0 + cpu_after:
            assert time.monotonic() - t0 < 180, "the run never got going"
            time.sleep(0.05)
        assert p.poll() is None, "the run ended before it could be interrupted"
        p.send_signal(signal.SIGINT)
        t_sig = time.monotonic()
        out = p.stdout.read()
        p.wait(timeout=15)
        dt = time.monotonic() - t_sig
        reader.join(timeout=5)
        return subprocess.CompletedProcess(p.args, p.returncode, out, "".join(lines[seen:])), dt
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()


def test_one_sigint_stops_gg_during_ipopt(tmp_path):
    """Exit 130 within seconds, one line, no traceback, the old OUT.h5 byte-identical."""
    old = b"the result of an earlier run"
    (tmp_path / "OUT.h5").write_bytes(old)
    # 9 speeds take ~10 CPU seconds to solve; imports, loading and the build take ~1.2 s
    speeds = ",".join(str(v) for v in range(20, 61, 5))
    res, dt = _interrupt(["gg", str(CAR), "--speeds", speeds, "-o", "OUT.h5"], tmp_path, 3.0)
    assert res.returncode == 130, (res.stdout, res.stderr)
    assert dt < 5.0
    assert res.stderr.strip().splitlines() == [
        "interrupted; no partial result file was left behind"], res.stderr
    assert "Traceback" not in res.stdout + res.stderr
    assert (tmp_path / "OUT.h5").read_bytes() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["OUT.h5"]


def test_bare_command_still_shows_the_help_page(tmp_path):
    """One-line usage errors do not swallow the help page of a bare ``lsd-ocp``."""
    result = _run([], tmp_path)
    assert "Usage:" in result.output and "sweep" in result.output
    assert not result.output.startswith("error:")


def test_one_sigint_stops_a_transient_lap_during_ipopt(tmp_path):
    """The same for the Chapter 7 OCP (:func:`lsd_ocp.ocp.solve.solve`): a 2 m mesh of the
    90-degree bend, evaluated without a compiler, interrupted inside its IPOPT solve."""
    track = tmp_path / "bend.yaml"
    track.write_text(f"name: bend_90\nvehicle: {CAR}\nmethod: transient\n"
                     f"source: {ROOT / 'tracks' / 'sources' / 'bend_90.yaml'}\n"
                     "transient: {step: 2.0, mesh_sequence: [], derivatives: virtual}\n")
    old = b"an earlier lap"
    (tmp_path / "OUT.h5").write_bytes(old)
    (tmp_path / "OUT_map.png").write_bytes(old)
    res, dt = _interrupt(["lap", str(track), "--diff", "open", "-o", "OUT.h5"], tmp_path,
                         6.0, after_line="NLP of")
    assert res.returncode == 130, (res.stdout, res.stderr)
    assert dt < 5.0
    assert res.stderr.strip().splitlines() == [
        "interrupted; no partial result file was left behind"], res.stderr
    assert "Traceback" not in res.stdout + res.stderr
    assert (tmp_path / "OUT.h5").read_bytes() == old
    assert (tmp_path / "OUT_map.png").read_bytes() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["OUT.h5", "OUT_map.png", "bend.yaml"]
