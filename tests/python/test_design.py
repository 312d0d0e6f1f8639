"""``frw.design`` from Python: the CLI's report (test_commands.py holds the two equal), its
files, and its refusals."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

import frw


def _design(root: Path, tmp: Path, extra: str = "") -> Path:
    m113 = root / "configs" / "m113_frw.toml"
    path = tmp / "design.toml"
    path.write_text(
        f'[design]\nscenario = "{m113}"\nbudget = 32\ncompare_budget = 0\nparticles = 8\nduration = 6.0\n{extra}'
        "[variables]\nk1 = [1.5e5, 1.3e6]\nk2 = [0.0, 6.0e7]\nsuspension_damping = [5.0e3, 4.0e4]\n"
        '[[mission]]\nclass = "C"\nspeed = 12.0\nweight = 1.0\n'
    )
    return path


def test_the_front_is_written_and_its_scenarios_load(root: Path, tmp_path: Path) -> None:
    r = frw.design(_design(root, tmp_path), out=tmp_path / "out")
    front = r["front"]
    assert front and r["evaluations"] >= 32
    rows = list(csv.DictReader((tmp_path / "out" / "front.csv").open()))
    assert len(rows) == len(front)
    for row, d in zip(rows, front):
        assert float(row["absorbed_power"]) == pytest.approx(d["objectives"]["absorbed_power"], rel=1e-12)
        sc = frw.Scenario.from_file(tmp_path / "out" / row["scenario"])
        assert sc["wheel.k2"] == pytest.approx(d["values"]["k2"], rel=1e-12)
        assert sc["vehicle.suspension_damping"] == pytest.approx(d["values"]["suspension_damping"], rel=1e-12)


def test_a_misspelt_key_is_refused_with_its_line(root: Path, tmp_path: Path) -> None:
    with pytest.raises(frw.FrwError, match=r"design\.toml:7.*budjet"):
        frw.design(_design(root, tmp_path, "budjet = 3\n"))


def test_designs_evaluate_alike_on_any_executor_and_as_the_front_reports_them(root: Path, tmp_path: Path) -> None:
    from concurrent.futures import ProcessPoolExecutor

    path = _design(root, tmp_path)
    front = frw.design(path)["front"]
    names = ["k1", "k2", "suspension_damping"]
    x = [[d["values"][n] for n in names] for d in front] + [[2.01e5, 3.47e7, 2.252e4]]
    here = frw.design_evaluate(path, x)
    with ProcessPoolExecutor(max_workers=2) as pool:
        there = frw.design_evaluate(path, x, executor=pool, chunk=1)
    assert here == there
    for row, d in zip(here, front):
        assert row["objectives"] == d["objectives"]
    with pytest.raises(frw.FrwError, match="takes 3"):
        frw.design_evaluate(path, [[1.0, 2.0]])
