"""Red-team fuzz of car, differential and tyre configs, .tir files and CLI file options
(issue 15): classes of bad input that slipped through the first fuzz sets, each generated over
every place it can occur in the shipped inputs, not listed by hand.

Every bad input must give exit 2, exactly one ``error:`` line naming the file and the key,
no traceback, and nothing written.  A legitimate MF 6.1 / 6.2 ``.tir`` file, written the ways
real tools write them, must load and give the forces its coefficients imply (Eq 4.E9-4.E15).
"""

from __future__ import annotations

import copy
import itertools
import shutil
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from lsd_ocp.cli import main

REPO = Path(__file__).resolve().parents[1]
CONFIGS = REPO / "configs"
CAR = CONFIGS / "rwd_touring_car.yaml"
TIR = REPO / "tests" / "data" / "tyres" / "mf_185_80R14.tir"
HUGE = "1" + "0" * 400  # an integer no float holds


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    """A copy of configs/ to write variants into."""
    root = tmp_path_factory.mktemp("redteam")
    shutil.copytree(CONFIGS, root / "configs")
    return root / "configs"


def _snapshot(root: Path) -> dict[Path, tuple[int, int]]:
    return {p: (p.stat().st_mtime_ns, p.stat().st_size) for p in root.rglob("*") if p.is_file()}


def run_bad(args: list, root: Path, *names: str) -> str:
    """Run the CLI on a bad input: exit 2, one ``error:`` line containing every one of
    ``names`` (file and key), no traceback, no file written under ``root``."""
    before = _snapshot(root)
    result = CliRunner().invoke(main, [str(a) for a in args])
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    errors = [ln for ln in result.stderr.splitlines() if ln.startswith("error:")]
    assert result.exit_code == 2, (args, result.stderr)
    assert len(errors) == 1, result.stderr
    assert "Traceback" not in result.output + result.stderr
    for name in names:
        assert name in errors[0], (name, errors[0])
    assert _snapshot(root) == before
    return errors[0]


def _leaves(d, pre=()):
    """(key path, value) of every scalar and every list of scalars in a YAML tree."""
    if isinstance(d, dict):
        for k, v in d.items():
            yield from _leaves(v, (*pre, k))
    elif isinstance(d, list) and d and all(not isinstance(x, dict | list) for x in d):
        yield pre, d
        for i, v in enumerate(d):
            yield (*pre, i), v
    elif not isinstance(d, list):
        yield pre, d


def _set(d, path, value):
    d = copy.deepcopy(d)
    cur = d
    for p in path[:-1]:
        cur = cur[p]
    cur[path[-1]] = value
    return d


def _write(path: Path, data, raw: str | None = None) -> Path:
    """Write ``data`` as YAML; the string ``@RAW@`` is replaced by ``raw`` verbatim."""
    text = yaml.safe_dump(data, sort_keys=False)
    if raw is not None:
        text = text.replace("'@RAW@'", raw).replace("@RAW@", raw)
    path.write_text(text)
    return path


def _numeric_leaves(path: Path):
    data = yaml.safe_load(path.read_text())
    return data, [
        (p, v) for p, v in _leaves(data)
        if isinstance(v, int | float) and not isinstance(v, bool)
    ]  # fmt: skip


SHIPPED = [
    CAR,
    *sorted((CONFIGS / "diffs").glob("*.yaml")),
    CONFIGS / "tyres" / "racing_slick.yaml",
]


def _cases(raw_values):
    out = []
    for src in SHIPPED:
        _, leaves = _numeric_leaves(src)
        out += [(src, p, raw) for p, _ in leaves for raw in raw_values]
    return out


def _key_of(path) -> str:
    return next(str(p) for p in reversed(path) if isinstance(p, str))


# ---------------------------------------------------------------------------------------------
# numbers a YAML reader turns into something no float is


@pytest.mark.parametrize(
    "src,path,raw", _cases([HUGE, "-" + HUGE, "1:30"]),
    ids=lambda v: v.name if isinstance(v, Path) else (str(v)[:8] if not isinstance(v, tuple)
                                                       else ".".join(map(str, v))),
)  # fmt: skip
def test_every_number_as_huge_integer_or_base60(work, src, path, raw):
    """A 400-digit integer (was an OverflowError traceback in integer fields) and a YAML 1.1
    base-60 number (``1:30`` silently read as 90) in every numeric key of the shipped car,
    differentials and tyre."""
    data = yaml.safe_load(src.read_text())
    target = work / src.relative_to(CONFIGS).parent / f"fuzz_{src.name}"
    _write(target, _set(data, path, "@RAW@"), raw)
    run_bad(["check", target], work.parent, target.name, _key_of(path))


