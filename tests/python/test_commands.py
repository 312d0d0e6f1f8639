"""Every command of ``frw`` has one library function: Python's ``frw.command`` and the
command line call the same one, so for the same request the report Python gets is the
JSON ``frw <command> --json`` prints, key for key (wall times apart)."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Any

import pytest

import frw

# wall times, which differ between any two runs
CLOCKS = {"elapsed_s", "seconds"}


def _cli(frw_bin: Path, args: list[str], cwd: Path) -> dict[str, Any]:
    out = subprocess.run([str(frw_bin), *args, "--json"], check=True, capture_output=True, text=True, cwd=cwd)
    result: dict[str, Any] = json.loads(out.stdout)
    return result


def _without_clocks(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _without_clocks(x) for k, x in v.items() if k not in CLOCKS}
    if isinstance(v, list):
        return [_without_clocks(x) for x in v]
    return v


def _cases(root: Path, tmp: Path) -> list[tuple[str, list[str], dict[str, Any]]]:
    c = root / "configs"
    m113, lin, nonlin = (str(c / f) for f in ("m113_frw.toml", "paper_linear.toml", "paper_nonlinear.toml"))
    small = tmp / "small.toml"
    text = (c / "paper_linear.toml").read_text()
    assert "duration = 30.0" in text
    small.write_text(text.replace("duration = 30.0", "duration = 4.0"))
    log, csv = str(tmp / "run.mcap"), str(tmp / "run.csv")
    twin = ["--model", str(c / "diagnose_nominal.toml"), "--out", str(tmp / "twin"), "--effects", "none", "--duration", "24"]
    fit, hold = str(tmp / "twin" / "runs" / "case_000_fit.csv"), str(tmp / "twin" / "runs" / "case_000_holdout.csv")
    design = tmp / "design.toml"
    design.write_text(
        f'[design]\nscenario = "{m113}"\nbudget = 32\ncompare_budget = 16\nparticles = 8\nduration = 6.0\n'
        "[variables]\nk2 = [0.0, 6.0e7]\nsuspension_damping = [5.0e3, 4.0e4]\n"
        '[[mission]]\nclass = "C"\nspeed = 12.0\nweight = 1.0\n'
        '[[mission]]\nclass = "D"\nspeed = 6.0\nweight = 1.0\n'
    )
    return [
        ("check", ["check", m113], {"scenario": m113}),
        ("modes", ["modes", m113, "--wheel-stiffness", "6.24e5"], {"scenario": m113, "wheel_stiffness": 6.24e5}),
        ("road", ["road", "--class", "C", "--length", "400", "--seed", "3", "-o", str(tmp / "road.csv")],
         {"road_class": "C", "length": 400.0, "seed": 3, "output": tmp / "road.csv"}),
        ("fit-wheel", ["fit-wheel", str(root / "data" / "frw_load_deflection_synthetic.csv")],
         {"data": root / "data" / "frw_load_deflection_synthetic.csv"}),
        ("run", ["run", str(small), "-o", log, "--csv", csv], {"scenario": small, "log": log, "csv": csv}),
        ("spectra", ["spectra", log, "--channel", "body_acc", "--nperseg", "256"],
         {"log": log, "channel": "body_acc", "nperseg": 256}),
        ("compare", ["compare", lin, nonlin], {"a": lin, "b": nonlin}),
        ("sweep", ["sweep", str(c / "sweep_absorbed_power.toml"), "--threads", "2"],
         {"sweep": c / "sweep_absorbed_power.toml", "threads": 2, "rows": True}),
        ("twin", ["twin", *twin],
         {"model": c / "diagnose_nominal.toml", "out": tmp / "twin", "effects": ["none"], "options": {"duration": 24.0}}),
        ("diagnose", ["diagnose", "--model", str(c / "diagnose_nominal.toml"), "--fit", fit, "--holdout", hold,
                      "--only", "friction", "--corrected", str(tmp / "corrected.toml"), "--log", str(tmp / "d.mcap")],
         {"model": c / "diagnose_nominal.toml", "fit": fit, "holdout": hold, "options": {"only": ["friction"]},
          "corrected": tmp / "corrected.toml", "log": tmp / "d.mcap"}),
        ("design", ["design", str(design)], {"design": design}),
    ]


def test_every_command_reports_to_python_what_the_cli_prints(frw_bin: Path, root: Path, tmp_path: Path) -> None:
    names = []
    for name, args, request in _cases(root, tmp_path):
        cli = _cli(frw_bin, args, tmp_path)
        py = frw.command(name, **request)
        assert _without_clocks(py) == _without_clocks(cli), name
        names.append(name)
    assert sorted(names) == sorted(
        ["run", "check", "compare", "modes", "road", "fit-wheel", "spectra", "sweep", "twin", "diagnose", "design"]
    )


def test_a_bad_request_is_refused_with_the_key(root: Path) -> None:
    with pytest.raises(frw.InputError, match="unknown field `lenght`"):
        frw.command("road", lenght=400.0)
    with pytest.raises(frw.InputError, match="at least 400 m"):
        frw.command("road", length=10.0)
    with pytest.raises(frw.InputError, match="not both"):
        frw.command("diagnose", fit="a.csv", measurement="m.toml")
    with pytest.raises(frw.InputError, match="no command `simulate`"):
        frw.command("simulate", scenario=root / "configs" / "m113_frw.toml")
