"""Real ride-test data from Python: a logger-style twin written by the CLI, diagnosed
from its measurement description by file, by a description built in code, and by
the CLI, with one result."""

from __future__ import annotations

import json
import subprocess
import tomllib
from pathlib import Path
from typing import Any

import pytest

import frw


@pytest.fixture(scope="module")
def logger_case(tmp_path_factory: pytest.TempPathFactory, frw_bin: Path, root: Path) -> Path:
    out = tmp_path_factory.mktemp("logger")
    model = root / "configs" / "diagnose_nominal.toml"
    subprocess.run(
        [str(frw_bin), "twin", "--model", str(model), "--out", str(out), "--layout", "logger",
         "--effects", "friction", "--duration", "30", "--seed", "4"],
        check=True, capture_output=True,
    )
    return out / "runs" / "case_000_measurement.toml"


def test_python_and_the_cli_give_one_diagnosis_of_a_description(logger_case: Path, frw_bin: Path, root: Path) -> None:
    model_path = root / "configs" / "diagnose_nominal.toml"
    model = frw.Scenario.from_file(model_path)
    options: dict[str, Any] = {"only": ["friction"]}
    by_file = frw.diagnose(model, measurement=logger_case, **options)
    with open(logger_case, "rb") as f:
        spec = tomllib.load(f)
    in_code = frw.diagnose(model, measurement=frw.Measurement(spec, base=logger_case.parent), **options)
    cli = json.loads(subprocess.run(
        [str(frw_bin), "diagnose", "--model", str(model_path), "--measurement", str(logger_case),
         "--only", "friction", "--corrected", str(logger_case.parent / "corrected.toml"), "--json"],
        check=True, capture_output=True, text=True,
    ).stdout)
    assert by_file.verdict["effects"] == ["friction"], by_file.verdict
    for d in (by_file, in_code):
        assert d.verdict["kind"] == cli["verdict"]["kind"]
        assert d.verdict["effects"] == cli["verdict"]["effects"]
        assert d.shrink["chosen_cost"] == pytest.approx(cli["shrink"]["chosen_cost"], rel=1e-9)
        assert [r["start"] for r in d.measurement] == pytest.approx([r["start"] for r in cli["measurement"]], abs=1e-9)
    # the fit run's dropout is reported, and every held-out run scored
    fit = by_file.measurement[0]
    assert fit["role"] == "fit" and len(fit["dropouts"]) == 1
    assert [r["role"] for r in by_file.runs] == ["fit", "holdout"]


def test_a_bad_description_in_code_is_refused_with_the_key(logger_case: Path) -> None:
    with open(logger_case, "rb") as f:
        spec = tomllib.load(f)
    spec["sensors"][1]["unit"] = "mm"  # the pitch gyro
    with pytest.raises(frw.FrwError, match=r"sensors\[1\]\.unit"):
        frw.diagnose(frw.Scenario(contact="bilateral"), measurement=frw.Measurement(spec, base=logger_case.parent))
    with pytest.raises(ValueError, match="not both"):
        frw.diagnose(frw.Scenario(), fit={"t": [0.0]}, measurement=logger_case)
