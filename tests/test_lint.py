"""The code base is ruff clean (the project's own lint configuration in pyproject.toml)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

from conftest import ROOT


def test_ruff_clean():
    ruff = shutil.which("ruff")
    cmd = [ruff] if ruff else [sys.executable, "-m", "ruff"]
    proc = subprocess.run([*cmd, "check", "lsd_ocp", "tests", "benchmarks", "examples"],
                          cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def _layers() -> list[str]:
    import tomllib

    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    (contract,) = [c for c in cfg["contracts"] if c["type"] == "layers"]
    return [m.strip() for layer in contract["layers"] for m in layer.replace(":", "|").split("|")]


def test_layer_contract_covers_every_module():
    """Every top-level module and package of lsd_ocp sits in a layer of the contract, so a new
    one cannot escape the one-way rule (the package root only re-exports the API)."""
    pkg = ROOT / "lsd_ocp"
    tops = {p.stem for p in pkg.glob("*.py") if p.name != "__init__.py"}
    tops |= {p.name for p in pkg.iterdir() if (p / "__init__.py").is_file()}
    assert {f"lsd_ocp.{t}" for t in tops} == set(_layers())


def test_import_layers_are_one_way():
    """`lint-imports` keeps the layer contract of pyproject.toml (docs/architecture.md):
    nothing imports a layer above its own."""
    exe = shutil.which("lint-imports") or str(Path(sys.executable).with_name("lint-imports"))
    proc = subprocess.run([exe, "--no-cache"], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert "BROKEN" not in proc.stdout and "KEPT" in proc.stdout
