"""Shared fixtures: the repository root and the release `frw` binary the CLI tests run."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def frw_bin() -> Path:
    """The `frw` binary (FRW_BIN, or target/release/frw built by scripts/test.sh)."""
    path = Path(os.environ.get("FRW_BIN", ROOT / "target" / "release" / "frw"))
    if not path.exists():
        subprocess.run(["cargo", "build", "--release", "-p", "frw-cli"], cwd=ROOT, check=True)
    return path
