"""Determinism and faults: bit-identical runs across processes, builds and threads; logs that
survive kills and write errors; readers that reject damaged files."""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

import frw


@pytest.fixture(scope="module")
def bits_debug(root: Path) -> Path:
    """frw-core's `bits` example, unoptimised (a debug build of the model alone, without
    debug info, which changes no instruction the run executes)."""
    env = {**os.environ, "CARGO_PROFILE_DEV_DEBUG": "false"}
    subprocess.run(["cargo", "build", "-p", "frw-core", "--example", "bits"], cwd=root, check=True,
                   capture_output=True, env=env)
    return root / "target" / "debug" / "examples" / "bits"


def _bits(exe: Path) -> list[str]:
    return subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.splitlines()


def test_same_seed_same_bits_across_runs_builds_and_front_ends(frw_bin: Path, bits_debug: Path, root: Path, tmp_path: Path) -> None:
    cfg = root / "configs" / "m113_frw.toml"
    outs = []
    for name in ("release1", "release2"):
        csv = tmp_path / f"{name}.csv"
        subprocess.run([str(frw_bin), "run", str(cfg), "--no-log", "--csv", str(csv)], check=True, capture_output=True)
        outs.append(csv.read_bytes())
    assert outs[0] == outs[1], "two release runs differ"
    data = np.loadtxt(tmp_path / "release1.csv", delimiter=",", skiprows=1)
    run = frw.simulate(frw.Scenario.from_file(cfg))
    for j, name in enumerate(frw.CHANNELS):
        np.testing.assert_array_equal(data[:, j], run[name], err_msg=name)
    # the model unoptimised and optimised (cargo test --release builds the examples), and
    # the wheel, to the bit
    release = root / "target" / "release" / "examples" / "bits"
    if not release.exists():
        subprocess.run(["cargo", "build", "--release", "-p", "frw-core", "--example", "bits"], cwd=root, check=True)
    debug_lines, release_lines = _bits(bits_debug), _bits(release)
    assert len(release_lines) > 1000
    assert debug_lines == release_lines, "debug and release builds differ"
    default = frw.simulate(frw.Scenario())
    wheel = [" ".join(f"{int(v):016x}" for v in row)
             for row in np.column_stack([default[c] for c in frw.CHANNELS]).view(np.uint64)]
    assert wheel == release_lines, "the wheel and the release build differ"


def test_a_killed_run_leaves_the_previous_log(frw_bin: Path, tmp_path: Path) -> None:
    out = tmp_path / "run.mcap"
    out.write_bytes(b"previous complete log")
    sc = tmp_path / "long.toml"
    sc.write_text("[run]\nduration = 5000.0\n")
    proc = subprocess.Popen([str(frw_bin), "run", str(sc), "-o", str(out)], stdout=subprocess.DEVNULL)
    time.sleep(0.5)
    # While it writes, the path still holds the previous file: a reader sees it whole.
    assert out.read_bytes() == b"previous complete log"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert out.read_bytes() == b"previous complete log"


def test_reading_a_log_still_being_written_fails_cleanly(frw_bin: Path, tmp_path: Path) -> None:
    out = tmp_path / "run.mcap"
    sc = tmp_path / "long.toml"
    sc.write_text("[run]\nduration = 5000.0\n")
    proc = subprocess.Popen([str(frw_bin), "run", str(sc), "-o", str(out)], stdout=subprocess.DEVNULL)
    try:
        time.sleep(0.5)
        with pytest.raises(frw.FileError, match="run.mcap"):
            frw.read_log(out)
        r = subprocess.run([str(frw_bin), "spectra", str(out), "--channel", "body_acc"], capture_output=True, text=True)
        assert r.returncode != 0 and "run.mcap" in r.stderr
    finally:
        proc.kill()
        proc.wait()


def _limit_file_size() -> None:
    # 1 MB per file; SIGXFSZ ignored (inherited across exec) so writes fail with EFBIG.
    resource.setrlimit(resource.RLIMIT_FSIZE, (1 << 20, 1 << 20))
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)


def test_a_write_error_mid_run_is_reported_and_cleans_up(frw_bin: Path, root: Path, tmp_path: Path) -> None:
    out = tmp_path / "run.mcap"
    r = subprocess.run(
        [str(frw_bin), "run", str(root / "configs" / "m113_frw.toml"), "-o", str(out)],
        capture_output=True,
        text=True,
        preexec_fn=_limit_file_size,
    )
    assert r.returncode != 0
    assert "run.mcap" in r.stderr and "write" in r.stderr.lower(), r.stderr
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == [], "a temporary file was left behind"


def _good_log(frw_bin: Path, root: Path, tmp_path: Path) -> bytes:
    out = tmp_path / "good.mcap"
    sc = tmp_path / "short.toml"
    sc.write_text("[run]\nduration = 3.0\n")
    subprocess.run([str(frw_bin), "run", str(sc), "-o", str(out)], check=True, capture_output=True)
    return out.read_bytes()


def test_damaged_logs_are_rejected_with_the_file_named(frw_bin: Path, root: Path, tmp_path: Path) -> None:
    good = _good_log(frw_bin, root, tmp_path)
    cases = {
        "truncated.mcap": good[: len(good) // 2],
        "flipped.mcap": good[:2000] + bytes([good[2000] ^ 0xFF]) + good[2001:],
        "empty.mcap": b"",
        "magic.mcap": b"\x89MCAP0\r\n",
    }
    for name, data in cases.items():
        p = tmp_path / name
        p.write_bytes(data)
        with pytest.raises(frw.FrwError, match=name):
            frw.read_log(p)
        r = subprocess.run([str(frw_bin), "spectra", str(p), "--channel", "body_acc"], capture_output=True, text=True)
        assert r.returncode == 1 and name in r.stderr, (name, r.stderr)


def test_csv_readers_reject_rather_than_guess(tmp_path: Path) -> None:
    cases = {
        "nan.csv": "t,body_acc\n0,1\n0.005,nan\n",
        "inf.csv": "t,body_acc\n0,inf\n",
        "dup.csv": "t,body_acc,body_acc\n0,1,2\n",
        "ragged.csv": "t,body_acc\n0,1\n0.005\n",
        "latin1.csv": "t,body_acc\n0,1\n# caf\xe9\n",
    }
    for name, text in cases.items():
        p = tmp_path / name
        p.write_bytes(text.encode("latin-1"))
        with pytest.raises(frw.InputError, match=name):
            frw.read_log(p)
    big = tmp_path / "nonuniform.csv"
    big.write_text("x,z\n0,0\n0.1,0\n0.25,0\n")
    sc = tmp_path / "s.toml"
    sc.write_text('[road]\nprofile = "nonuniform.csv"\n')
    with pytest.raises(frw.InputError, match="not constant"):
        frw.simulate(frw.Scenario.from_file(sc))


def test_runs_are_identical_whatever_the_thread_count() -> None:
    from concurrent.futures import ThreadPoolExecutor

    base = frw.Scenario(mode="paper", duration=3.0)
    axes = {"speed": [5.0, 10.0, 15.0], "seed": [1, 2]}
    serial = frw.sweep(base, axes, executor=ThreadPoolExecutor(1))
    assert frw.sweep(base, axes, executor=ThreadPoolExecutor(2)) == serial
    assert frw.sweep(base, axes, executor=ThreadPoolExecutor(os.cpu_count() or 4)) == serial
