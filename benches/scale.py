"""Scale (issue 17): every figure against a baseline measured in the same run.

    .venv/bin/python benches/scale.py [--quick]

1. One run against hand-written C: `frw run --no-log` on 100 s (whole process, best of
   9, interleaved) against benches/c_rk4.c built here with the system compiler at frw's
   own optimisation and target (`cc -O3 -march=x86-64-v3 -ffp-contract=off`; `cc -O2` as a second row),
   on the same model, road and step; the C program's final state must
   match frw's before the times count.
2. Start-up: the fixed cost of a run, the intercept of wall time against simulated time
   (0.01 s and 10 s runs), and what of it is frw's own (less `frw --version`).
3. Ensemble throughput on one core: eight vehicles on one road, together
   (`frw._frw.run_figures_batch`, the ensemble) against one after another
   (`frw._frw.run_figures`), one thread, best of 5.
4. Sweep memory and time: `frw sweep -o rows.csv` of 100, 1 000 and 10 000 runs
   (peak RSS by GNU time), and 10 000 runs of 100 s over vehicle parameters on 2 threads.

The tables go to docs/benchmarks.md (section "scale"), with the date and the machine.
"""

from __future__ import annotations

import argparse
import os
import re
import struct
import subprocess
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

# numpy's BLAS threads would otherwise spin on the cores the runs are timed on
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import frw  # noqa: E402
from frw import _frw  # noqa: E402
from report import machine, write_section  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
FRW_BIN = Path(os.environ.get("FRW_BIN", ROOT / "target" / "release" / "frw"))


def best(f: Callable[[], Any], repeat: int) -> float:
    out = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        out = min(out, time.perf_counter() - t0)
    return out


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(FRW_BIN), *args], check=True, capture_output=True, text=True)


def c_case(sc: frw.Scenario, path: Path) -> np.ndarray:
    """Writes the C program's input for `sc`; returns frw's final state."""
    d = sc.to_dict()
    v, w = d["vehicle"], d["wheel"]

    def per(k: str) -> list[float]:
        return [float(x) for x in np.broadcast_to(np.asarray(v[k], dtype=float), (5,))]

    r = frw.simulate(sc)
    x, z = _frw.scenario_road(sc._native)
    l = per("stations")
    head = [v["hull_mass"], v["pitch_inertia"], *per("wheel_mass"), *per("suspension_stiffness"),
            *per("suspension_damping"), *per("wheel_damping"), *l, *r.static_load, *r.delta0,
            w.get("k1", 2.01e5), w.get("k2", 3.47e7), sc["run.speed"], sc["run.dt"],
            round(sc["run.duration"] / sc["run.dt"]), x[0] - l[4], x[0], x[1] - x[0], len(z)]
    path.write_bytes(struct.pack(f"<{len(head)}d", *head) + np.asarray(z, dtype="<f8").tobytes())
    # the state's first nine entries are channels (the wheels' speeds are not)
    names = ["body_z", "pitch"] + [f"wheel_z_{i}" for i in range(1, 6)] + ["body_vz", "pitch_rate"]
    return np.array([r[n][-1] for n in names])


