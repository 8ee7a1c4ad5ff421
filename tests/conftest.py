"""Shared test fixtures."""

from __future__ import annotations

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
