"""The road as an unknown: verdicts without the road channel against verdicts with it,
and the estimated road against the truth.

    .venv/bin/python benches/road_estimate.py [--per-effect 2] [--classes D,E]
        [--effects none,bump_stop,friction,damper_asymmetry] [--independent DIR]
        [--keep DIR] [--write-docs]

Every case is diagnosed twice by `frw diagnose --json`, each in its own process: with its
road channel, and with `--road estimate`, which estimates the road from the vehicle's own
channels and only compares the road channel with the estimate (the same verdict machinery
as a run whose file has no road column). The cases are

- twins (`frw twin`, configs/diagnose_nominal.toml) on each road class of `--classes`:
  their road channel is the true road through the logger's filter, so the estimate is
  scored against it: per 1/3-octave band that the estimate calls resolved, between 0.5 and
  20 Hz, its PSD (the estimate's own plus its posterior error) against the channel's
  (scipy.signal.welch, 8-s segments), in dB; and its time history in 0.5–20 Hz (a
  4th-order Butterworth both ways), the error's rms over the channel's, after the first 3 s;
- with `--independent DIR`, the cases `benches/independent.py --keep DIR` wrote (their
  own generator, roads at fine spacing and road channels with noise; the paper-mode model
  configs/paper_nonlinear.toml): verdicts only.

Reported: the share of cases whose verdict (kind and effects) is the same both ways, the
nulls called none without the road, the band PSD errors and the time-domain errors, and
each diagnosis's wall time (one at a time). Targets (issue "The road as an unknown"):
agreement >= 90 %, nulls >= 95 % none, every resolved band within 1.5 dB.
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from scipy import signal

ROOT = Path(__file__).resolve().parent.parent
FRW = ROOT / "target" / "release" / "frw"
TWIN_MODEL = ROOT / "configs" / "diagnose_nominal.toml"
INDEPENDENT_MODEL = ROOT / "configs" / "paper_nonlinear.toml"
TARGETS = {"agree": 0.90, "null": 0.95, "db": 1.5}


def diagnose(model: Path, fit: Path, holdout: Path, out: Path, estimate: bool) -> tuple[dict[str, Any] | None, float]:
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    p = subprocess.run(
        [str(FRW), "diagnose", "--model", str(model), "--fit", str(fit), "--holdout", str(holdout),
         "--corrected", str(out / "corrected.toml"), "--json", *(["--road", "estimate"] if estimate else [])],
        capture_output=True, text=True,
    )
    seconds = time.perf_counter() - start
    if p.returncode != 0:
        print(f"  REFUSED: {p.stderr.strip().splitlines()[-1] if p.stderr.strip() else '?'}", flush=True)
        return None, seconds
    return json.loads(p.stdout), seconds


def verdict(d: dict[str, Any] | None) -> str:
    if d is None:
        return "error"
    v = d["verdict"]
    return f"{v['kind']}:{'+'.join(sorted(v['effects']))}"


def columns(path: Path) -> dict[str, np.ndarray]:
    with path.open() as f:
        rows = list(csv.reader(f))
    names = rows[0]
    data = np.array(rows[1:], dtype=float)
    return {n: data[:, i] for i, n in enumerate(names)}


def scored_road(d: dict[str, Any], run_file: Path, estimate_file: Path) -> tuple[list[float], float]:
    """Band PSD errors (dB) over the resolved bands in 0.5-20 Hz, and the time-domain error."""
    run = columns(run_file)
    t, road = run["t"], run["road_1"]
    fs = 1.0 / (t[1] - t[0])
    est = next(r for r in d["roads"] if r["run"] == str(run_file))
    f, p = signal.welch(road, fs=fs, nperseg=int(8 * fs))
    errors = []
    for b in est["bands"]:
        if not (0.5 <= b["center"] <= 20.0) or not b["resolved"]:
            continue
        lo, hi = b["center"] * 10 ** -0.05, b["center"] * 10 ** 0.05
        sel = (f >= lo) & (f < hi)
        if sel.any():
            errors.append(10 * np.log10(b["psd"] / p[sel].mean()))
    prof = columns(estimate_file)
    v, w = est["speed"], est["wheelbase"]
    x = w + v * (t - t[0])
    z = np.interp(x, prof["x"], prof["z"])
    rate = est["fs"]
    if abs(rate - fs) > 1e-6 * fs:  # the estimate is at the analysis rate
        road = np.interp(np.arange(len(z)) / rate, t - t[0], road)
    sos = signal.butter(4, [0.5, 20.0], btype="bandpass", fs=fs, output="sos")
    a, b = signal.sosfiltfilt(sos, z), signal.sosfiltfilt(sos, road)
    k = int(3 * fs)
    rel = float(np.sqrt(np.mean((a[k:-k] - b[k:-k]) ** 2) / np.mean(b[k:-k] ** 2)))
    return errors, rel


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--per-effect", type=int, default=2)
    ap.add_argument("--classes", default="D,E")
    ap.add_argument("--effects", default="none,bump_stop,friction,damper_asymmetry")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--independent", type=Path, help="a --keep directory of benches/independent.py")
    ap.add_argument("--keep", type=Path)
    ap.add_argument("--write-docs", action="store_true")
    a = ap.parse_args()
    subprocess.run(["cargo", "build", "--release", "--bin", "frw"], cwd=ROOT, check=True)
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp:
        work = a.keep or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        cases: list[tuple[str, str, Path, Path, Path, bool]] = []
        for cls in a.classes.split(","):
            out = work / f"twin_{cls}"
            made = json.loads(subprocess.run(
                [str(FRW), "twin", "--model", str(TWIN_MODEL), "--out", str(out), "--effects", a.effects,
                 "--per-effect", str(a.per_effect), "--seed", str(a.seed), "--class", cls, "--json"],
                capture_output=True, text=True, check=True).stdout)
            for c in made["cases"]:
                truth = json.loads(Path(c["answer"]).read_text())["effect"]
                cases.append((f"twin {cls} {c['id']}", truth, TWIN_MODEL, Path(c["fit"]), Path(c["holdout"]), True))
        if a.independent:
            for fit in sorted(a.independent.glob("*_fit.csv")):
                name = fit.name[: -len("_fit.csv")]
                truth = json.loads((a.independent / f"{name}_truth.json").read_text())["kind"]
                cases.append((f"independent {name}", truth, INDEPENDENT_MODEL, fit,
                              a.independent / f"{name}_holdout.csv", False))
        for label, truth, model, fit, hold, scored in cases:
            tag = label.replace(" ", "_")
            with_road, s1 = diagnose(model, fit, hold, work / tag / "road", estimate=False)
            without, s2 = diagnose(model, fit, hold, work / tag / "estimate", estimate=True)
            row: dict[str, Any] = {"case": label, "truth": truth, "with": verdict(with_road),
                                   "without": verdict(without), "seconds": (s1, s2)}
            if scored and without is not None:
                errs, rel = [], []
                for k, run_file in enumerate((fit, hold)):
                    e, r = scored_road(without, run_file, work / tag / "estimate" / f"road_estimate_{k + 1}.csv")
                    errs += e
                    rel.append(r)
                row["db"], row["time_error"] = errs, rel
            rows.append(row)
            extra = ""
            if "db" in row:
                worst = max((abs(e) for e in row["db"]), default=float("nan"))
                extra = f"  worst band {worst:.2f} dB, time error {row['time_error'][0]:.3f}/{row['time_error'][1]:.3f}"
            print(f"{label:<32} truth {truth:<22} with {row['with']:<28} without {row['without']:<28}"
                  f" {s1:5.1f}/{s2:5.1f} s{extra}", flush=True)
    return report(rows, a)


def report(rows: list[dict[str, Any]], a: argparse.Namespace) -> int:
    agree = sum(r["with"] == r["without"] for r in rows) / max(len(rows), 1)
    nulls = [r for r in rows if r["truth"] == "none"]
    null_ok = sum(r["without"].startswith("none") for r in nulls) / max(len(nulls), 1)
    dbs = [abs(e) for r in rows for e in r.get("db", [])]
    within = sum(e <= TARGETS["db"] for e in dbs) / max(len(dbs), 1)
    rel = [x for r in rows for x in r.get("time_error", [])]
    s_with = [r["seconds"][0] for r in rows]
    s_without = [r["seconds"][1] for r in rows]
    lines = [
        f"Written by `benches/road_estimate.py --per-effect {a.per_effect} --classes {a.classes} --effects {a.effects}"
        f"{' --independent DIR' if a.independent else ''}` on {time.strftime('%Y-%m-%d')}.",
        "",
        "| measure | value | target |",
        "|---|---:|---:|",
        f"| verdicts the same without the road channel | {agree:.0%} of {len(rows)} | >= 90 % |",
        f"| nulls called none without the road channel | {null_ok:.0%} of {len(nulls)} | >= 95 % |",
        f"| resolved bands (0.5–20 Hz) within 1.5 dB of the true road's | {within:.0%} of {len(dbs)}"
        f" (worst {max(dbs, default=float('nan')):.2f} dB) | every band |",
        f"| time-domain error in 0.5–20 Hz, rms over the road's (median, max) | "
        f"{statistics.median(rel) if rel else float('nan'):.3f}, {max(rel, default=float('nan')):.3f} | - |",
        f"| wall time with the road, median / max (s) | {statistics.median(s_with):.1f} / {max(s_with):.1f} | - |",
        f"| wall time estimating it, median / max (s) | {statistics.median(s_without):.1f} / {max(s_without):.1f} | - |",
        "",
        "| case | truth | with the road channel | estimated road |",
        "|---|---|---|---|",
        *(f"| {r['case']} | {r['truth']} | {r['with']} | {r['without']} |" for r in rows),
    ]
    text = "\n".join(lines)
    print("\n" + text)
    if a.write_docs:
        doc = ROOT / "docs" / "benchmarks.md"
        body = doc.read_text()
        begin, end = "<!-- road-estimate: begin -->", "<!-- road-estimate: end -->"
        block = f"{begin}\n{text}\n{end}"
        if begin in body:
            body = body[: body.index(begin)] + block + body[body.index(end) + len(end):]
        else:
            body += "\n## The road as an unknown (`benches/road_estimate.py`)\n\n" + block + "\n"
        doc.write_text(body)
    met = agree >= TARGETS["agree"] and null_ok >= TARGETS["null"] and within == 1.0
    return 0 if met else 1


if __name__ == "__main__":
    sys.exit(main())
