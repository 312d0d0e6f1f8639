"""Bad input raises the documented exception with a useful message."""

from __future__ import annotations

import subprocess
from pathlib import Path
from typing import Any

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


@pytest.mark.parametrize(
    ("python", "cli"),
    [
        ({"hidden": "none", "duration": 5.0}, ["--effects", "none", "--duration", "5"]),
        ({"hidden": "bump_stp"}, ["--effects", "bump_stp"]),
    ],
)
def test_twin_options_are_refused_alike_by_both_front_ends(
    python: dict[str, Any], cli: list[str], frw_bin: Path, root: Path, tmp_path: Path
) -> None:
    """The twin's options are checked once, in the library: Python's message is the CLI's."""
    model = root / "configs" / "diagnose_nominal.toml"
    with pytest.raises(frw.InputError) as e:
        frw.twin(frw.Scenario.from_file(model), **python)
    out = subprocess.run([str(frw_bin), "twin", "--model", str(model), "--out", str(tmp_path), *cli],
                         capture_output=True, text=True)
    assert out.returncode != 0
    message = str(e.value)
    assert "invalid value for" in message
    assert message in out.stderr, (message, out.stderr)


def test_diagnosis_options_are_refused_alike_by_both_front_ends(frw_bin: Path, root: Path, tmp_path: Path) -> None:
    """An unknown candidate and a threshold out of range: one message, from the library."""
    model = root / "configs" / "diagnose_nominal.toml"
    sc = frw.Scenario.from_file(model)
    _, fit, holdout = frw.twin(sc, "none", seed=2, duration=20.0)
    files = []
    for name, run in (("fit", fit), ("holdout", holdout)):
        p = tmp_path / f"{name}.csv"
        names = list(run)
        np.savetxt(p, np.column_stack([run[n] for n in names]), delimiter=",", header=",".join(names), comments="")
        files.append(p)
    for python, cli in (({"only": ["bump_stp"]}, ["--only", "bump_stp"]), ({"threshold": 2.0}, ["--threshold", "2"])):
        with pytest.raises(frw.InputError) as e:
            frw.diagnose(sc, files[0], files[1], **python)
        out = subprocess.run([str(frw_bin), "diagnose", "--model", str(model), "--fit", str(files[0]),
                              "--holdout", str(files[1]), "--corrected", str(tmp_path / "c.toml"), *cli],
                             capture_output=True, text=True)
        assert out.returncode != 0
        # the library's own sentence, whatever prefix Python's option reader puts before it
        core = str(e.value).removeprefix("diagnose options: ")
        assert core in out.stderr, (core, out.stderr)
