"""The blind twin benchmark of `frw diagnose`.

    .venv/bin/python benches/twin.py [--per-effect 4] [--seed 1] [--duration 60] [--class E]
        [--rate 200] [--channels body_acc,pitch_rate,...] [--effects none,sensor_delay,...]
        [--layout logger]

`frw twin` makes the cases from configs/diagnose_nominal.toml (one hidden effect each: by
default none, every library effect that applies, and a hull bending mode outside the
library; `--effects` adds quadratic_wheel_damper, sensor_delay, sensor_polarity) and keeps
the answers in a separate directory. `--rate` sets the logger's rate and `--channels` the
channels recorded (load_1..5 may be added). Each case is then diagnosed by
`frw diagnose --json` in its own process, which sees the two run files only. With `--layout logger` every case is written as a data logger writes it
(`frw twin --layout logger`) and diagnosed from its measurement description, and its
ideal-layout copy is diagnosed too: both tables are printed, with each case's verdicts
side by side and the ratio of their held-out costs (the logger's channel names are
mapped to the dictionary channels their sensors stand for before scoring). The script scores the answers:

- top-1 accuracy over the in-library effects, with the confusion matrix;
- the null cases called none (nothing claimed, every channel at its noise floor);
- the out-of-library cases called unexplained with the right channel: body_acc first in
  a band within an octave of the bending mode, or a wheel or load channel for the wheel
  damper;
- the sensor-fault cases called sensor, naming the faulty channel;
- the held-out shrink achieved as a fraction of the oracle's: (nominal − chosen) /
  (nominal − the true structure refitted), the oracle being the diagnosis's own fit of
  the true effect (every single candidate is fitted, so it is in the candidate table);
- the wall time of each diagnosis (a 60 s fit run and a 60 s held-out run, every
  candidate), against the 30 s target.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import tomllib
import time
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
FRW = ROOT / "target" / "release" / "frw"
MODEL = ROOT / "configs" / "diagnose_nominal.toml"
TARGETS = {"top1": 0.90, "null": 0.90, "outside": 0.90, "sensor": 0.90, "shrink": 0.80, "seconds": 30.0}
OUTSIDE = ("hull_bending", "quadratic_wheel_damper")
SENSOR = ("sensor_delay", "sensor_polarity")


def frw(*args: str) -> dict[str, Any]:
    """Runs frw with --json; a refusal comes back as a verdict of kind `error`."""
    out = subprocess.run([str(FRW), *args, "--json"], capture_output=True, text=True)
    if out.returncode != 0:
        message = out.stderr.strip().splitlines()[-1] if out.stderr.strip() else "no message"
        verdict = {"kind": "error", "effects": [], "confidence": 0.0, "low_confidence": True, "message": message,
                   "unfit": [], "sensor_faults": []}
        return {"verdict": verdict, "shrink": {}, "candidates": []}
    result: dict[str, Any] = json.loads(out.stdout)
    return result


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--per-effect", type=int, default=4)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--class", dest="road_class", default="E", help="road class of the runs")
    ap.add_argument("--rate", type=float, default=200.0, help="logger rate of the run files (Hz)")
    ap.add_argument("--channels", help="channels recorded, comma-separated (frw twin --channels)")
    ap.add_argument("--effects", help="hidden effects, comma-separated (frw twin --effects)")
    ap.add_argument("--keep", type=Path, help="keep the cases and diagnoses in this directory")
    ap.add_argument(
        "--layout", choices=["ideal", "logger"], default="ideal",
        help="logger: diagnose each case from its logger files and measurement description, and its ideal-layout copy, and compare",
    )
    a = ap.parse_args()
    subprocess.run(["cargo", "build", "--release", "--bin", "frw"], cwd=ROOT, check=True)
    with tempfile.TemporaryDirectory() as tmp:
        work = a.keep or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        made = frw(
            "twin", "--model", str(MODEL), "--out", str(work / "twin"),
            "--per-effect", str(a.per_effect), "--seed", str(a.seed), "--duration", str(a.duration),
            "--class", a.road_class, "--rate", str(a.rate),
            *(["--channels", a.channels] if a.channels else []),
            *(["--effects", a.effects] if a.effects else []),
            *(["--layout", "logger"] if a.layout == "logger" else []),
        )
        if a.layout == "logger":
            return logger_layout(made, work)
        rows = []
        for case in made["cases"]:
            start = time.perf_counter()
            d = frw(
                "diagnose", "--model", str(MODEL), "--fit", case["fit"], "--holdout", case["holdout"],
                "--corrected", str(work / f"{case['id']}_corrected.toml"),
            )
            seconds = time.perf_counter() - start
            answer = json.loads(Path(case["answer"]).read_text())
            truth = answer["effect"]
            rows.append((case["id"], answer, d, seconds))
            v = d["verdict"]
            if v["kind"] == "error":
                print(f"{case['id']}  truth {truth:<17} REFUSED: {v['message']}", flush=True)
                continue
            unfit = [u["channel"] for u in v["unfit"]][:2]
            faults = [f["channel"] for f in v["sensor_faults"]]
            print(
                f"{case['id']}  truth {truth:<22} verdict {v['kind']:<11} {'+'.join(v['effects']) or '-':<22}"
                f" conf {v['confidence']:.2f}{' LOW' if v['low_confidence'] else '    '}  {seconds:5.1f} s"
                f"  unfit {unfit} faults {faults}",
                flush=True,
            )
    return report(rows)


def logger_layout(made: dict[str, Any], work: Path) -> int:
    """Each logger case diagnosed from its description and from its ideal-layout copy:
    both tables, and per case whether the verdicts agree and the held-out costs' ratio."""
    rows: dict[str, list[tuple[str, dict[str, Any], dict[str, Any], float]]] = {"logger": [], "ideal": []}
    for case in made["cases"]:
        cid = case["id"]
        answer = json.loads((work / "twin" / "answers" / f"{cid}.json").read_text())
        for layout in ("logger", "ideal"):
            start = time.perf_counter()
            runs = (
                ["--measurement", case["measurement"]]
                if layout == "logger"
                else ["--fit", str(work / "twin" / "ideal" / f"{cid}_fit.csv"),
                      "--holdout", str(work / "twin" / "ideal" / f"{cid}_holdout.csv")]
            )
            d = frw("diagnose", "--model", str(MODEL), *runs, "--corrected", str(work / f"{cid}_{layout}.toml"))
            if layout == "logger":
                dictionary_names(d, Path(case["measurement"]))
            rows[layout].append((cid, answer, d, time.perf_counter() - start))
        (_, _, dl, tl), (_, _, di, ti) = rows["logger"][-1], rows["ideal"][-1]
        same = (dl["verdict"]["kind"], dl["verdict"]["effects"]) == (di["verdict"]["kind"], di["verdict"]["effects"])
        ratio = dl["shrink"]["chosen_cost"] / di["shrink"]["chosen_cost"]
        print(
            f"{cid}  truth {answer['effect']:<22} logger {dl['verdict']['kind']:<8} {'+'.join(dl['verdict']['effects']) or '-':<20}"
            f" ideal {di['verdict']['kind']:<8} {'+'.join(di['verdict']['effects']) or '-':<20}"
            f" {'same' if same else 'DIFFERENT'}  held-out cost ×{ratio:.2f}  {tl:5.1f} s / {ti:5.1f} s",
            flush=True,
        )
    print("\n== logger layout")
    worst = report(rows["logger"])
    print("\n== ideal layout (the same truths)")
    return max(worst, report(rows["ideal"]))


