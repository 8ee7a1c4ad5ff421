"""Every script in examples/ runs as a user would run it (issue 16, item 6).

The scripts are found with a glob, so a new example is run here without an edit; it then also
needs its physical check in ``CHECKS`` (``test_every_example_has_a_check`` fails until it has
one).  Each runs as a subprocess, ``python examples/NAME.py --quick --out TMP`` in a temporary
directory, and must exit 0 without a traceback, write every PNG it says it wrote (non-empty,
PNG signature) and print numbers that obey the physics its check asserts.

Runtime with ``--quick`` on the 2-core development machine: about 35 s (the bend's three
transient laps on a 3 m mesh are 20 s of it).
"""

from __future__ import annotations

import ast
import itertools
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

import lsd_ocp
from lsd_ocp import Car

EXAMPLES = sorted((ROOT / "examples").glob("*.py"))
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _run(script: Path, out: Path) -> str:
    env = {**os.environ, "MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1"}
    p = subprocess.run([sys.executable, str(script), "--quick", "--out", str(out)], cwd=out,
                       env=env, capture_output=True, text=True, timeout=600)
    shown = f"{script.name} (exit {p.returncode}):\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}"
    assert p.returncode == 0, shown
    assert "Traceback" not in p.stdout + p.stderr, shown
    return p.stdout


# --------------------------------------------------------------------------------------------
# One physical check per example, on what it printed
# --------------------------------------------------------------------------------------------
def check_bend_diffs(stdout: str, out: Path) -> None:
    """Thesis Table 7.2's order on the 90-degree bend: the open differential is the slowest,
    the optimal bias control at least as fast as the locked axle (it can lock)."""
    t = {m: float(v) for m, v in re.findall(r"^\s*(\w+): lap time ([\d.]+) s", stdout, re.M)}
    assert set(t) == {"open", "locked", "optimal"}, stdout
    assert t["open"] > t["locked"] >= t["optimal"] - 1e-6, t
    assert 6.0 < t["optimal"] < 8.0, t  # about 7.0 s on the bend (Table 7.2)


def check_gg_area_vs_friction(stdout: str, out: Path) -> None:
    """More road friction, more grip: the envelope area grows with the friction scale for
    both differentials (thesis Sec 7.3.1), and at full friction the plate LSD's envelope is
    larger than the open differential's (Ch. 5)."""
    rows = re.findall(r"^\s*(.+?) at ([\d.]+) m/s: areas (.+)$", stdout, re.M)
    assert {r[0] for r in rows} == {"plate LSD", "open"}, stdout
    at_one = {}
    for label, _speed, text in rows:
        pairs = [tuple(map(float, p.split(": "))) for p in text.split(", ")]
        frictions, areas = zip(*pairs, strict=True)
        assert len(pairs) >= 3 and list(frictions) == sorted(frictions), text
        assert all(b > a for a, b in itertools.pairwise(areas)), (label, pairs)
        at_one[label] = dict(pairs)[1.0]
    assert at_one["plate LSD"] > at_one["open"], at_one


def check_fit_and_verify(stdout: str, out: Path) -> None:
    """The verify runs (fitted, open, locked) converged, and the fitted plate is a valid
    differential: the written YAML loads into the car, its ramp angles are the printed ones
    and lie inside the schema's bounds (0 < angle < atan(1/ramp_friction), Sec 3.1)."""
    runs = re.search(r"^verify runs converged: (.+)$", stdout, re.M)
    assert runs, stdout
    assert dict(p.split() for p in runs[1].split(", ")) == {
        "passive": "True", "open": "True", "locked": "True"}, runs[1]
    assert "verify (source job re-run with the fitted passive diff)" in stdout
    setup = re.search(r"^fitted setup: (.+)$", stdout, re.M)
    assert setup, stdout
    printed = {k: float(v) for k, v in (p.split() for p in setup[1].split(", "))}
    diff = Car.load(ROOT / "configs" / "rwd_touring_car.yaml").with_diff(
        out / "fitted_plate.yaml").config.differential
    limit = math.degrees(math.atan(1.0 / diff.ramp_friction))
    for side in ("drive", "coast"):
        angle = getattr(diff, f"ramp_angle_{side}_deg")
        assert angle == pytest.approx(printed[f"ramp_angle_{side}"], abs=0.01)
        assert 0.0 < angle < min(90.0, limit), (side, angle, limit)


CHECKS = {
    "bend_diffs": check_bend_diffs,
    "gg_area_vs_friction": check_gg_area_vs_friction,
    "fit_and_verify": check_fit_and_verify,
}


def test_there_are_examples():
    assert len(EXAMPLES) >= 3, EXAMPLES


def test_every_example_has_a_check():
    assert {p.stem for p in EXAMPLES} == set(CHECKS)


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_is_short_and_uses_the_public_api(script):
    # readable in a minute, says what it shows and how to run it, imports only lsd_ocp's
    # public names
    text = script.read_text()
    tree = ast.parse(text)
    doc = ast.get_docstring(tree)
    assert doc and f"python examples/{script.name}" in doc, script.name
    assert len(text.splitlines()) <= 60, script.name
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("lsd_ocp"):
            assert node.module == "lsd_ocp", f"{script.name}: from {node.module} import ..."
            names = {a.name for a in node.names}
            assert names <= set(lsd_ocp.__all__), names - set(lsd_ocp.__all__)
        elif isinstance(node, ast.Import):
            assert all(a.name == "lsd_ocp" or not a.name.startswith("lsd_ocp.")
                       for a in node.names), script.name


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs(script, tmp_path):
    stdout = _run(script, tmp_path)
    wrote = [Path(w) for line in re.findall(r"^wrote (.+)$", stdout, re.M)
             for w in line.split(", ")]
    pngs = [w for w in wrote if w.suffix == ".png"]
    assert pngs, f"{script.name} wrote no figure:\n{stdout}"
    for png in pngs:
        png = png if png.is_absolute() else tmp_path / png
        assert png.parent == tmp_path, png  # written into --out
        data = png.read_bytes()
        assert len(data) > 1000 and data.startswith(PNG_SIGNATURE), png
    assert script.stem in CHECKS, f"{script.name}: add its physical check to CHECKS"
    CHECKS[script.stem](stdout, tmp_path)


# --------------------------------------------------------------------------------------------
# The Python blocks of the API reference and the README
# --------------------------------------------------------------------------------------------
_PYTHON_BLOCK = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def python_blocks(text: str) -> list[str]:
    """The ```python fenced blocks of a Markdown text, in order."""
    return _PYTHON_BLOCK.findall(text)


@pytest.mark.parametrize("doc", ["docs/api.md", "README.md"])
def test_python_blocks_of_the_docs_run(doc, tmp_path, monkeypatch):
    # each file's blocks run in order in one namespace, as a reader pastes them, in a
    # directory holding configs/ and tracks/ (what they write stays there)
    blocks = python_blocks((ROOT / doc).read_text())
    assert blocks, doc
    for name in ("configs", "tracks"):
        (tmp_path / name).symlink_to(ROOT / name)
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "__doc_blocks__"}
    for i, code in enumerate(blocks):
        try:
            exec(compile(code, f"{doc} python block {i + 1}", "exec"), namespace)
        except Exception as exc:
            raise AssertionError(f"{doc}, python block {i + 1}:\n{code}") from exc
