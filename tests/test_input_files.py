"""Files that are not sane input get one line, exit 2, no traceback and nothing written.

Issue 15, items 3, 4 and 8.  The bad files are generated here: bytes that are not UTF-8 text,
YAML that is not a sane config (collection keys, deep nesting, alias bombs, duplicate keys,
oversized files) at several depths and in embedded files, ``.tir`` files of the real tyres in
tests/data/tyres mutated one rule at a time or truncated, and every command given the wrong
kind of file.  Everything runs in-process (the loader, or click's CliRunner on the CLI).
"""

from __future__ import annotations

import contextlib
import os
import random
import re
import shutil
import time
import warnings
from pathlib import Path

import pytest
from click.testing import CliRunner
from conftest import CONFIGS, ROOT, TEST_DATA

from lsd_ocp.cli import main
from lsd_ocp.config import load_car
from lsd_ocp.config import loader as L
from lsd_ocp.config import tir as T
from lsd_ocp.errors import ConfigError

CAR = CONFIGS / "rwd_touring_car.yaml"
TRACK = ROOT / "tracks" / "bend_90.yaml"
DIFF = CONFIGS / "diffs" / "plate.yaml"
TYRE = CONFIGS / "tyres" / "racing_slick.yaml"
MANOEUVRE = ROOT / "tracks" / "manoeuvres" / "skid_pan.yaml"
SWEEP = CONFIGS / "sweeps" / "small_example.yaml"
SOURCE = ROOT / "tracks" / "sources" / "bend_90.yaml"
TIRS = [*sorted((TEST_DATA / "tyres").glob("*.tir")), CONFIGS / "tyres" / "sample.tir"]


def run(args, cwd: Path):
    """Run the CLI in ``cwd``; returns (exit code, error lines, warning lines, all output)."""
    with contextlib.chdir(cwd):
        res = CliRunner().invoke(main, [str(a) for a in args])
    out = res.output
    errors = [ln for ln in out.splitlines() if ln.startswith("error:")]
    warns = [ln for ln in out.splitlines() if ln.startswith("warning:")]
    assert "Traceback" not in out, out
    assert res.exception is None or isinstance(res.exception, SystemExit), repr(res.exception)
    return res.exit_code, errors, warns, out


def assert_one_line_error(args, cwd: Path, *needles: str) -> str:
    """Exit 2, exactly one line (an error line naming every needle), no file in ``cwd``."""
    before = set(os.listdir(cwd))
    code, errors, _, out = run(args, cwd)
    assert code == 2, out
    assert len(errors) == 1 and len(out.strip().splitlines()) == 1, out
    for n in needles:
        assert n in errors[0], (n, errors[0])
    assert set(os.listdir(cwd)) == before, "a file was written"
    return errors[0]


@pytest.fixture
def work(tmp_path) -> Path:
    """A copy of configs/ (the car with its tyre and differential files) and a clean cwd."""
    shutil.copytree(CONFIGS, tmp_path / "configs")
    (tmp_path / "cwd").mkdir()
    return tmp_path


# ---------------------------------------------------------------------------------------------
# item 4: not text, or not sane YAML


def _bad_bytes() -> dict[str, bytes]:
    rng = random.Random(15)
    car = CAR.read_text(encoding="utf-8")
    cases = {f"random_{i}": bytes(rng.randrange(256) for _ in range(400)) for i in range(6)}
    cases |= {
        "utf16_bom": car.encode("utf-16"),
        "utf16le_no_bom": car.encode("utf-16-le"),
        "utf16be_no_bom": car.encode("utf-16-be"),
        "utf32_bom": car.encode("utf-32"),
        "latin1_byte": car.replace("# m, front axle", "# m, vorderachse \u00e9").encode("latin-1"),
        "latin1_in_key": b"na\xefve: 1\n",
        "png": b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + bytes(range(256)),
        "hdf5": b"\x89HDF\r\n\x1a\n" + bytes(64),
        "pdf": b"%PDF-1.7\n%\xe2\xe3\xcf\xd3\n",
        "gzip": b"\x1f\x8b\x08\x00" + bytes(32),
        "nul_byte": car[:200].encode() + b"\x00" + car[200:].encode(),
        "control_char": b"name: a\x01b\n",
    }
    return cases