def dictionary_names(d: dict[str, Any], description: Path) -> None:
    """Renames the logger's channels in diagnosis `d` (unfit channels, sensor faults) to
    the dictionary channel each sensor stands for, by the measurement description: a seat
    or hull accelerometer is the hull's `body_acc`, a potentiometer at station i is
    `defl_i`, a load cell `load_i`, a `channel` sensor its channel."""
    with open(description, "rb") as f:
        sensors = tomllib.load(f).get("sensors", [])
    kinds = {"seat": "body_acc", "vertical_acc": "body_acc", "pitch_rate": "pitch_rate", "pitch": "pitch"}
    names = {}
    for s in sensors:
        k = s["kind"]
        names[s["name"]] = (
            s["channel"] if k == "channel"
            else f"defl_{s['station']}" if k == "deflection"
            else f"load_{s['station']}" if k == "wheel_load"
            else kinds.get(k, s["name"])
        )
    v = d["verdict"]
    for row in [*v["unfit"], *v["sensor_faults"]]:
        row["channel"] = names.get(row["channel"], row["channel"])


def outside_hit(answer: dict[str, Any], d: dict[str, Any]) -> bool:
    """Unexplained, with the right channel: body_acc first in a band within an octave of
    the bending mode, or a wheel or load channel among those named for the wheel
    damper."""
    v = d["verdict"]
    if v["kind"] != "unexplained" or not v["unfit"]:
        return False
    if answer["effect"] == "hull_bending":
        f = dict(answer["magnitude"])["frequency"]
        first = v["unfit"][0]
        return bool(first["channel"] == "body_acc" and 0.5 <= first["band"] / f <= 2.0)
    return any(u["channel"].startswith(("load_", "wheel_acc_")) for u in v["unfit"])


