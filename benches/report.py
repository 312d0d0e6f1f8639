"""docs/benchmarks.md is written by the benchmark scripts, never by hand: each owns one
section, replaced whole (between its markers) when it runs, stamped with the date and
the machine."""

from __future__ import annotations

import datetime
import os
import platform
from pathlib import Path

DOC = Path(__file__).resolve().parents[1] / "docs" / "benchmarks.md"
HEAD = (
    "# Benchmarks\n\n"
    "Written by the benchmark scripts (`benches/*.py`), each into its own section; do not edit\n"
    "by hand. Every figure is set against a baseline measured in the same run.\n"
)


def machine() -> str:
    """The date, the CPU and the core count."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"on {datetime.date.today().isoformat()}, {cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}"


def write_section(key: str, title: str, body: str, doc: Path = DOC) -> None:
    """Replaces section `key` of `doc` (docs/benchmarks.md) with `title` and `body`."""
    text = doc.read_text() if doc.exists() else HEAD
    start, end = f"<!-- {key}: begin -->", f"<!-- {key}: end -->"
    block = f"{start}\n## {title}\n\n{body.rstrip()}\n{end}"
    if start in text and end in text:
        a, b = text.index(start), text.index(end) + len(end)
        text = text[:a] + block + text[b:]
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    tmp = doc.with_suffix(".md.partial")
    tmp.write_text(text)
    tmp.replace(doc)
    print(f"wrote section `{key}` of {doc}")