@pytest.mark.parametrize("src", SHIPPED, ids=lambda p: p.name)
def test_unknown_tag_names_its_key(work, src):
    data, leaves = _numeric_leaves(src)
    for path, _ in leaves[:: max(1, len(leaves) // 6)]:
        target = work / src.relative_to(CONFIGS).parent / f"tag_{src.name}"
        _write(target, _set(data, path, "@RAW@"), "!!python/object:os.system x")
        run_bad(["check", target], work.parent, target.name, _key_of(path), "invalid YAML")


# ---------------------------------------------------------------------------------------------
# one mistake, one line


def _sections(data):
    return [k for k, v in data.items() if isinstance(v, dict)] + ["tyre", "differential"]


@pytest.mark.parametrize(
    "other",
    [REPO / "tracks" / "bend_90.yaml", REPO / "tracks" / "manoeuvres" / "skid_pan.yaml",
     CONFIGS / "sweeps" / "small_example.yaml", CAR, CONFIGS / "diffs" / "vc.yaml",
     CONFIGS / "tyres" / "racing_slick.yaml"],
    ids=lambda p: p.name,
)  # fmt: skip
def test_section_given_a_whole_file_of_another_kind(work, other):
    """Every section of the car given as the path of a shipped file of another kind: one line
    naming the section and the file (was one 'unknown key' line per key of that file)."""
    car = yaml.safe_load(CAR.read_text())
    for sec in _sections(car):
        if (sec, other.name) in (("tyre", "racing_slick.yaml"), ("differential", "vc.yaml")):
            continue  # the right kind
        target = _write(work / "kind_car.yaml", _set(car, (sec,), str(other)))
        run_bad(["check", target], work.parent, target.name, sec, other.name)


def test_several_unknown_keys_of_one_mapping_are_one_line(work):
    car = yaml.safe_load(CAR.read_text())
    for sec in [k for k, v in car.items() if isinstance(v, dict)]:
        extra = {**car[sec], "zz_one": 1, "zz_two": 2, "zz_three": 3}
        target = _write(work / "unknown_car.yaml", _set(car, (sec,), extra))
        line = run_bad(["check", target], work.parent, target.name, sec, "zz_one", "zz_three")
        assert "3 unknown keys" in line


@pytest.mark.parametrize("key", ["1", "true", "~", "1.5", "2020-01-01"])
def test_keys_that_yaml_reads_as_other_types(work, key):
    """A key YAML reads as a number, boolean, null or date, in every mapping of the car (was
    'vehicle[1]: Keys should be strings', as if a list element were wrong)."""
    car = yaml.safe_load(CAR.read_text())
    maps = [(), *[p[:-1] for p, _ in _leaves(car) if len(p) > 1 and isinstance(p[-1], str)]]
    for prefix in dict.fromkeys(maps):
        target = _write(work / "key_car.yaml", _set(car, (*prefix, "@RAW@"), 3) if prefix else
                        {**car, "@RAW@": 3}, key)  # fmt: skip
        run_bad(["check", target], work.parent, target.name, f"the key '{key}'")


def _diff_types():
    out = {}
    for p in sorted((CONFIGS / "diffs").glob("*.yaml")):
        d = yaml.safe_load(p.read_text())
        out.setdefault(d["type"], {k: v for k, v in d.items() if k not in ("name", "description")})
    return out


@pytest.mark.parametrize("kind", sorted(_diff_types()))
def test_diff_type_with_the_keys_of_another_type(work, kind):
    """``type: A`` with every key of a shipped type-B differential: the unknown keys are one
    line, naming them and the type they belong to; missing keys at most one more."""
    types = _diff_types()
    for other, fields in types.items():
        foreign = set(fields) - set(types[kind]) - {"type"}
        if other == kind or not foreign:
            continue
        target = _write(work / "diffs" / "mixed.yaml", {**fields, "type": kind})
        result = CliRunner().invoke(main, ["check", str(target)])
        errors = [ln for ln in result.stderr.splitlines() if ln.startswith("error:")]
        assert result.exit_code == 2 and "Traceback" not in result.stderr
        unknown = [ln for ln in errors if "unknown key" in ln]
        missing = [ln for ln in errors if "missing" in ln]
        assert (
            len(unknown) <= 1 and len(missing) <= 1 and len(errors) == len(unknown) + len(missing)
        ), errors
        assert all("mixed.yaml" in ln for ln in errors)
        if len(foreign) > 1:
            assert unknown and "(keys of `type: " in unknown[0], errors


@pytest.mark.parametrize("src", SHIPPED, ids=lambda p: p.name)
def test_every_element_of_a_list_wrong_is_one_line(work, src):
    data = yaml.safe_load(src.read_text())
    lists = [(p, v) for p, v in _leaves(data) if isinstance(v, list) and len(v) > 1]
    for path, values in lists:
        target = work / src.relative_to(CONFIGS).parent / f"list_{src.name}"
        _write(target, _set(data, path, [str(v) + " units" for v in values]))
        line = run_bad(["check", target], work.parent, target.name, _key_of(path))
        assert f"the first of {len(values)} elements" in line


def test_torque_curve_of_one_point_is_one_line(work):
    car = yaml.safe_load(CAR.read_text())
    tc = ("drivetrain", "engine", "torque_curve")
    for n in (0, 1, 2):
        curve = {"speed_rpm": [1000.0 * (i + 1) for i in range(n)], "torque": [200.0] * n}
        target = _write(work / "tc_car.yaml", _set(car, tc, curve))
        run_bad(["check", target], work.parent, target.name, "torque_curve", "at least 3 points")


@pytest.mark.parametrize(
    "content",
    ["", "- 1\n- 2\n", "just text\n", b"\x89PNG\r\n\x1a\n\x00\x00"],
    ids=["empty", "list", "scalar", "png"],
)
def test_bad_referenced_file_names_the_key_that_references_it(work, content):
    car = yaml.safe_load(CAR.read_text())
    ref = work / "bad_ref.yaml"
    if isinstance(content, bytes):
        ref.write_bytes(content)
    else:
        ref.write_text(content)
    for sec in _sections(car):
        target = _write(work / "ref_car.yaml", _set(car, (sec,), "bad_ref.yaml"))
        run_bad(["check", target], work.parent, target.name, sec, "bad_ref.yaml")


# ---------------------------------------------------------------------------------------------
# .tir files


def mf61_text() -> str:
    """A realistic MF 6.1 property file built from the PAC2002 van tyre: FITTYP = 61, the
    [UNITS] MASS and [INERTIA] MASS that MF 6.x files both carry, [OPERATING_CONDITIONS],
    [INFLATION_PRESSURE_RANGE], and MF 6.1's pressure terms (PPX*, PPY*) and QSY* keys."""
    text = TIR.read_text(encoding="latin-1")
    lines = []
    for line in text.splitlines():
        key = line.split("=")[0].strip().upper()
        if key == "PROPERTY_FILE_FORMAT":
            line = "PROPERTY_FILE_FORMAT     = 'USER'\nFITTYP                   = 61"
        elif key == "FITTYP":
            continue
        lines.append(line)
    extra = """
[INERTIA]
MASS                     = 9.3
IXX                      = 0.391
[OPERATING_CONDITIONS]
INFLPRES                 = 220000
NOMPRES                  = 220000
[INFLATION_PRESSURE_RANGE]
PRESMIN                  = 10000
PRESMAX                  = 1000000
[MF61_PRESSURE]
PPX1                     = -0.3485
PPX2                     = 0.37824
PPX3                     = -0.09603
PPX4                     = 0.06518
RBX3                     = 0
PPY1                     = -0.6255
PPY2                     = -0.06523
PPY3                     = -0.16666
PPY4                     = 0.2811
PPY5                     = 0
QSY1                     = 0.00702
QSY2                     = 0
"""
    out = "\n".join(lines) + "\n" + extra
    if "MASS" not in out.split("[UNITS]")[1].split("[")[0]:
        out = out.replace("[UNITS]", "[UNITS]\nMASS                     = 'kg'", 1)
    return out


def _variants(text: str) -> dict[str, str]:
    return {
        "mf61": text,
        "mf62": text.replace("FITTYP                   = 61", "FITTYP                   = 62"),
        "crlf": text.replace("\n", "\r\n"),
        "tabs": text.replace("                   = ", "\t=\t"),
        "lower_case_keys": "\n".join(
            ln.lower() if "=" in ln and "'" not in ln else ln for ln in text.splitlines()
        ),
        "bang_comments": text.replace("$", "!"),
        "double_quotes": text.replace("'", '"'),
        "format_mf61": text.replace("'USER'", "'MF_61'"),
    }


def test_mf61_file_loads_and_gives_its_forces(work):
    """Every variant loads without error and without a truncation/assumption warning, and gives
    the same pure-slip peaks; the peak mu_x at FNOMIN is PDX1 * LMUX (4.E13 at dfz = dpi = 0,
    the sine's maximum 1, plus the small vertical shift S_Vx / Fz), Kx/Fz near PKX1 * LKX."""
    import warnings

    from lsd_ocp.config.tir import TirWarning, read_tir
    from lsd_ocp.config.tyre import MFTyreConfig
    from lsd_ocp.models.tyre import peak_values

    peaks = {}
    for name, text in _variants(mf61_text()).items():
        path = work / "tyres" / f"{name}.tir"
        path.write_text(text)
        with warnings.catch_warnings():
            warnings.simplefilter("error", TirWarning)
            data = read_tir(path)
        assert data.family == "MF61" and data.dpi == 0.0
        c = data.coefficients
        p = peak_values(MFTyreConfig(model="mf", tir=path), data.fnomin)
        peaks[name] = (p["mu_x"], p["mu_y"], p["Kx"])
        svx = (c["PVX1"]) * c["LVX"] * c["LMUX"]
        assert p["mu_x"] == pytest.approx(c["PDX1"] * c["LMUX"] + svx, rel=0.02)
        # 4.E15 at dfz = dpi = 0; the slope is taken at kappa = 0, S_Hx (PHX1) off the
        # curve's origin, where it is within 0.5 % of Kx
        assert p["Kx"] / data.fnomin == pytest.approx(c["PKX1"] * c["LKX"], rel=5e-3)
        assert 0.3 < p["mu_y"] < 2.0
        run = CliRunner().invoke(main, ["check", str(path)])
        assert run.exit_code == 0, run.stderr
    first = next(iter(peaks.values()))
    for name, values in peaks.items():
        assert values == pytest.approx(first, rel=1e-9), name


_META = {
    "NOMPRES": ["0", "-220000", "1e-300", "1e300", HUGE, "'high'"],
    "INFLPRES": ["0", "-5e5", "1e300", HUGE],
    "LONGVL": ["0", "-16.7", "1e300", "'fast'"],
    "TYRESIDE": ["'UP'", "3"],
}


def _replace_value(text: str, key: str, value: str) -> str:
    out, done = [], False
    for line in text.splitlines():
        if not done and line.split("=")[0].strip().upper() == key:
            line, done = f"{key} = {value}", True
        out.append(line)
    assert done, key
    return "\n".join(out) + "\n"


@pytest.mark.parametrize(
    "key,value", [(k, v) for k, vs in _META.items() for v in vs], ids=lambda v: str(v)[:10]
)
def test_tir_metadata_is_checked(work, key, value):
    """Metadata the reader uses (dpi divides by NOMPRES: a 1e-300 one was an OverflowError
    traceback; a negative LONGVL or a TYRESIDE of 3 passed)."""
    path = work / "tyres" / "meta.tir"
    path.write_text(_replace_value(mf61_text(), key, value))
    run_bad(["check", path], work.parent, "meta.tir", key)
    car = _write(work / "meta_car.yaml", {**yaml.safe_load(CAR.read_text()), "tyre": str(path)})
    run_bad(["check", car], work.parent, "meta.tir", key)


def test_every_tir_number_as_huge_integer(work):
    """A 400-digit integer in each numeric line of the file (was an OverflowError traceback)."""
    text = mf61_text()
    keys = []
    for line in text.splitlines():
        name, eq, value = line.partition("=")
        value = value.split("$")[0].strip()
        if eq and value and value[0] not in "'\"" and name.strip():
            keys.append(name.strip().upper())
    assert len(keys) > 100
    for key in keys:
        path = work / "tyres" / "huge.tir"
        path.write_text(_replace_value(text, key, HUGE))
        result = CliRunner().invoke(main, ["check", str(path)])
        if result.exit_code == 0:  # a name the reader does not use (IXX, PRESMAX, ...)
            continue
        errors = [ln for ln in result.stderr.splitlines() if ln.startswith("error:")]
        assert result.exit_code == 2 and len(errors) == 1 and "Traceback" not in result.stderr
        assert "huge.tir" in errors[0] and key in errors[0], errors[0]


@pytest.mark.parametrize("key,value", [("PDX2", "-0.6"), ("PDX2", "1.5"), ("PDY2", "-1"),
                                       ("PDY2", "0.95")])  # fmt: skip
def test_tir_peak_friction_stays_positive_over_the_loads(work, key, value):
    """(PDX1 + PDX2 dfz) and (PDY1 + PDY2 dfz) (4.E13, 4.E23) at 0 and 3 x FNOMIN: a PDX2 that
    makes the friction negative there passed and gave negative grip at high load; the real
    files (PDX2 -0.08..-0.16, PDY2 -0.18) keep it positive."""
    from lsd_ocp.config.tir import read_tir

    text = mf61_text()
    data = read_tir(TIR)
    c = data.coefficients
    d1 = c["PDX1" if key == "PDX2" else "PDY1"]
    assert min(d1 - c[key], d1 + 2 * c[key]) > 0.0  # the shipped value passes
    v = float(value)
    assert min(d1 - v, d1 + 2 * v) <= 0.0  # the test value does not
    path = work / "tyres" / "mu.tir"
    path.write_text(_replace_value(text, key, value))
    run_bad(["check", path], work.parent, "mu.tir", key, "must stay positive")


def test_name_in_two_sections(work):
    """A name the reader does not use may recur in another section (MASS in [UNITS] and
    [INERTIA]); one it uses (PCX1) may not, and neither may any name twice in one section."""
    text = mf61_text()
    (work / "tyres" / "dup_ok.tir").write_text(text + "[EXTRA]\nIXX = 1.0\n")
    assert CliRunner().invoke(main, ["check", str(work / "tyres" / "dup_ok.tir")]).exit_code == 0
    bad = work / "tyres" / "dup.tir"
    bad.write_text(text + "[EXTRA]\nPCX1 = 1.0\n")
    run_bad(["check", bad], work.parent, "dup.tir", "PCX1 given twice")
    bad.write_text(text.replace("IXX                      = 0.391", "IXX = 0.391\nIXX = 0.4"))
    run_bad(["check", bad], work.parent, "dup.tir", "IXX given twice")


# ---------------------------------------------------------------------------------------------
# file names on the command line

_NAMES = ["", "   ", "a\x00b.yaml", "n" * 300 + ".yaml"]
_COMMANDS = [
    ["check", "{}"],
    ["diff-map", "{}"],
    ["gg", "{}", "--speeds", "20"],
    ["gg", str(CAR), "--diff", "{}", "--speeds", "20"],
    ["lap", "{}"],
    ["lap", str(REPO / "tracks" / "bend_90.yaml"), "--diff", "{}"],
    ["sim", "{}"],
    ["sweep", "{}"],
    ["fit-passive", "{}"],
    ["gg", str(CAR), "--speeds", "20", "-o", "{}"],
    ["diff-map", str(CONFIGS / "diffs" / "plate.yaml"), "-o", "{}"],
]


@pytest.mark.parametrize("name", _NAMES, ids=["empty", "blank", "nul", "long"])
@pytest.mark.parametrize("command", _COMMANDS, ids=lambda c: " ".join(c[:1] + c[2:3]))
def test_file_names_that_cannot_name_a_file(tmp_path, monkeypatch, command, name):
    """Every file argument and option: an empty or blank name, a NUL byte (-o with one was a
    ValueError traceback) or a 300-byte name (-o: exit 1 after the whole run) is one usage line
    before any work."""
    monkeypatch.chdir(tmp_path)
    args = [a.replace("{}", name) if a == "{}" else a for a in command]
    line = run_bad(args, tmp_path)
    option = next((a for a, b in itertools.pairwise(args) if b == name), None)
    if option and option.startswith("-"):
        assert option in line, line
    assert not list(tmp_path.iterdir())


def test_shipped_inputs_still_check(work):
    """The valid shipped configs and .tir files still load (the fixes change no valid input)."""
    for path in [*SHIPPED, CONFIGS / "fwd_touring_car.yaml", *sorted(TIR.parent.glob("*.tir")),
                 CONFIGS / "tyres" / "sample.tir"]:  # fmt: skip
        result = CliRunner().invoke(main, ["check", str(path)])
        assert result.exit_code == 0, (path, result.stderr)
        assert "error:" not in result.stderr