def report(rows: list[tuple[str, dict[str, Any], dict[str, Any], float]]) -> int:
    inside = [r for r in rows if r[1]["effect"] not in ("none", *OUTSIDE, *SENSOR)]
    null = [r for r in rows if r[1]["effect"] == "none"]
    outside = [r for r in rows if r[1]["effect"] in OUTSIDE]
    sensor = [r for r in rows if r[1]["effect"] in SENSOR]

    def first(d: dict[str, Any]) -> str:
        v = d["verdict"]
        return str(v["effects"][0]) if v["kind"] == "effect" else str(v["kind"])

    confusion: dict[str, Counter[str]] = defaultdict(Counter)
    for _, answer, d, _ in rows:
        confusion[answer["effect"]][first(d)] += 1
    top1 = sum(first(d) == a["effect"] for _, a, d, _ in inside) / max(len(inside), 1)
    null_ok = sum(d["verdict"]["kind"] == "none" for _, _, d, _ in null) / max(len(null), 1)
    out_ok = sum(outside_hit(a, d) for _, a, d, _ in outside) / max(len(outside), 1)
    sensor_ok = sum(
        d["verdict"]["kind"] == "sensor" and [f["channel"] for f in d["verdict"]["sensor_faults"]] == [a["fault_channel"]]
        for _, a, d, _ in sensor
    ) / max(len(sensor), 1)
    shrinks = []
    for _, answer, d, _ in inside:
        truth = answer["effect"]
        if d["verdict"]["kind"] == "error":
            shrinks.append(0.0)  # a refused case achieves nothing
            continue
        sh = d["shrink"]
        oracle = next(c["holdout_cost"] for c in d["candidates"] if c["name"] == truth)
        span = sh["nominal_cost"] - oracle
        if span > 0:
            shrinks.append((sh["nominal_cost"] - sh["chosen_cost"]) / span)
    seconds = [s for *_, s in rows]
    labels = sorted({p for c in confusion.values() for p in c} | set(confusion))
    print("\nconfusion (rows: truth, columns: first claimed effect, or the verdict)")
    print(" " * 18 + "".join(f"{lab[:9]:>10}" for lab in labels))
    for t in sorted(confusion):
        print(f"{t:<18}" + "".join(f"{confusion[t][p]:>10}" for p in labels))
    shrink = statistics.mean(shrinks) if shrinks else float("nan")
    lines = [
        ("top-1 accuracy, in-library effects", top1, TARGETS["top1"], len(inside)),
        ("null cases called none", null_ok, TARGETS["null"], len(null)),
        ("out-of-library unexplained, right channel", out_ok, TARGETS["outside"], len(outside)),
        ("sensor faults named as sensor, with the channel", sensor_ok, TARGETS["sensor"], len(sensor)),
        ("held-out shrink / oracle's (mean)", shrink, TARGETS["shrink"], len(shrinks)),
    ]
    print()
    ok = True
    for name, value, target, n in lines:
        if n == 0:
            continue
        met = value >= target
        ok &= met
        print(f"{name:<48} {value:6.3f}  (target >= {target:.2f}, n = {n})  {'met' if met else 'NOT MET'}")
    slowest = max(seconds)
    print(
        f"{'diagnosis wall time, median / max (s)':<48} {statistics.median(seconds):6.1f} / {slowest:.1f}"
        f"  (target <= {TARGETS['seconds']:.0f} s)  {'met' if slowest <= TARGETS['seconds'] else 'NOT MET'}"
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
