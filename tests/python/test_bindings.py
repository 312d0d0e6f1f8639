"""The bindings are thin: scenarios are the library's objects, reports are the CLI's
report types, and the shortcut names and the sweep grid are the CLI's own."""

from __future__ import annotations

import json
import math
import pickle
import re
import subprocess
from pathlib import Path
from typing import Any

import frw


def _cli(frw_bin: Path, *args: str) -> dict[str, Any]:
    out = subprocess.run([str(frw_bin), *args, "--json"], check=True, capture_output=True, text=True)
    result: dict[str, Any] = json.loads(out.stdout)
    return result


def _same(py: Any, cli: Any, where: str = "") -> None:
    """Python objects equal to the CLI's JSON (NaN there is null)."""
    if isinstance(cli, dict):
        assert isinstance(py, dict) and set(py) == set(cli), (where, sorted(py), sorted(cli))
        for k in cli:
            _same(py[k], cli[k], f"{where}.{k}")
    elif isinstance(cli, list):
        assert isinstance(py, (list, tuple)) and len(py) == len(cli), where
        for i, (a, b) in enumerate(zip(py, cli, strict=True)):
            _same(a, b, f"{where}[{i}]")
    elif cli is None and isinstance(py, float):
        assert math.isnan(py), where
    else:
        assert py == cli, (where, py, cli)


def test_a_scenario_pickles_and_round_trips_through_dicts(root: Path) -> None:
    sc = frw.Scenario.from_file(root / "configs" / "m113_frw.toml").with_(speed=12.0, road_class="E")
    back = pickle.loads(pickle.dumps(sc))
    assert back == sc and back.path == sc.path
    assert back.with_(duration=3.0)["run.duration"] == 3.0
    assert frw.Scenario.from_dict(sc.to_dict()) == sc
    assert frw.Scenario.from_toml(sc.to_toml()) == sc


def test_shortcuts_are_the_clis_and_both_class_names_sweep(root: Path) -> None:
    short = frw.scenario.SHORTCUTS
    assert short["class"] == short["road_class"] == "road.class" and short["speed"] == "run.speed"
    base = frw.Scenario(mode="paper", law="linear", duration=2.0)
    a = frw.sweep(base, {"class": ["C", "D"]})
    b = frw.sweep(base, {"road_class": ["C", "D"]})
    assert [r["coordinates"] for r in a] == [{"road.class": "C"}, {"road.class": "D"}]
    assert a == b


def test_reports_are_the_clis_json(frw_bin: Path, root: Path) -> None:
    path = str(root / "configs" / "m113_frw.toml")
    sc = frw.Scenario.from_file(path)
    _same(frw.modal.modes(sc), _cli(frw_bin, "modes", path))
    spec = root / "configs" / "sweep_absorbed_power.toml"
    cli = _cli(frw_bin, "sweep", str(spec))
    grid = {a["key"]: a["values"] for a in cli["axes"]}
    base_name = re.search(r'base\s*=\s*"([^"]+)"', spec.read_text())
    assert base_name is not None
    rows = frw.sweep(frw.Scenario.from_file(spec.parent / base_name.group(1)), grid)
    _same(rows, cli["rows"], "rows")


def test_the_package_reads_no_json_text_from_rust() -> None:
    package = Path(frw.__file__).parent
    for source in package.glob("*.py"):
        assert "json.loads" not in source.read_text(), source


def test_sweep_iter_yields_the_sweeps_rows_one_by_one() -> None:
    import inspect

    base = frw.Scenario(mode="paper", law="linear", duration=2.0)
    axes = {"hull_mass": [4500.0, 5000.0, 5500.0], "suspension_damping": [15e3, 25e3], "speed": [8.0, 12.0]}
    assert inspect.isgenerator(frw.sweep_iter(base, axes))
    it = frw.sweep_iter(base, axes)
    first = next(it)
    assert first["index"] == 0
    rows = [first, *it]
    assert rows == frw.sweep(base, axes)
    assert [r["index"] for r in rows] == list(range(12))
