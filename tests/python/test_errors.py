"""Bad input raises the documented exception with a useful message."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import frw


def test_exception_hierarchy() -> None:
    assert issubclass(frw.InputError, frw.FrwError) and issubclass(frw.InputError, ValueError)
    assert issubclass(frw.FileError, frw.FrwError) and issubclass(frw.FileError, OSError)


@pytest.mark.parametrize(
    ("text", "needles"),
    [
        ("[vehicle]\nhull_mas = 1.0\n", ["<string>:2", "did you mean `hull_mass`"]),
        ("[run]\nspeed = 'fast'\n", ["<string>:2"]),
        ("[vehicle]\nhull_mass = -3.0\n", ["vehicle.hull_mass", "> 0"]),
        ("[run]\ndt = 0.05\noutput_rate = 20.0\n", ["too large for stability"]),
        ("mode = 'sideways'\n", ["mode"]),
    ],
)
def test_bad_toml(text: str, needles: list[str]) -> None:
    with pytest.raises(frw.InputError) as e:
        frw.Scenario.from_toml(text)
    for n in needles:
        assert n in str(e.value)


def test_bad_keywords_and_values() -> None:
    with pytest.raises(frw.InputError, match="did you mean `speed`"):
        frw.Scenario(sped=3.0)
    with pytest.raises(frw.InputError, match="run.speed"):
        frw.Scenario(speed=-1.0)
    with pytest.raises(frw.InputError, match="no channel `body_ac`.*body_acc"):
        frw.simulate(frw.Scenario(duration=0.5))["body_ac"]
    with pytest.raises(frw.InputError, match="nperseg"):
        frw.spectra.welch(np.zeros(10), 1.0, 64)
    with pytest.raises(frw.InputError, match="road class"):
        frw.road.synthesize("Q")


def test_files(tmp_path: Path) -> None:
    with pytest.raises(frw.FileError, match="missing.toml"):
        frw.Scenario.from_file(tmp_path / "missing.toml")
    with pytest.raises(frw.FileError):
        frw.read_log(tmp_path / "missing.mcap")
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"\x89MCAP0\r\ntruncated")
    with pytest.raises(frw.InputError, match="bad.mcap"):
        frw.read_log(bad)
    csv = tmp_path / "run.csv"
    csv.write_text("t,body_accel\n0,1\n")
    with pytest.raises(frw.InputError, match="did you mean `body_acc`"):
        frw.read_log(csv)
    sc = tmp_path / "s.toml"
    sc.write_text("[road]\nprofile = 'nope.csv'\n")
    with pytest.raises(frw.InputError, match="does not exist"):
        frw.simulate(frw.Scenario.from_file(sc))


def test_scenario_editing_round_trips() -> None:
    sc = frw.Scenario(mode="paper", law="linear", k=1.0e6)
    assert sc["wheel.k"] == 1.0e6
    q = sc.with_(law="quadratic")
    assert q["wheel.law"] == "quadratic" and "k" not in q.to_dict()["wheel"]
    assert frw.Scenario.from_toml(sc.to_toml()) == sc
    assert sc.with_(**{"road.class": "E"})["road.class"] == "E"