def _bad_yaml() -> dict[str, tuple[str, str]]:
    """name -> (text, a phrase the message must contain)."""
    bomb = ["a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    bomb += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, 12)]
    return {
        "list_key": ("[1, 2]: 3\n", "a list used as a key"),
        "map_key": ("? {a: 1}\n: 3\n", "a mapping used as a key"),
        "list_key_nested": ("vehicle:\n  brakes:\n    ? [a]\n    : 1\n", "vehicle.brakes"),
        "merge_key": ("base: &b {mass: 1}\nvehicle:\n  <<: *b\n", "merge keys"),
        "deep_flow": ("a: " + "[" * 3000 + "]" * 3000 + "\n", "nesting deeper"),
        "deep_block": ("".join(" " * i + "k:\n" for i in range(3000)), "nesting deeper"),
        "deep_map_flow": ("a: " + "{a: " * 3000 + "1" + "}" * 3000 + "\n", "nesting deeper"),
        "alias_bomb": ("\n".join(bomb) + "\n", "too many values"),
        "empty": ("", "empty"),
        "only_comments": ("# nothing here\n", "empty"),
        "top_list": ("- 1\n- 2\n", "mapping of keys at the top level"),
        "top_scalar": ("just some words\n", "mapping of keys at the top level"),
        "two_documents": ("a: 1\n---\nb: 2\n", "invalid YAML"),
        "unknown_tag": ("mass: !python/object 1\n", "invalid YAML"),
        "unclosed": ("vehicle: {mass: 1\n", "invalid YAML"),
        "tab_indent": ("vehicle:\n\tmass: 1\n", "invalid YAML"),
        "undefined_alias": ("mass: *nowhere\n", "invalid YAML"),
    }


BAD_BYTES = _bad_bytes()
BAD_YAML = _bad_yaml()


@pytest.mark.parametrize("name", sorted(BAD_BYTES))
def test_bytes_that_are_not_utf8_text(name, tmp_path):
    bad = tmp_path / f"{name}.yaml"
    bad.write_bytes(BAD_BYTES[name])
    with pytest.raises(ConfigError) as exc:
        L.load_data(bad)
    assert len(exc.value.messages) == 1 and f"{name}.yaml" in exc.value.messages[0]


@pytest.mark.parametrize("command", ["check", "gg", "lap", "sim", "sweep", "diff-map"])
@pytest.mark.parametrize(
    "name", ["random_0", "utf16_bom", "utf16le_no_bom", "latin1_byte", "png", "hdf5"]
)
def test_every_command_refuses_a_file_that_is_not_text(command, name, tmp_path):
    bad = tmp_path / f"{name}.yaml"
    bad.write_bytes(BAD_BYTES[name])
    (tmp_path / "cwd").mkdir()
    assert_one_line_error([command, bad], tmp_path / "cwd", f"{name}.yaml")


def test_messages_say_what_the_bytes_are(tmp_path):
    expect = {
        "utf16_bom": "UTF-16",
        "utf16le_no_bom": "UTF-16",
        "utf16be_no_bom": "UTF-16",
        "utf32_bom": "UTF-32",
        "png": "PNG image",
        "hdf5": "HDF5",
        "pdf": "PDF",
        "latin1_byte": "not UTF-8",
        "nul_byte": "NUL",
    }
    for name, phrase in expect.items():
        bad = tmp_path / f"{name}.yaml"
        bad.write_bytes(BAD_BYTES[name])
        with pytest.raises(ConfigError, match=phrase):
            L.read_yaml(bad)
    # the line of the Latin-1 byte is the line that holds it
    bad = tmp_path / "latin1_byte.yaml"
    line = next(i for i, ln in enumerate(bad.read_bytes().splitlines(), 1) if b"\xe9" in ln)
    with pytest.raises(ConfigError, match=rf"latin1_byte\.yaml:{line}: not UTF-8"):
        L.read_yaml(bad)
    # a UTF-8 byte-order mark is not an error: the file loads as without it
    car = CAR.read_bytes()
    bom = tmp_path / "bom.yaml"
    bom.write_bytes(b"\xef\xbb\xbf" + car)
    assert L.read_yaml(bom)[0] == L.read_yaml(CAR)[0]


@pytest.mark.parametrize("name", sorted(BAD_YAML))
def test_yaml_that_is_not_a_sane_config(name, tmp_path):
    text, phrase = BAD_YAML[name]
    bad = tmp_path / f"{name}.yaml"
    bad.write_text(text, encoding="utf-8")
    t0 = time.perf_counter()
    with pytest.raises(ConfigError) as exc:
        L.load_data(bad)
    assert time.perf_counter() - t0 < 5.0  # the bomb and the 3000 levels return at once
    assert len(exc.value.messages) == 1
    assert f"{name}.yaml" in exc.value.messages[0] and phrase in exc.value.messages[0]
    (tmp_path / "cwd").mkdir()
    assert_one_line_error(["check", bad], tmp_path / "cwd", f"{name}.yaml", phrase)


def test_alias_bomb_and_deep_nesting_return_at_once(tmp_path):
    for name in ("alias_bomb", "deep_flow", "deep_block"):
        bad = tmp_path / f"{name}.yaml"
        bad.write_text(BAD_YAML[name][0])
        t0 = time.perf_counter()
        with pytest.raises(ConfigError):
            L.read_yaml(bad)
        assert time.perf_counter() - t0 < 1.0, name
    # a few aliases (a legitimate use) still load, expanded
    ok = tmp_path / "aliases.yaml"
    ok.write_text("a: &r [1, 2, 3]\nb: *r\nc: {x: *r}\n")
    assert L.read_yaml(ok)[0] == {"a": [1, 2, 3], "b": [1, 2, 3], "c": {"x": [1, 2, 3]}}


def test_depth_limit_is_exact(tmp_path):
    """MAX_DEPTH levels load; one more is the error, on the line where it happens."""

    def nested(n: int) -> str:
        return "".join("  " * i + "k:\n" for i in range(n)) + "  " * n + "v: 1\n"

    ok = tmp_path / "ok.yaml"
    ok.write_text(nested(L.MAX_DEPTH - 1))
    data, _ = L.read_yaml(ok)
    depth = 0
    while isinstance(data, dict) and "k" in data:
        data, depth = data["k"], depth + 1
    assert depth == L.MAX_DEPTH - 1 and data == {"v": 1}
    bad = tmp_path / "bad.yaml"
    bad.write_text(nested(L.MAX_DEPTH))
    with pytest.raises(ConfigError, match=rf"bad\.yaml:{L.MAX_DEPTH + 1}: nesting deeper"):
        L.read_yaml(bad)


def test_size_and_node_limits(tmp_path, monkeypatch):
    big = tmp_path / "big.yaml"
    big.write_bytes(b"name: x\n" + b"# padding\n" * (L.MAX_BYTES // 10 + 1))
    assert big.stat().st_size > L.MAX_BYTES
    with pytest.raises(ConfigError, match=r"big\.yaml: file too large"):
        L.read_yaml(big)
    # the node limit counts values over every file of one load, aliases expanded
    monkeypatch.setattr(L, "MAX_NODES", 500)
    many = tmp_path / "many.yaml"
    many.write_text("speeds: [" + ", ".join(["1"] * 600) + "]\n")
    with pytest.raises(ConfigError, match=r"many\.yaml:1: too many values"):
        L.read_yaml(many)
    few = tmp_path / "few.yaml"
    few.write_text("speeds: [" + ", ".join(["1"] * 400) + "]\n")
    assert len(L.read_yaml(few)[0]["speeds"]) == 400
    parts = tmp_path / "parts.yaml"
    parts.write_text("".join(f"p{i}: few.yaml\n" for i in range(3)))
    with pytest.raises(ConfigError, match="too many values"):
        L.load_data(parts)  # 3 x 400 values across files


def _nth_key_line(text: str, key: str) -> int:
    return next(i for i, ln in enumerate(text.splitlines(), 1) if ln.strip().startswith(key))


# (file relative to the copied configs, key line to duplicate, key path in the message)
DUPLICATES = [
    ("rwd_touring_car.yaml", "name:", "name"),
    ("rwd_touring_car.yaml", "mass:", "vehicle.mass"),
    ("rwd_touring_car.yaml", "inertia:", "drivetrain.engine.inertia"),
    ("rwd_touring_car.yaml", "speed_rpm:", "drivetrain.engine.torque_curve.speed_rpm"),
    ("diffs/plate.yaml", "friction_faces:", "differential.friction_faces"),
    (
        "diffs/plate.yaml",
        "reference_slip_speed_rpm:",
        "differential.clutch_friction.reference_slip_speed_rpm",
    ),
    ("tyres/racing_slick.yaml", "pKy1:", "tyre.pKy1"),
]


@pytest.mark.parametrize(("rel", "key", "path"), DUPLICATES, ids=lambda v: str(v))
def test_duplicate_keys_name_the_key_and_both_lines(rel, key, path, work):
    f = work / "configs" / rel
    lines = f.read_text().splitlines()
    first = _nth_key_line(f.read_text(), key)
    lines.insert(first, lines[first - 1])  # the same key again on the next line
    f.write_text("\n".join(lines) + "\n")
    msg = assert_one_line_error(
        ["check", work / "configs" / "rwd_touring_car.yaml"], work / "cwd", "duplicate key"
    )
    shown = msg.removeprefix("error: ")
    assert shown.startswith(f"{Path(rel).name}:{first + 1}:") or f"/{rel}:{first + 1}:" in shown
    assert f"lines {first} and {first + 1}" in msg
    # the key path is relative to the file that holds it
    assert path.split(".", 1)[-1 if rel != "rwd_touring_car.yaml" else 0] in msg


@pytest.mark.parametrize("name", ["random_1", "utf16_bom", "latin1_in_key", "png", "nul_byte"])
@pytest.mark.parametrize("section", ["differential", "tyre"])
def test_embedded_files_are_checked_as_well(name, section, work):
    target = (
        work
        / "configs"
        / ("diffs/plate.yaml" if section == "differential" else "tyres/racing_slick.yaml")
    )
    target.write_bytes(BAD_BYTES[name])
    for command in ("check", "gg"):
        assert_one_line_error(
            [command, work / "configs" / "rwd_touring_car.yaml"], work / "cwd", target.name
        )


@pytest.mark.parametrize("name", ["alias_bomb", "deep_flow", "list_key", "empty", "top_list"])
def test_embedded_yaml_that_is_not_sane(name, work):
    target = work / "configs" / "diffs" / "plate.yaml"
    target.write_text(BAD_YAML[name][0])
    t0 = time.perf_counter()
    assert_one_line_error(
        ["check", work / "configs" / "rwd_touring_car.yaml"],
        work / "cwd",
        "plate.yaml",
        BAD_YAML[name][1],
    )
    assert time.perf_counter() - t0 < 5.0


def test_references_may_not_nest_without_end(tmp_path):
    for i in range(L.MAX_EMBED_DEPTH + 2):
        (tmp_path / f"f{i}.yaml").write_text(f"x: f{i + 1}.yaml\n")
    (tmp_path / f"f{L.MAX_EMBED_DEPTH + 2}.yaml").write_text("x: 1\n")
    with pytest.raises(ConfigError, match="more than 16 deep") as exc:
        L.load_data(tmp_path / "f0.yaml")
    assert len(exc.value.messages) == 1


def test_valid_files_load_as_before():
    """Every shipped YAML still loads, and equals a plain safe_load of each file's own text."""
    import yaml

    files = sorted(CONFIGS.rglob("*.yaml")) + sorted((ROOT / "tracks").rglob("*.yaml"))
    assert len(files) > 20
    for f in files:
        data, lines = L.read_yaml(f)
        assert data == yaml.safe_load(f.read_text()), f
        assert all(n >= 1 for n in lines.values())


# ---------------------------------------------------------------------------------------------
# item 8: the wrong kind of file

FILES = {
    "car": CAR,
    "track": TRACK,
    "differential": DIFF,
    "tyre": TYRE,
    "manoeuvre": MANOEUVRE,
    "sweep": SWEEP,
    "track source": SOURCE,
}
ACCEPTS = {
    "lap": {"track"},
    "gg": {"car"},
    "sim": {"manoeuvre"},
    "sweep": {"sweep"},
    "diff-map": {"differential", "car"},
}


@pytest.mark.parametrize("kind", sorted(FILES))
def test_detect_kind_of_every_shipped_file(kind):
    assert L.detect_kind(L.load_data(FILES[kind])[0]) == kind
    groups = {
        "car": CONFIGS.glob("*_car.yaml"),
        "differential": (CONFIGS / "diffs").glob("*"),
        "track": (ROOT / "tracks").glob("*.yaml"),
        "track source": (ROOT / "tracks" / "sources").glob("*.yaml"),
        "manoeuvre": (ROOT / "tracks" / "manoeuvres").glob("*.yaml"),
        "sweep": (CONFIGS / "sweeps").glob("*.yaml"),
    }
    for f in groups.get(kind, []):
        assert L.detect_kind(L.load_data(f)[0]) == kind, f


@pytest.mark.parametrize("command", sorted(ACCEPTS))
@pytest.mark.parametrize("kind", sorted(FILES))
def test_wrong_kind_of_file_is_one_line(command, kind, tmp_path):
    if kind in ACCEPTS[command]:
        return  # the right kind: covered by test_cli.py (it runs a solve)
    what = f"this is {'an' if kind[0] in 'aeiou' else 'a'} {kind} file; `{command}` takes"
    assert_one_line_error([command, FILES[kind]], tmp_path, FILES[kind].name, what)


@pytest.mark.parametrize("command", ["gg", "lap"])
@pytest.mark.parametrize("kind", ["car", "track", "manoeuvre", "sweep", "track source"])
def test_wrong_kind_given_to_diff(command, kind, tmp_path):
    first = CAR if command == "gg" else TRACK
    assert_one_line_error(
        [command, first, "--diff", FILES[kind]],
        tmp_path,
        FILES[kind].name,
        f"{kind} file; `--diff` takes a differential file",
    )


def test_check_on_a_differential_without_type(tmp_path):
    (tmp_path / "cwd").mkdir()
    for diff in sorted((CONFIGS / "diffs").glob("*.yaml")):
        text = "".join(ln for ln in diff.read_text().splitlines(True) if not ln.startswith("type:"))
        if not text.strip() or all(ln.startswith("#") for ln in text.splitlines()):
            continue  # open.yaml is nothing but its type
        bad = tmp_path / diff.name
        bad.write_text(text)
        for command in ("check", "diff-map"):
            assert_one_line_error(
                [command, bad],
                tmp_path / "cwd",
                diff.name,
                "looks like a differential file",
                "type:",
            )


def test_a_file_of_no_kind(tmp_path):
    bad = tmp_path / "what.yaml"
    bad.write_text("colour: blue\nsize: 3\n")
    assert L.detect_kind({"colour": "blue"}) is None
    (tmp_path / "cwd").mkdir()
    assert_one_line_error(["check", bad], tmp_path / "cwd", "what.yaml", "cannot tell")


# ---------------------------------------------------------------------------------------------
# item 3: .tir files are checked as tyres


def _line_of(text: str, key: str) -> int:
    pat = re.compile(rf"^\s*{key}\s*=", re.IGNORECASE)
    return next(i for i, ln in enumerate(text.splitlines(), 1) if pat.match(ln))


def _set(text: str, key: str, value: str) -> str:
    lines = text.splitlines()
    i = _line_of(text, key) - 1
    lines[i] = f"{key} = {value}   $ mutated"
    return "\n".join(lines) + "\n"


# key -> bad values (each one rule of config/tir.py RANGES, or a non-finite number)
TIR_MUTATIONS = {
    "FNOMIN": ["0", "-4000", "nan", "inf", "1e30", "1e999", "1e-9", "99"],
    "UNLOADED_RADIUS": ["0", "-0.3", "300", "0.001"],
    "PDX1": ["0", "-1.1", "1e30"],
    "PDY1": ["0", "-0.9", "nan"],
    "PKX1": ["0", "-20"],
    "PCX1": ["0"],
    "PCY1": ["0", "-1.3"],
    "PKY1": ["0", "1e30"],
    "PKY2": ["0", "1e-9", "-0.001"],
    "LMUX": ["0", "-1", "1000", "1e30"],
    "LMUY": ["0", "-1", "1000", "inf"],
    "LFZO": ["0"],
    "PEX1": ["1e30", "-inf"],
    "PHY1": ["NaN"],
}
TIR_CASES = [(p, k, v) for p in TIRS[:2] for k, vals in TIR_MUTATIONS.items() for v in vals]


@pytest.mark.parametrize(
    ("src", "key", "value"), TIR_CASES, ids=lambda v: v.name if isinstance(v, Path) else str(v)
)
def test_tir_rules_name_file_section_and_key(src, key, value, tmp_path):
    text = src.read_text(encoding="latin-1")
    bad = tmp_path / "bad.tir"
    bad.write_text(_set(text, key, value))
    line = _line_of(text, key)
    with pytest.raises(T.TirError) as exc:
        T.read_tir(bad)
    msg = str(exc.value)
    assert re.match(rf"^.*bad\.tir:{line}: \[[A-Z_]+\] {key}: expected ", msg), msg
    assert msg.count("bad.tir") == 1
    # the same through the CLI: the .tir alone, and the .tir as a car's tyre
    code, errors, _, out = run(["check", bad], tmp_path)
    assert code == 2 and len(errors) == 1 and f"{key}: expected" in errors[0], out
    assert errors[0].count("bad.tir") == 1


@pytest.mark.parametrize("key", ["FNOMIN", "PCY1", "PKX1", "LMUX"])
def test_bad_tir_inside_a_car_is_one_line_naming_the_tir_once(key, work):
    tyre = work / "configs" / "tyres" / "sample.tir"
    tyre.write_text(_set(tyre.read_text(encoding="latin-1"), key, "0"))
    car = work / "configs" / "rwd_touring_car.yaml"
    car.write_text(
        car.read_text().replace("tyre: tyres/racing_slick.yaml", "tyre: tyres/sample.tir")
    )
    for command in ("check", "gg"):
        msg = assert_one_line_error([command, car], work / "cwd", "sample.tir", f"{key}: expected")
        assert msg.count("sample.tir") == 1


@pytest.mark.parametrize("name", ["random_2", "utf16_bom", "png", "nul_byte"])
def test_tir_that_is_not_text(name, tmp_path):
    bad = tmp_path / "bad.tir"
    bad.write_bytes(BAD_BYTES[name])
    with pytest.raises(T.TirError, match=r"bad\.tir"):
        T.read_tir(bad)
    assert_one_line_error(["check", bad], tmp_path, "bad.tir")


def test_tir_latin1_comment_still_loads(tmp_path):
    text = TIRS[1].read_text()
    f = tmp_path / "latin.tir"
    f.write_bytes(text.replace("$Nominal wheel load", "$Nennlast \xb0C", 1).encode("latin-1"))
    assert dict(T.read_tir(f).coefficients) == dict(T.read_tir(TIRS[1]).coefficients)


@pytest.mark.parametrize("src", TIRS, ids=lambda p: p.name)
def test_real_tir_files_load_without_warnings(src):
    with warnings.catch_warnings():
        warnings.simplefilter("error", T.TirWarning)
        data = T.read_tir(src)
    assert T.tir_warnings(data) == []
    assert data.fnomin > 0 and data.lines["FNOMIN"] == _line_of(src.read_text("latin-1"), "FNOMIN")


# Coefficients the force equations use and a file may leave out: see tir_warnings.
_OPTIONAL = T._CAMBER | T._PRESSURE | set(T.SCALING_NAMES) | {"PKY4"}


@pytest.mark.parametrize("src", TIRS[:2], ids=lambda p: p.name)
def test_truncated_tir_is_an_error_or_a_warning_naming_what_is_missing(src):
    text = src.read_text(encoding="latin-1")
    full = T.read_tir(src)
    given = {k for sec in full.sections for k, _ in sec.items}
    lines = text.splitlines()
    lon = next(i for i, ln in enumerate(lines) if "[LONGITUDINAL_COEFFICIENTS]" in ln)
    lat = next(i for i, ln in enumerate(lines) if "[LATERAL_COEFFICIENTS]" in ln)
    cuts = [len(lines) // 4, lon + 6, lon + 12, *range(lat + 6, lat + 30, 4), len(lines) - 1]
    outcomes = set()
    for n in cuts:
        cut = "\n".join(lines[:n]) + "\n"
        try:
            with warnings.catch_warnings(record=True) as rec:
                warnings.simplefilter("always", T.TirWarning)
                part = T.parse_tir(cut, src)
                msgs = T.tir_warnings(part)
        except T.TirError as exc:
            assert "missing essential coefficient" in str(exc), str(exc)
            assert any(k in str(exc) for k in T.ESSENTIAL)
            outcomes.add("error")
            continue
        assert not rec  # parse_tir itself does not warn; read_tir does
        lost = {k for k in given if k in part.defaulted} - _OPTIONAL
        if lost:
            assert len(msgs) == 1 and all(k in msgs[0] for k in lost), (n, lost, msgs)
            outcomes.add("warning")
        # what the cut file does give is read as in the full file
        for k in given - set(part.defaulted):
            if k in part.coefficients:
                assert part.coefficients[k] == full.coefficients[k]
    assert outcomes == {"error", "warning"}


def _drop(text: str, pattern: str) -> str:
    return "".join(ln for ln in text.splitlines(True) if not re.match(pattern, ln.strip()))


WARN_MUTATIONS = {
    "no_units": (lambda t: re.sub(r"\[UNITS\].*?(?=\n\[)", "", t, flags=re.S), "no [UNITS]"),
    "no_force_unit": (lambda t: _drop(t, r"FORCE\s*="), "FORCE = 'newton'"),
    "no_family": (lambda t: _drop(t, r"PROPERTY_FILE_FORMAT"), "PAC2002 assumed"),
    "family_clash": (lambda t: t.replace("[MODEL]", "[MODEL]\nFITTYP = 61", 1), "disagree"),
    "no_pure_lateral": (lambda t: _drop(t, r"P[EH]Y[12]\s*="), "PEY1"),
}


@pytest.mark.parametrize("src", TIRS[:2], ids=lambda p: p.name)
@pytest.mark.parametrize("case", sorted(WARN_MUTATIONS))
def test_tir_warnings_are_one_line_each_and_do_not_fail(src, case, tmp_path):
    mutate, phrase = WARN_MUTATIONS[case]
    f = tmp_path / "warn.tir"
    f.write_text(mutate(src.read_text(encoding="latin-1")))
    with pytest.warns(T.TirWarning, match=re.escape(phrase)):
        T.read_tir(f)
    code, errors, warns, out = run(["check", f], tmp_path)
    assert code == 0 and not errors, out
    # one line per warning, the file named in each; FITTYP = 61 on a PAC2002 file also makes
    # the MF 6.1-only coefficients missing, a second (true) warning
    assert len(warns) == len(set(warns)) and len(warns) <= (2 if case == "family_clash" else 1)
    assert sum(phrase in w for w in warns) == 1 and all("warn.tir" in w for w in warns), out


def test_static_wheel_loads_far_from_fnomin_warn(work):
    tyre = work / "configs" / "tyres" / "sample.tir"
    car = work / "configs" / "rwd_touring_car.yaml"
    car.write_text(
        car.read_text().replace("tyre: tyres/racing_slick.yaml", "tyre: tyres/sample.tir")
    )
    text = tyre.read_text(encoding="latin-1")
    with warnings.catch_warnings():
        warnings.simplefilter("error", T.TirWarning)
        cfg = load_car(car)  # 3800 N against ~2900 N: no warning
    v = cfg.vehicle
    loads = [v.mass * 9.81 * v.b / v.l / 2, v.mass * 9.81 * v.a / v.l / 2]
    for fnomin, warns in (
        (35000.0, True),
        (max(loads) / 0.26, False),
        (max(loads) / 0.24, True),
        (min(loads) / 4.1, True),
    ):
        tyre.write_text(_set(text, "FNOMIN", repr(fnomin)))
        with warnings.catch_warnings(record=True) as rec:
            warnings.simplefilter("always", T.TirWarning)
            load_car(car)
        msgs = {str(w.message) for w in rec if "static wheel loads" in str(w.message)}
        assert bool(msgs) == warns, (fnomin, msgs)
    code, _, warnings_, out = run(["check", car], work / "cwd")
    assert code == 0 and len(warnings_) == 1 and "sample.tir: FNOMIN" in warnings_[0], out


# (file relative to the copied tree, the line to replace, its new value, the key, the kinds)
EMBEDDED_WRONG_KIND = [
    ("configs/rwd_touring_car.yaml", "tyre:", "diffs/plate.yaml", "tyre", "differential", "tyre"),
    (
        "configs/rwd_touring_car.yaml",
        "differential:",
        "tyres/racing_slick.yaml",
        "differential",
        "tyre",
        "differential",
    ),
    (
        "configs/rwd_touring_car.yaml",
        "differential:",
        "../tracks/sources/bend_90.yaml",
        "differential",
        "track source",
        "differential",
    ),
    (
        "tracks/bend_90.yaml",
        "vehicle:",
        "../configs/diffs/plate.yaml",
        "vehicle",
        "differential",
        "car",
    ),
    (
        "tracks/bend_90.yaml",
        "source:",
        "../configs/rwd_touring_car.yaml",
        "source",
        "car",
        "track source",
    ),
    (
        "configs/sweeps/small_example.yaml",
        "base:",
        "../../tracks/bend_90.yaml",
        "base",
        "track",
        "car",
    ),
    (
        "configs/sweeps/small_example.yaml",
        "base:",
        "../diffs/plate.yaml",
        "base",
        "differential",
        "car",
    ),
    (
        "configs/sweeps/transient_example.yaml",
        "  track:",
        "../rwd_touring_car.yaml",
        "metric.track",
        "car",
        "track",
    ),
    (
        "tracks/manoeuvres/skid_pan.yaml",
        "path:",
        "../bend_90.yaml",
        "path",
        "track",
        "track source",
    ),
]


@pytest.mark.parametrize(
    ("rel", "key", "value", "name", "found", "want"), EMBEDDED_WRONG_KIND, ids=lambda v: str(v)
)
def test_a_section_given_as_a_file_of_the_wrong_kind(rel, key, value, name, found, want, tmp_path):
    shutil.copytree(CONFIGS, tmp_path / "configs")
    shutil.copytree(ROOT / "tracks", tmp_path / "tracks")
    (tmp_path / "cwd").mkdir()
    f = tmp_path / rel
    f.write_text(
        "".join(
            f"{key} {value}\n" if ln.startswith(key) else ln
            for ln in f.read_text().splitlines(True)
        )
    )
    a = "an" if found[0] in "aeiou" else "a"
    for command in ("check", "sweep") if "sweeps" in rel else ("check",):
        msg = assert_one_line_error(
            [command, f],
            tmp_path / "cwd",
            f"{name}: ",
            Path(value).name,
            f"is {a} {found} file; expected",
        )
        assert msg.endswith(f"{want} file here")


def test_sweep_values_given_as_files_of_the_wrong_kind(tmp_path):
    shutil.copytree(CONFIGS, tmp_path / "configs")
    shutil.copytree(ROOT / "tracks", tmp_path / "tracks")
    (tmp_path / "cwd").mkdir()
    sweep = tmp_path / "configs" / "sweeps" / "kinds.yaml"
    sweep.write_text(
        "name: kinds\nbase: ../rwd_touring_car.yaml\nset:\n  tyre: ../diffs/vc.yaml\n"
        "parameters:\n  differential: [../diffs/open.yaml, ../../tracks/bend_90.yaml]\n"
        "metric: {type: gg_area, speeds: [20.0], points: 17}\n"
    )
    code, errors, _, out = run(["sweep", sweep], tmp_path / "cwd")
    assert code == 2 and len(errors) == 2, out  # one per value, nothing from inside them
    assert "set.tyre: " in errors[0] and "vc.yaml is a differential file" in errors[0]
    assert "parameters.differential[1]: " in errors[1] and "bend_90.yaml is a track file" in out
    assert os.listdir(tmp_path / "cwd") == []
