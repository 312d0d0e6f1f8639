"""frw.sweep: locally, on a real Dask LocalCluster (loopback), and against `frw sweep`."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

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
