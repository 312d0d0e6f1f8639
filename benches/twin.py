"""The blind twin benchmark of `frw diagnose`.

    .venv/bin/python benches/twin.py [--per-effect 4] [--seed 1] [--duration 60] [--class E]

`frw twin` makes the cases from configs/diagnose_nominal.toml (one hidden effect each: none,
every library effect that applies, and a hull bending mode outside the library) and keeps
the answers in a separate directory. Each case is then diagnosed by `frw diagnose --json`
in its own process, which sees the two run files only. The script scores the answers:

- top-1 accuracy over the in-library effects, with the confusion matrix;
- the null cases on which no structural effect is claimed;
- the out-of-library cases called unexplained or low-confidence;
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
import time
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
FRW = ROOT / "target" / "release" / "frw"
MODEL = ROOT / "configs" / "diagnose_nominal.toml"
TARGETS = {"top1": 0.90, "null": 0.90, "outside": 0.80, "shrink": 0.80, "seconds": 30.0}


def frw(*args: str) -> dict[str, Any]:
    """Runs frw with --json; a refusal comes back as a verdict of kind `error`."""
    out = subprocess.run([str(FRW), *args, "--json"], capture_output=True, text=True)
    if out.returncode != 0:
        message = out.stderr.strip().splitlines()[-1] if out.stderr.strip() else "no message"
        verdict = {"kind": "error", "effects": [], "confidence": 0.0, "low_confidence": True, "message": message}
        return {"verdict": verdict, "shrink": {}, "candidates": []}
    result: dict[str, Any] = json.loads(out.stdout)
    return result


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--per-effect", type=int, default=4)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--class", dest="road_class", default="E", help="road class of the runs")
    ap.add_argument("--keep", type=Path, help="keep the cases and diagnoses in this directory")
    a = ap.parse_args()
    subprocess.run(["cargo", "build", "--release", "--bin", "frw"], cwd=ROOT, check=True)
    with tempfile.TemporaryDirectory() as tmp:
        work = a.keep or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        made = frw(
            "twin", "--model", str(MODEL), "--out", str(work / "twin"),
            "--per-effect", str(a.per_effect), "--seed", str(a.seed), "--duration", str(a.duration),
            "--class", a.road_class,
        )
        rows = []
        for case in made["cases"]:
            start = time.perf_counter()
            d = frw(
                "diagnose", "--model", str(MODEL), "--fit", case["fit"], "--holdout", case["holdout"],
                "--corrected", str(work / f"{case['id']}_corrected.toml"),
            )
            seconds = time.perf_counter() - start
            truth = json.loads(Path(case["answer"]).read_text())["effect"]
            rows.append((case["id"], truth, d, seconds))
            v = d["verdict"]
            if v["kind"] == "error":
                print(f"{case['id']}  truth {truth:<17} REFUSED: {v['message']}", flush=True)
                continue
            print(
                f"{case['id']}  truth {truth:<17} verdict {v['kind']:<11} {'+'.join(v['effects']) or '-':<22}"
                f" conf {v['confidence']:.2f}{' LOW' if v['low_confidence'] else '    '}  {seconds:5.1f} s",
                flush=True,
            )
    return report(rows)


def report(rows: list[tuple[str, str, dict[str, Any], float]]) -> int:
    inside = [r for r in rows if r[1] not in ("none", "hull_bending")]
    null = [r for r in rows if r[1] == "none"]
    outside = [r for r in rows if r[1] == "hull_bending"]

    def first(d: dict[str, Any]) -> str:
        v = d["verdict"]
        return str(v["effects"][0]) if v["kind"] == "effect" else str(v["kind"])

    confusion: dict[str, Counter[str]] = defaultdict(Counter)
    for _, truth, d, _ in rows:
        confusion[truth][first(d)] += 1
    top1 = sum(first(d) == t for _, t, d, _ in inside) / max(len(inside), 1)
    null_ok = sum(d["verdict"]["kind"] != "effect" for _, _, d, _ in null) / max(len(null), 1)
    out_ok = sum(d["verdict"]["kind"] == "unexplained" or d["verdict"]["low_confidence"] for _, _, d, _ in outside) / max(
        len(outside), 1
    )
    shrinks = []
    for _, truth, d, _ in inside:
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
        ("no structural effect claimed, null cases", null_ok, TARGETS["null"], len(null)),
        ("unexplained or low confidence, out-of-library", out_ok, TARGETS["outside"], len(outside)),
        ("held-out shrink / oracle's (mean)", shrink, TARGETS["shrink"], len(shrinks)),
    ]
    print()
    ok = True
    for name, value, target, n in lines:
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
