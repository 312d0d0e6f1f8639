"""The Fig. 7 example runs and writes its PNG."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path


def test_fig7_example(root: Path, tmp_path: Path) -> None:
    out = tmp_path / "fig7.png"
    subprocess.run([sys.executable, str(root / "examples" / "fig7.py"), str(out)], check=True, cwd=root)
    assert out.stat().st_size > 10_000
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
