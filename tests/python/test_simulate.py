"""frw.simulate against the CLI's MCAP log, the road check and Table 3 against the CLI."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

import frw


def _cli(frw_bin: Path, *args: str) -> dict:  # type: ignore[type-arg]
    out = subprocess.run([str(frw_bin), *args, "--json"], check=True, capture_output=True, text=True)
    result: dict = json.loads(out.stdout)  # type: ignore[type-arg]
    return result


def test_simulate_equals_the_cli_log_read_with_the_mcap_package(frw_bin: Path, root: Path, tmp_path: Path) -> None:
    cfg = root / "configs" / "m113_frw.toml"
    log = tmp_path / "run.mcap"
    cli = _cli(frw_bin, "run", str(cfg), "-o", str(log), "--encoding", "json")
    run = frw.simulate(frw.Scenario.from_file(cfg))
    cols: dict[str, list[float]] = {}
    with open(log, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        for _, channel, message in reader.iter_messages(topics=["/state"]):
            for k, v in json.loads(message.data).items():
                cols.setdefault(k, []).append(v)
    assert set(cols) == set(frw.CHANNELS)
    # The log carries 7 significant digits (t: 12; the contact flags as integers): each value
    # is the simulation's, correctly rounded, as Python's own formatting rounds it.
    for name in frw.CHANNELS:
        digits = 12 if name == "t" else 7
        want = [float(f"{v:.{digits - 1}e}") for v in run[name]]
        assert cols[name] == want, name
    assert all(type(v) is int for i in range(1, 6) for v in cols[f"contact_{i}"])
    # Metrics agree with the CLI's.
    m = run.metrics()
    for name, v in cli["metrics"].items():
        assert abs(m["channels"][name]["rms"] - v["rms"]) <= 1e-12 * max(abs(v["rms"]), 1e-300)
    assert abs(m["comfort"]["cg"]["a_w"] - cli["comfort"]["cg"]["a_w"]) < 1e-12
    np.testing.assert_allclose(run.static_load, cli["static_loads"]["W"], rtol=1e-15)
    back = frw.read_log(log)
    for name in frw.CHANNELS:
        np.testing.assert_array_equal(back[name], np.array(cols[name], dtype=float), err_msg=name)
    assert back.scenario == run.scenario
    np.testing.assert_array_equal(back.static_load, run.static_load)


def test_a_protobuf_log_decodes_with_the_mcap_protobuf_package(frw_bin: Path, root: Path, tmp_path: Path) -> None:
    # An independent decoder: mcap-protobuf-support builds the message class from the
    # FileDescriptorSet in the schema record, as Foxglove does.
    from mcap_protobuf.decoder import DecoderFactory

    cfg = root / "configs" / "m113_frw.toml"
    log = tmp_path / "run.mcap"
    cli = _cli(frw_bin, "run", str(cfg), "-o", str(log))
    assert cli["outputs"]["encoding"] == "protobuf"  # the default
    run = frw.simulate(frw.Scenario.from_file(cfg))
    cols: dict[str, list[float]] = {}
    with open(log, "rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        for schema, _, _, proto in reader.iter_decoded_messages(topics=["/state"]):
            assert schema is not None and schema.name == "frw.State" and schema.encoding == "protobuf"
            for name in frw.CHANNELS:
                cols.setdefault(name, []).append(getattr(proto, name))
    np.testing.assert_array_equal(np.array(cols["t"]), run["t"])
    for name in frw.CHANNELS[1:]:
        np.testing.assert_array_equal(np.array(cols[name], dtype=np.float32), run[name].astype(np.float32), err_msg=name)
    back = frw.read_log(log)
    for name in frw.CHANNELS:
        np.testing.assert_array_equal(back[name], np.array(cols[name], dtype=float), err_msg=name)


def test_road_check_and_table_3_equal_the_cli(frw_bin: Path, root: Path, tmp_path: Path) -> None:
    x, z = frw.road.synthesize("C", 1000.0, "harmonic", 4, 0.025)
    py = frw.road.psd_check(z, 0.025, "C")
    cli = _cli(frw_bin, "road", "--class", "C", "--length", "1000", "--method", "harmonic", "--seed", "4", "-o", str(tmp_path / "r.csv"))
    assert py["max_band_deviation_db"] == cli["max_band_deviation_db"]
    disk = np.loadtxt(tmp_path / "r.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(disk[:, 1], z)
    sc = frw.Scenario.from_file(root / "configs" / "paper_linear.toml")
    modes = frw.modal.modes(sc, wheel_stiffness=6.24e5)
    cli_modes = _cli(frw_bin, "modes", str(root / "configs" / "paper_linear.toml"), "--wheel-stiffness", "6.24e5")
    assert [m["freq_hz"] for m in modes["undamped"]] == [m["freq_hz"] for m in cli_modes["undamped"]]
    labels = {m["label"]: m["freq_hz"] for m in modes["undamped"]}
    assert abs(labels["hull bounce"] - 1.485) < 0.005
    assert abs(labels["hull pitch"] - 0.886) < 0.005


def test_threads_run_in_parallel_safely() -> None:
    from concurrent.futures import ThreadPoolExecutor

    scs = [frw.Scenario(mode="paper", duration=3.0, seed=s) for s in range(4)]
    with ThreadPoolExecutor(4) as ex:
        runs = list(ex.map(frw.simulate, scs))
    for sc, r in zip(scs, runs, strict=True):
        np.testing.assert_array_equal(r["body_acc"], frw.simulate(sc)["body_acc"])


def test_linear_model_matches_its_analytic_rms() -> None:
    sc = frw.Scenario(mode="paper", law="linear", duration=400.0, lead_in=0.0)
    run = frw.simulate(sc)
    f = np.concatenate([np.arange(1, 20_001) * 0.0025, np.arange(50.02, 1600.0, 0.02)])
    rms = frw.modal.response_rms(sc, f)
    for name in ("body_acc", "pitch_acc", "defl_1", "dyn_load_3"):
        measured = float(np.sqrt(np.mean(run[name] ** 2)))
        assert abs(measured / rms[name] - 1) < 0.05, name


def test_pandas_and_comfort() -> None:
    run = frw.simulate(frw.Scenario(duration=5.0))
    df = run.to_pandas()
    assert list(df.columns) == frw.CHANNELS[1:] and df.index.name == "t"
    c = frw.comfort.evaluate(run["body_acc"], run.fs)
    assert c["a_w"] == run.metrics()["comfort"]["cg"]["a_w"]
    assert abs(abs(frw.comfort.wk(np.array([8.0]))[0]) - 1.036) < 0.005
    fit = frw.wheel.fit(*np.loadtxt(Path(__file__).parents[2] / "data" / "frw_load_deflection_synthetic.csv", delimiter=",", comments="#", skiprows=4, unpack=True))
    assert fit["quadratic"]["adj_r_squared"] > fit["linear"]["adj_r_squared"]
