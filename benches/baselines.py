"""frw against two baselines of the same model and road, in one go on this machine.

    .venv/bin/python benches/baselines.py [--seconds 10]

Baselines: scipy.integrate.solve_ivp (RK45, rtol=1e-8, atol=1e-10, max_step = 5 ms) and a
fixed-step NumPy RK4 (dt = 0.5 ms, the state vectorised), both on the exact road frw uses
(read from frw, linearly interpolated, the same station delays). The model is paper mode
with the quadratic wheel (bilateral). Results must agree (RMS of body_acc within 1 %)
before the times are compared. Also printed: peak memory of 100 s and 1000 s CLI runs
streaming to MCAP and what the log adds to their wall time, the 1- vs 2-thread sweep speed-up, 1 vs 2 Dask workers, and four
Python threads against four calls in a row.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import tempfile
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.integrate import solve_ivp

import frw
from frw import _frw
from numpy_model import linear_road, paper_rhs, rk4_step
from report import machine, write_section

ROOT = Path(__file__).resolve().parents[1]
FRW_BIN = Path(os.environ.get("FRW_BIN", ROOT / "target" / "release" / "frw"))
Vec = npt.NDArray[np.float64]


def model_rhs(sc: frw.Scenario) -> tuple[Callable[[float, Vec], Vec], Callable[[float], tuple[Vec, Vec]]]:
    """The paper-mode equations of docs/model.md in NumPy, on frw's own road samples."""
    v = sc.to_dict()["vehicle"]
    w = sc.to_dict()["wheel"]

    def per(k: str) -> Vec:
        return np.broadcast_to(np.asarray(v[k], dtype=float), (5,)).copy()

    p = {
        "mb": v["hull_mass"], "inertia": v["pitch_inertia"], "mw": per("wheel_mass"), "ks": per("suspension_stiffness"),
        "cs": per("suspension_damping"), "cw": per("wheel_damping"), "k1": w.get("k1", 2.01e5), "k2": w.get("k2", 3.47e7),
    }
    l = np.asarray(v["stations"], dtype=float)
    x, z = _frw.scenario_road(sc._native)
    road = linear_road(x, z, sc["run.speed"], l)
    return paper_rhs(p, l, road), road


def numpy_rk4(rhs: Callable[[float, Vec], Vec], t_end: float, dt: float, every: int) -> tuple[Vec, Vec]:
    y = np.zeros(14)
    n = round(t_end / dt)
    ts, acc = [], []
    for s in range(n + 1):
        t = s * dt
        if s % every == 0:
            ts.append(t)
            acc.append(rhs(t, y)[7])
        if s == n:
            break
        y = rk4_step(rhs, t, y, dt)
    return np.array(ts), np.array(acc)


def timed(f: Callable[[], Any], repeat: int = 1) -> tuple[float, Any]:
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t0)
    return best, out


