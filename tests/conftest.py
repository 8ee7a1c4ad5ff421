"""Shared test fixtures."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
TEST_DATA = ROOT / "tests" / "data"


@pytest.fixture
def rwd_config_path() -> Path:
    return CONFIGS / "rwd_touring_car.yaml"


class QuietProgress:
    """A progress bar that shows nothing (sweep tests)."""

    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


def quiet(total: int, name: str) -> QuietProgress:
    """``progress_factory`` for ``run_sweep`` that shows nothing."""
    return QuietProgress()


def tree_hashes(d: Path) -> dict[str, str]:
    """SHA-256 of every file below ``d`` (a run that must write nothing leaves it unchanged)."""
    return {str(p.relative_to(d)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(d.rglob("*")) if p.is_file()}


def one_error(res, *needles: str) -> str:
    """The single ``error:`` line of a CliRunner run that must have failed with exit 2, with
    no traceback; each needle must be in it (``a|b``: either)."""
    assert res.exit_code == 2, res.output
    assert isinstance(res.exception, SystemExit), res.exception
    assert "Traceback" not in res.output
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("error: ")
    for n in needles:
        assert any(part in lines[0] for part in n.split("|")), (n, lines[0])
    return lines[0]
