"""`frw diagnose` on runs from an independent truth: a NumPy implementation of MODEL.md's
paper-mode equations, written apart from frw's Rust, with a hidden effect in a form the
library does not have.

    .venv/bin/python benches/independent.py [--cases 2] [--duration 60]

The hidden effect is a **progressive** (smooth) bump stop: F = k_p·max(0, |defl| − c)²,
signed, engaging quadratically instead of the library's piecewise-linear spring. Null
cases hide nothing. Each truth run is integrated by RK4 at 0.5 ms on a class-D road from
`frw.road.synthesize`. The base parameters are off by up to ±5 %. Accelerations are
central differences of the velocity states at 2 kHz. Every channel is anti-alias
decimated to 200 Hz by `scipy.signal.decimate`, and 2 % coloured noise is added. The
nominal model is `configs/paper_nonlinear.toml`, and `frw diagnose` runs in its own
process on the CSV files.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import scipy.signal

import frw
from numpy_model import Vec, linear_road, paper_rhs, rk4_step

ROOT = Path(__file__).resolve().parent.parent
FRW = ROOT / "target" / "release" / "frw"
MODEL = ROOT / "configs" / "paper_nonlinear.toml"
CHANNELS = ["body_acc", "pitch_rate"] + [f"defl_{i}" for i in range(1, 6)] + [f"wheel_acc_{i}" for i in range(1, 6)]


def truth_run(rng: np.random.Generator, factors: Vec, stop: tuple[float, float] | None, speed: float, seed: int, duration: float) -> dict[str, Vec]:
    names = ("mb", "inertia", "ks", "cs", "k1", "k2", "cw")
    nominal = (5109.0, 12856.0, 104000.0, 22520.0, 2.01e5, 3.47e7, 300.0)
    p = {k: v * f for k, v, f in zip(names, nominal, factors, strict=True)}
    p["mw"] = 113.5
    l = np.array([1.35, 0.69, 0.02, -0.66, -1.32])
    dt = 5e-4
    lead = 10.0
    x, z = frw.road.synthesize("D", speed * duration + 20.0 + lead, "fwn", seed, 0.025)
    z = z * np.clip((x - x[0] - (l[0] - l[-1])) / lead, 0.0, 1.0) ** 2  # start at rest
    road = linear_road(x, z, speed, l)

    def progressive(defl: Vec) -> Vec:
        assert stop is not None
        c, kp = stop
        over = np.maximum(np.abs(defl) - c, 0.0)
        out: Vec = np.sign(defl) * kp * over * over
        return out

    rhs = paper_rhs(p, l, road, progressive if stop is not None else None)

    n = round(duration / dt)
    y = np.zeros(14)
    rec = np.empty((n + 1, 14))
    zr1 = np.empty(n + 1)
    for s in range(n + 1):
        t = s * dt
        rec[s] = y
        zr1[s] = road(t)[0][0]
        if s == n:
            break
        y = rk4_step(rhs, t, y, dt)
    acc = np.gradient(rec[:, 7:], dt, axis=0)
    clean = {
        "body_acc": acc[:, 0],
        "pitch_rate": rec[:, 8],
        **{f"defl_{i + 1}": rec[:, 2 + i] - rec[:, 0] - l[i] * rec[:, 1] for i in range(5)},
        **{f"wheel_acc_{i + 1}": acc[:, 2 + i] for i in range(5)},
    }
    q = 10  # 2 kHz -> 200 Hz
    out: dict[str, Vec] = {"t": (np.arange(0, n + 1, q) * dt).astype(np.float64), "speed": np.full((n // q) + 1, speed)}
    out["road_1"] = scipy.signal.decimate(zr1, q, ftype="fir", zero_phase=True)
    b_, a_ = scipy.signal.butter(1, 20.0, fs=200.0)
    for name in CHANNELS:
        v = scipy.signal.decimate(clean[name], q, ftype="fir", zero_phase=True)
        noise = scipy.signal.lfilter(b_, a_, rng.standard_normal(v.size))
        out[name] = v + 0.02 * np.std(v) * noise / np.std(noise)
    return out


def write(path: Path, cols: dict[str, Vec]) -> None:
    names = list(cols)
    np.savetxt(path, np.column_stack([cols[k] for k in names]), delimiter=",", header=",".join(names), comments="", fmt="%.9g")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", type=int, default=2, help="cases per kind (progressive stop, none)")
    ap.add_argument("--duration", type=float, default=60.0)
    a = ap.parse_args()
    subprocess.run(["cargo", "build", "--release", "--bin", "frw"], cwd=ROOT, check=True)
    ok = 0
    total = 0
    with tempfile.TemporaryDirectory() as tmp:
        for kind in ("progressive_stop", "none"):
            for k in range(a.cases):
                rng = np.random.default_rng(100 + 10 * k + (kind == "none"))
                factors = 1.0 + 0.05 * (2.0 * rng.random(7) - 1.0)
                # travel ~1.3x the RMS deflection of paper mode on class D; ~3e8 N/m^2
                stop = (0.012 + 0.004 * rng.random(), 2e8 + 2e8 * rng.random()) if kind != "none" else None
                files = []
                for tag, speed in (("fit", 8.0 + 3.0 * rng.random()), ("holdout", 12.0 + 3.0 * rng.random())):
                    cols = truth_run(rng, factors, stop, speed, int(rng.integers(1, 10**6)), a.duration)
                    p = Path(tmp) / f"{kind}_{k}_{tag}.csv"
                    write(p, cols)
                    files.append(p)
                out = subprocess.run(
                    [str(FRW), "diagnose", "--model", str(MODEL), "--fit", str(files[0]), "--holdout", str(files[1]),
                     "--corrected", str(Path(tmp) / "c.toml"), "--json"],
                    capture_output=True, text=True,
                )
                if out.returncode != 0:
                    print(f"{kind} {k}: REFUSED {out.stderr.strip().splitlines()[-1]}")
                    total += 1
                    continue
                d: dict[str, Any] = json.loads(out.stdout)
                v = d["verdict"]
                want = ["bump_stop"] if kind != "none" else []
                hit = v["effects"][:1] == want and (kind != "none" or v["kind"] != "effect")
                ok += hit
                total += 1
                extra = ""
                if kind != "none" and stop is not None:
                    extra = f"  true travel {1e3 * stop[0]:.1f} mm"
                    for p in d["params"]:
                        if p["key"] == "effects.bump_stop.compression":
                            extra += f", fitted {1e3 * p['value']:.1f} mm"
                print(
                    f"{kind} {k}: verdict {v['kind']} {'+'.join(v['effects']) or '-'} (conf {v['confidence']:.2f}), "
                    f"held-out {d['shrink']['nominal_cost']:.4f} -> {d['shrink']['chosen_cost']:.4f}{extra}  "
                    f"{'ok' if hit else 'MISS'}",
                    flush=True,
                )
    print(f"\n{ok}/{total} as expected")
    return 0 if ok == total else 1


if __name__ == "__main__":
    sys.exit(main())