def peak_rss_mb(args: list[str]) -> float:
    """Peak resident memory of a command, by GNU time (os.wait4 would count the forked
    Python image before exec)."""
    out = subprocess.run(["/usr/bin/time", "-f", "%M", *args], check=True, capture_output=True, text=True)
    return int(out.stderr.strip().splitlines()[-1]) / 1024.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated seconds for the baselines")
    args = ap.parse_args()
    lines: list[str] = []

    def emit(text: str = "") -> None:
        print(text)
        lines.extend(text.splitlines() or [""])

    T = args.seconds
    sc = frw.Scenario(mode="paper", law="quadratic", duration=T)
    rhs, _ = model_rhs(sc)
    emit(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy {np.__version__}")
    emit(f"model: paper mode, quadratic FRW, class D, 10 m/s; {T} s simulated; output 200 Hz\n")

    t_frw, run = timed(lambda: frw.simulate(sc), repeat=5)
    a_frw = run["body_acc"]
    t_np, (_, a_np) = timed(lambda: numpy_rk4(rhs, T, 5e-4, 10))
    t_eval = run.t
    t_ivp, sol = timed(lambda: solve_ivp(rhs, (0.0, T), np.zeros(14), method="RK45", t_eval=t_eval, rtol=1e-8, atol=1e-10, max_step=5e-3))
    a_ivp = np.array([rhs(t, sol.y[:, k])[7] for k, t in enumerate(sol.t)])

    def rms(a: Vec) -> float:
        return float(np.sqrt(np.mean(a**2)))

    rows = [("frw (Rust RK4, dt 0.5 ms)", t_frw, rms(a_frw)), ("NumPy RK4 (dt 0.5 ms)", t_np, rms(a_np)), ("solve_ivp RK45 (rtol 1e-8)", t_ivp, rms(a_ivp))]
    emit(f"{'engine':<30} {'s per sim s':>12} {'x frw':>10} {'body_acc RMS':>14} {'vs frw':>8}")
    for name, t, r in rows:
        emit(f"{name:<30} {t / T:>12.3e} {t / t_frw:>10.0f} {r:>14.6f} {100 * (r / rows[0][2] - 1):>+7.3f}%")
    agree = all(abs(r / rows[0][2] - 1) < 0.01 for _, _, r in rows)
    emit(f"agreement within 1 %: {agree}; solve_ivp / frw = {t_ivp / t_frw:.0f}x (target >= 1000x)\n")

    with tempfile.TemporaryDirectory() as d:
        for dur in (100.0, 1000.0):
            p = Path(d) / f"s{int(dur)}.toml"
            p.write_text(f"[run]\nduration = {dur}\n")
            log = Path(d) / "log.mcap"
            mb = peak_rss_mb([str(FRW_BIN), "run", str(p), "-o", str(log)])
            size = log.stat().st_size / 1e6
            emit(f"peak memory, {dur:>6.0f} s run streaming to MCAP: {mb:7.1f} MB (log {size:.1f} MB)")
            runs = {"none": ["--no-log"], "protobuf": ["-o", str(log)], "json": ["-o", str(log), "--encoding", "json"]}
            cli_t: dict[str, float] = {}
            sizes: dict[str, float] = {}
            for k, a in runs.items():
                cli_t[k] = timed(partial(subprocess.run, [str(FRW_BIN), "run", str(p), *a], check=True, capture_output=True), repeat=5)[0]
                sizes[k] = log.stat().st_size / 1e6 if k != "none" else 0.0
            for enc in ("protobuf", "json"):
                emit(
                    f"frw run, {dur:>6.0f} s, {enc:>8} log{' (default)' if enc == 'protobuf' else ''}: {cli_t[enc]:.3f} s against {cli_t['none']:.3f} s without: "
                    f"logging adds {100 * (cli_t[enc] / cli_t['none'] - 1):.0f} % (target < 50 %); log {sizes[enc]:.1f} MB"
                )
        spec = Path(d) / "sweep.toml"
        spec.write_text(f'base = "{ROOT / "configs" / "m113_frw.toml"}"\n[axes]\nspeed = [5.0, 7.5, 10.0, 12.5]\nclass = ["B", "C", "D", "E"]\nseed = [1, 2]\n')
        times = {}
        for threads in (1, 2):
            times[threads], _ = timed(lambda: subprocess.run([str(FRW_BIN), "sweep", str(spec), "--threads", str(threads)], check=True, capture_output=True), repeat=3)
        emit(f"\nfrw sweep, 32 runs of 30 s: 1 thread {times[1]:.2f} s, 2 threads {times[2]:.2f} s, speed-up {times[1] / times[2]:.2f}x")

    base = frw.Scenario(duration=30.0)
    axes = {"speed": [5.0, 7.5, 10.0, 12.5], "road_class": ["B", "C", "D", "E"], "seed": [1, 2]}
    from distributed import Client, LocalCluster

    dask_t = {}
    for workers in (1, 2):
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None) as cl, Client(cl) as client:  # type: ignore[no-untyped-call]
            ex = client.get_executor()
            frw.sweep(base, {"speed": [5.0]}, executor=ex)  # warm the workers
            dask_t[workers], _ = timed(lambda: frw.sweep(base, axes, executor=ex), repeat=2)
    emit(f"frw.sweep on Dask, 32 runs: 1 worker {dask_t[1]:.2f} s, 2 workers {dask_t[2]:.2f} s, speed-up {dask_t[1] / dask_t[2]:.2f}x")

    from concurrent.futures import ThreadPoolExecutor

    scs = [frw.Scenario(duration=100.0, seed=s) for s in range(4)]
    t_seq, _ = timed(lambda: [frw.simulate(s) for s in scs], repeat=3)
    with ThreadPoolExecutor(4) as pool:
        t_par, _ = timed(lambda: list(pool.map(frw.simulate, scs)), repeat=3)
    emit(f"frw.simulate x4 (100 s each): in a row {t_seq:.3f} s, 4 threads {t_par:.3f} s, ratio {t_seq / t_par:.2f}x")

    write_section("baselines", "Baselines: scipy, NumPy, logs, threads, Dask (`benches/baselines.py`)",
                  f"Measured {machine()}.\n\n```\n" + "\n".join(lines) + "\n```")


if __name__ == "__main__":
    main()