def against_c(tmp: Path, quick: bool) -> list[str]:
    cc = os.environ.get("CC", "cc")
    # like for like first: frw's release build is opt-level 3 for x86-64-v3
    # (.cargo/config.toml), and Rust never contracts a*b + c into an FMA, which GCC does
    # by default once the target has FMA (the final states then differ by 1e-4); the
    # plain -O2 build is kept as a second row
    flags = {
        "-O3 -march=x86-64-v3 -ffp-contract=off": ["-O3", "-march=x86-64-v3", "-ffp-contract=off"],
        "-O2": ["-O2"],
    }
    exes = {}
    for name, fl in flags.items():
        exes[name] = tmp / f"c_rk4{fl[0]}"
        subprocess.run([cc, *fl, "-o", str(exes[name]), str(ROOT / "benches" / "c_rk4.c"), "-lm"], check=True)
    exe = exes["-O3 -march=x86-64-v3 -ffp-contract=off"]
    version = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    law = "[wheel]\nlaw = \"quadratic\"\ncontact = \"unilateral\"\n"
    spec = tmp / "run100.toml"
    spec.write_text(law + "[run]\nduration = 100.0\n")
    sc = frw.Scenario.from_file(spec)
    case = tmp / "case.bin"
    want = c_case(sc, case)
    out = subprocess.run([str(exe), str(case)], check=True, capture_output=True, text=True).stdout.split()
    got = np.array([float(v) for v in out[: len(want)]])
    scale = np.maximum(np.abs(want), 1e-12)
    agree = float(np.max(np.abs(got - want) / scale))
    t_frw = float("inf")
    t_c = {name: float("inf") for name in exes}
    for _ in range(3 if quick else 9):  # interleaved
        t_frw = min(t_frw, best(lambda: run("run", str(spec), "--no-log"), 1))
        for name, e in exes.items():
            t_c[name] = min(t_c[name], best(lambda: subprocess.run([str(e), str(case)], check=True, capture_output=True), 1))
    # start-up: intercept of wall time against simulated time, and frw's own share of it
    short, ten = tmp / "short.toml", tmp / "ten.toml"
    short.write_text(law + "[run]\nduration = 0.01\n")
    ten.write_text(law + "[run]\nduration = 10.0\n")
    n = 10 if quick else 40
    t_short = best(lambda: run("run", str(short), "--no-log"), n)
    t_ten = best(lambda: run("run", str(ten), "--no-log"), n // 4)
    t_version = best(lambda: run("--version"), n)
    per_s = (t_ten - t_short) / (10.0 - 0.01)
    intercept = t_short - 0.01 * per_s
    return [
        "| what | frw | baseline | ratio | target |",
        "|---|---|---|---|---|",
        *(
            f"| `frw run --no-log`, 100 s (whole process, best of {3 if quick else 9}, interleaved) | {1e3 * t_frw:.1f} ms | "
            f"C RK4 `cc {name}` ({version}): {1e3 * t:.1f} ms | **{t_frw / t:.2f}×** | "
            f"{'≤ 1.0× (equal optimisation and target)' if i == 0 else '— (the weaker C build, for reference)'} |"
            for i, (name, t) in enumerate(t_c.items())
        ),
        f"| the C program's final state against frw's | largest relative difference {agree:.1e} | | | same model |",
        f"| fixed start-up of a run (intercept of wall time against simulated time) | {1e3 * intercept:.2f} ms | "
        f"`frw --version` {1e3 * t_version:.2f} ms | frw's own {1e3 * (intercept - t_version):.2f} ms | < 2 ms |",
        f"| marginal cost | {1e3 * per_s:.2f} ms per simulated second ({1e9 * per_s * 5e-4:.0f} ns per 0.5 ms step, statistics and comfort streamed) | | | |",
    ]


def criterion_ms(group: str) -> dict[str, float]:
    """Median times (ms) of the criterion benchmarks of `group` (`cargo bench -p frw-bench --bench simulate`)."""
    out = subprocess.run(["cargo", "bench", "-q", "-p", "frw-bench", "--bench", "simulate", "--", group],
                         cwd=ROOT, check=True, capture_output=True, text=True).stdout
    times: dict[str, float] = {}
    name = ""
    for line in out.splitlines():
        if line.startswith(group):
            name = line.split("/", 1)[1].strip()
        m = re.search(r"time:\s+\[\S+ \S+ (\S+) (\S+) \S+ \S+\]", line)
        if m and name:
            value, unit = float(m.group(1)), m.group(2)
            times[name] = value * {"ns": 1e-6, "µs": 1e-3, "us": 1e-3, "ms": 1.0, "s": 1e3}[unit]
    return times


def ensemble(quick: bool) -> list[str]:
    base = frw.Scenario(duration=10.0)
    grid = _frw.Grid(base._native, {"hull_mass": [4200.0, 4600.0, 5000.0, 5400.0], "suspension_damping": [15e3, 25e3]})
    points = [grid.point(i) for i in range(len(grid))]
    rows_alone = [_frw.run_figures(p) for p in points]
    rows_together = _frw.run_figures_batch(points)
    same = rows_alone == rows_together
    r = 2 if quick else 5
    t_alone = best(lambda: [_frw.run_figures(p) for p in points], r)
    t_together = best(lambda: _frw.run_figures_batch(points), r)
    c = criterion_ms("8 vehicles x 10 s, one thread")
    bare = c.get("one after another, no sink work", float("nan")) / c.get("ensemble, no sink work", float("nan"))
    return [
        "| what | ensemble | one after another | ratio | target |",
        "|---|---|---|---|---|",
        f"| the integrator: 8 vehicles × 10 s on one road, one thread, samples built but not analysed (criterion medians) | "
        f"{c.get('ensemble, no sink work', float('nan')):.1f} ms | {c.get('one after another, no sink work', float('nan')):.1f} ms | **{bare:.2f}×** | ≥ 2.5× (goal 4×) |",
        f"| the same with statistics, ISO 2631-1 comfort and absorbed power streamed per vehicle (`_frw.run_figures_batch` against `_frw.run_figures`, best of {r}) | "
        f"{1e3 * t_together:.1f} ms | {1e3 * t_alone:.1f} ms | **{t_alone / t_together:.2f}×** | |",
        f"| the rows, ensemble against alone | {'identical' if same else 'DIFFERENT'} | | | bit for bit |",
    ]


def peak_rss_mb(args: list[str]) -> tuple[float, float]:
    t0 = time.perf_counter()
    out = subprocess.run(["/usr/bin/time", "-f", "%M", *args], check=True, capture_output=True, text=True)
    return int(out.stderr.strip().splitlines()[-1]) / 1024.0, time.perf_counter() - t0


def sweeps(tmp: Path, quick: bool) -> list[str]:
    (tmp / "base2.toml").write_text("[run]\nduration = 2.0\n")
    (tmp / "base100.toml").write_text("[run]\nduration = 100.0\n")
    lines = ["| sweep | runs | peak memory | wall time | note |", "|---|---|---|---|---|"]
    sizes = (100, 1000) if quick else (100, 1000, 10000)
    for n in sizes:
        spec = tmp / f"s{n}.toml"
        spec.write_text(
            'base = "base2.toml"\n[axes]\n'
            f'"vehicle.suspension_damping" = {{ start = 15000.0, stop = 30000.0, num = {n // 10} }}\n'
            '"vehicle.hull_mass" = { start = 4500.0, stop = 5500.0, num = 10 }\n'
        )
        mb, t = peak_rss_mb([str(FRW_BIN), "sweep", str(spec), "-o", str(tmp / "rows.csv")])
        lines.append(f"| 2 s runs over hull mass × suspension damping, `-o rows.csv` | {n} | {mb:.1f} MB | {t:.2f} s | rows streamed |")
    n_big = 1000 if quick else 10000
    big = tmp / "big.toml"
    big.write_text(
        'base = "base100.toml"\n[axes]\n'
        f'"vehicle.suspension_damping" = {{ start = 15000.0, stop = 30000.0, num = {n_big // 100} }}\n'
        '"vehicle.hull_mass" = { start = 4500.0, stop = 5500.0, num = 10 }\n'
        '"vehicle.suspension_stiffness" = { start = 80000.0, stop = 130000.0, num = 10 }\n'
    )
    mb, t = peak_rss_mb([str(FRW_BIN), "sweep", str(big), "--threads", "2", "-o", str(tmp / "rows.csv")])
    lines.append(f"| **100 s runs over three vehicle parameters, 2 threads** | {n_big} | {mb:.1f} MB | **{t:.1f} s** | target < 2 min for 10 000 |")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer repeats and a 1 000-run sweep (a smoke test)")
    args = ap.parse_args()
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "frw-cli"], cwd=ROOT, check=True)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        parts = [f"Measured {machine()}.", "", "**One run against C, and start-up**", "", *against_c(tmp, args.quick), "",
                 "**Ensemble integration**", "", *ensemble(args.quick), "", "**Sweeps**", "", *sweeps(tmp, args.quick)]
    text = "\n".join(parts)
    print(text)
    if not args.quick:
        write_section("scale", "Scale: one run, the ensemble, sweeps (`benches/scale.py`)", text)


if __name__ == "__main__":
    main()
