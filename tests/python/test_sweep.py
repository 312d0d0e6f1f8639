"""frw.sweep: locally, on a real Dask LocalCluster (loopback), and against `frw sweep`."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Any

import pytest
from distributed import Client, LocalCluster

import frw

AXES = {"speed": [5.0, 10.0], "road_class": ["C", "D"]}


def _base() -> frw.Scenario:
    return frw.Scenario(mode="paper", duration=4.0)


def test_dask_cluster_gives_the_local_results() -> None:
    local = frw.sweep(_base(), AXES)
    assert [r["coordinates"] for r in local] == [
        {"run.speed": 5.0, "road.class": "C"},
        {"run.speed": 5.0, "road.class": "D"},
        {"run.speed": 10.0, "road.class": "C"},
        {"run.speed": 10.0, "road.class": "D"},
    ]
    # distributed ships no type hints.
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None) as cluster:  # type: ignore[no-untyped-call]
        with Client(cluster) as client:  # type: ignore[no-untyped-call]
            remote = frw.sweep(_base(), AXES, executor=client.get_executor())
    assert remote == local


def test_python_sweep_equals_the_cli_sweep(frw_bin: Path, tmp_path: Path) -> None:
    base = tmp_path / "base.toml"
    base.write_text(_base().to_toml())
    spec = tmp_path / "s.toml"
    spec.write_text('base = "base.toml"\n[axes]\nspeed = [5.0, 10.0]\nclass = ["C", "D"]\n')
    out = subprocess.run([str(frw_bin), "sweep", str(spec), "--json"], check=True, capture_output=True, text=True)
    cli = {json.dumps(r["coordinates"], sort_keys=True): r for r in json.loads(out.stdout)["rows"]}
    for row in frw.sweep(frw.Scenario.from_file(base), AXES):
        c = cli[json.dumps(row["coordinates"], sort_keys=True)]
        assert row["metrics"] == c["metrics"] and row["comfort"] == c["comfort"]


def test_bad_sweeps() -> None:
    with pytest.raises(frw.InputError, match="at least one axis"):
        frw.sweep(_base(), {})
    with pytest.raises(frw.InputError, match="no values"):
        frw.sweep(_base(), {"speed": []})
    with pytest.raises(frw.InputError, match="both set run.speed"):
        frw.sweep(_base(), {"speed": [5.0], "run.speed": [6.0]})
    with pytest.raises(frw.InputError, match="did you mean `speed`"):
        frw.sweep(_base(), {"sped": [5.0]})
    with pytest.raises(frw.InputError, match="run.speed"):
        frw.sweep(_base(), {"speed": [5.0, -1.0]})
    with pytest.raises(frw.InputError, match="must be a list"):
        frw.sweep(_base(), {"road_class": "D"})


def test_python_limited_speeds_equal_the_cli_sweep(frw_bin: Path, tmp_path: Path) -> None:
    root = Path(__file__).resolve().parents[2] / "configs"
    # absorbed power and a_w on a random road, the shock peak over a half-round
    cases: list[tuple[str, dict[str, list[Any]], str, dict[str, Any] | None, dict[str, Any] | None]] = [
        (
            "m113_frw.toml",
            {"speed": [4.0, 12.0, 20.0], "road_class": ["D", "E"], "duration": [8.0]},
            "[axes]\nspeed = [4.0, 12.0, 20.0]\nclass = [\"D\", \"E\"]\nduration = [8.0]\n"
            "[ride_limit]\nabsorbed_power = 6.0\na_w = [1.0]\n",
            {"absorbed_power": 6.0, "a_w": [1.0]},
            None,
        ),
        (
            "shock_half_round.toml",
            {"speed": [3.0, 6.0, 9.0]},
            "[axes]\nspeed = [3.0, 6.0, 9.0]\n[shock_limit]\npeak = 2.5\n",
            None,
            {"peak": 2.5},
        ),
    ]
    for base_name, axes, spec_text, ride, shock in cases:
        spec = tmp_path / f"{base_name}.sweep.toml"
        spec.write_text(f"base = {json.dumps(str(root / base_name))}\n{spec_text}")
        out = subprocess.run([str(frw_bin), "sweep", str(spec), "--json"], check=True, capture_output=True, text=True)
        cli = json.loads(out.stdout)["limits"]
        rows = frw.sweep(frw.Scenario.from_file(root / base_name), axes)
        py = frw.limits(rows, ride_limit=ride, shock_limit=shock)
        assert len(py) == len(cli) > 0
        for p, c in zip(sorted(py, key=lambda r: json.dumps(r["group"], sort_keys=True) + r["criterion"]),
                        sorted(cli, key=lambda r: json.dumps(r["group"], sort_keys=True) + r["criterion"]), strict=True):
            assert p == c, (p, c)
    with pytest.raises(frw.InputError, match="absorbed_power must be a positive limit"):
        frw.limits(rows, ride_limit={"absorbed_power": -1.0})
