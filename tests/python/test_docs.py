"""Figures have one home: docs/benchmarks.md, written by the benchmark scripts. A page that
quotes a benchmark figure (a speed ratio against scipy, NumPy, C or one vehicle at a time;
a sweep's memory; a log's cost) must quote it as benchmarks.md has it, or not at all."""

from __future__ import annotations

import re
from pathlib import Path

# a number as pages write it: 15468, 15 468, 15,468 or 0.82
NUM = r"\d{1,3}(?:[  ,]\d{3})+(?:\.\d+)?|\d+(?:\.\d+)?"

# (what, a figure as pages write it): the number is group 1
FIGURES = [
    ("ratio against scipy / solve_ivp", rf"({NUM})\s*[×x]\s*(?:faster than\s+)?(?:scipy|solve_ivp)"),
    ("ratio against NumPy", rf"({NUM})\s*[×x]\s*(?:faster than\s+)?NumPy"),
    ("ratio against C", r"(\d+\.\d+)\s*[×x]\s*(?:the\s+)?(?:hand-written\s+)?C\b"),
    ("ensemble speed-up", r"ensemble[^.|\n]{0,60}?(\d+\.\d+)\s*[×x]"),
    ("sweep memory", r"(\d+(?:\.\d+)?)\s*MB[^|\n]{0,40}?(?:flat|sweep)"),
    ("logging cost", r"logging adds\s+(\d+)\s*%"),
]


def _number(s: str) -> str:
    return re.sub(r"[\s  ,]", "", s)


def _pages(root: Path) -> list[Path]:
    pages = [p for p in (root / "docs").glob("*.md") if p.name != "benchmarks.md"]
    return [*pages, root / "README.md"]


def _at_home(root: Path) -> set[str]:
    """Every number docs/benchmarks.md writes (its tables and its scripts' printouts)."""
    home = (root / "docs" / "benchmarks.md").read_text()
    return {_number(m) for m in re.findall(NUM, home)}


def test_a_page_quotes_benchmark_figures_as_benchmarks_md_has_them(root: Path) -> None:
    at_home = _at_home(root)
    assert {"15468", "468"} <= at_home, "benchmarks.md lost its scipy and NumPy ratios"
    wrong = []
    for page in _pages(root):
        for what, pattern in FIGURES:
            for m in re.finditer(pattern, page.read_text()):
                if _number(m.group(1)) not in at_home:
                    wrong.append(f"{page.name}: {what} {m.group(0)!r} is not in docs/benchmarks.md")
    assert not wrong, "\n".join(wrong)


def test_the_check_finds_a_stale_figure(root: Path) -> None:
    # the same search on a page written the way docs/speed.md once was (its figures
    # chosen to be none that benchmarks.md writes: 11.0 became one, a median wall time)
    stale = "frw runs 11 850× faster than solve_ivp and 311× NumPy; a sweep stays at 17.3 MB flat."
    found = {_number(m.group(1)) for _, pattern in FIGURES for m in re.finditer(pattern, stale)}
    assert found == {"11850", "311", "17.3"}
    assert not found & _at_home(root)
