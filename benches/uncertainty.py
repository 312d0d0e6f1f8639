"""How sure `frw diagnose` is, checked against known truths: the coverage of its parameter
intervals and the reliability of its weights over the hypotheses.

    .venv/bin/python benches/uncertainty.py [--per-effect 3] [--numpy 2] [--seed 11]
        [--keep DIR] [--write-docs]

Cases with a known truth come from two generators:

- `frw twin` on configs/diagnose_nominal.toml (quadratic wheel) and on the same model with a
  linear wheel of the same stiffness at the static load: every library effect that applies,
  none, a sensor delay, and (for the weights only) a hull bending mode outside the library;
- the independent NumPy model of `benches/independent.py` (paper mode): nulls, sensor
  delays and flips, progressive stops, a stop with friction.

Each case is diagnosed by `frw diagnose --json` in its own process, which sees the run files
only. The script then scores:

- **coverage**: over every fitted value whose truth is known — the recalibration factors,
  and the effect's parameters when the chosen structure is the true one — the share of the
  identified values whose 90 % interval holds the truth, by generator and wheel law (target
  85–95 %), and how many values were reported as not identified;
- **reliability of the weights**: every case binned by its top weight, and in each bin the
  share whose top hypothesis is the truth — `outside` (none of those compared) is right when
  no hypothesis compared is (targets: every bin of 5 cases or more within 10 points of its
  mean weight, and at least a fifth of the cases below 0.9).

With `--independent DIR`, the cases `benches/independent.py --keep DIR` left (their runs,
diagnoses and `*_truth.json`) are scored too, as their own generator: with `--inputs
measured` those are the truths whose road channel, texture and logger are measured as a
ride test measures them. `--per-effect 0 --numpy 0` scores those alone; `--rediagnose`
diagnoses them again with the binary built now (one at a time, timed) instead of reading
the diagnoses left beside them.

With `--write-docs` the tables go into docs/benchmarks.md (section `uncertainty`, or
`uncertainty-independent` for `--independent` alone).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import independent
import report as report_md
from frw import _frw

ROOT = Path(__file__).resolve().parent.parent
FRW = ROOT / "target" / "release" / "frw"
QUADRATIC = ROOT / "configs" / "diagnose_nominal.toml"
NUMPY_MODEL = ROOT / "configs" / "paper_nonlinear.toml"
RECAL = ["vehicle.hull_mass", "vehicle.pitch_inertia", "vehicle.suspension_stiffness", "vehicle.suspension_damping",
         "wheel.k1", "wheel.k2", "vehicle.wheel_damping"]
LIBRARY = ["bump_stop", "rubber_damping", "friction", "damper_asymmetry", "contact_patch", "track_coupling",
           "contact_loss"]
NUMPY_KINDS = {"none": "none", "sensor_delay": "sensor", "sensor_flip": "sensor", "progressive_stop": "bump_stop",
               "stop+friction": "bump_stop+friction"}
# the hypothesis each independent truth's kind is, in the weights' names: a data-quality
# fault changes no mechanism (none); a stop behind a delayed sensor is the stop, the fault
# corrected; kinds no hypothesis can be are `outside`
LABELS = NUMPY_KINDS | {"stop+delay": "bump_stop", "stop+friction+asymmetry": "bump_stop+friction+damper_asymmetry",
                        "speed_friction": "friction", "speed_coupling": "track_coupling", "clipping": "none", "stuck": "none", "spikes": "none",
                        "gain_drift": "sensor", "gyro_delay": "sensor"}
OUTSIDE = "outside"
TARGET_COVERAGE = (0.85, 0.95)
# every bin of at least RELIABILITY_BIN cases within this of its mean top weight
TARGET_RELIABLE = 0.10
RELIABILITY_BIN = 5
# and at least this share of the cases below 0.9: weights that say when they doubt
TARGET_DOUBT = 0.2


def diagnose(model: Path, fit: Path, holdout: Path, work: Path) -> tuple[dict[str, Any], float | None]:
    """One diagnosis in its own process: the report, and its wall time (s). A report kept
    in `work` by an earlier run of the script (`--keep`) is read back instead."""
    work.mkdir(parents=True, exist_ok=True)
    kept = work / "report.json"
    if kept.exists():
        old = json.loads(kept.read_text())
        return old["report"], old.get("seconds")
    t0 = time.perf_counter()
    out = subprocess.run([str(FRW), "diagnose", "--model", str(model), "--fit", str(fit), "--holdout", str(holdout),
                          "--corrected", str(work / "corrected.toml"), "--json"], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if out.returncode != 0:
        raise SystemExit(f"frw diagnose failed on {fit}: {out.stderr.strip()}")
    report: dict[str, Any] = json.loads(out.stdout)
    kept.write_text(json.dumps({"report": report, "seconds": wall}))
    return report, wall


def linear_model(work: Path) -> Path:
    """configs/diagnose_nominal.toml with a linear wheel whose stiffness is the quadratic
    law's tangent at the static wheel load (so the modes stay where they were)."""
    base = _frw.ScenarioFile.load(str(QUADRATIC))
    d = base.to_dict()
    k1, k2 = d["wheel"]["k1"], d["wheel"]["k2"]
    load = 9.81 * (d["vehicle"]["hull_mass"] + 5 * d["vehicle"]["wheel_mass"]) / 5
    defl = (-k1 + (k1 * k1 + 4 * k2 * load) ** 0.5) / (2 * k2)
    path = work / "diagnose_nominal_linear.toml"
    path.write_text(base.with_values({"wheel.law": "linear", "wheel.k": k1 + 2 * k2 * defl}).to_toml())
    return path


def twin_cases(model: Path, per_effect: int, seed: int, work: Path) -> list[tuple[str, Path, Path, dict[str, Any]]]:
    """(truth label, fit run, held-out run, answer) of every twin case of `model`."""
    out = work / "twin"
    subprocess.run([str(FRW), "twin", "--model", str(model), "--out", str(out), "--per-effect", str(per_effect),
                    "--seed", str(seed), "--effects", "none,sensor_delay,hull_bending," + ",".join(LIBRARY)],
                   check=True, capture_output=True)
    cases = []
    for answer in sorted((out / "answers").glob("*.json")):
        a = json.loads(answer.read_text())
        label = {"none": "none", "sensor_delay": "sensor"}.get(a["effect"], a["effect"])
        runs = out / "runs"
        cases.append((label, runs / f"{answer.stem}_fit.csv", runs / f"{answer.stem}_holdout.csv", a))
    return cases


def twin_truths(answer: dict[str, Any]) -> dict[str, float]:
    """Every fitted value's truth in a twin's answer: base factors, and the effect's values."""
    t = dict(answer["base_factors"])
    for key, v in answer["magnitude"]:
        t[f"effects.{answer['effect']}.{key}"] = v
    return t


def coverage_rows(source: str, case: str, truth_label: str, truths: dict[str, float], d: dict[str, Any]) -> list[dict[str, Any]]:
    """One row per fitted value with a known truth (effect values only when the chosen
    structure is the true one; recalibration always, when the verdict is right)."""
    v = d["verdict"]
    chosen = "+".join(v["effects"]) or ("sensor" if v["kind"] == "sensor" else "none")
    if chosen != truth_label:
        return []
    rows = []
    for p in d["params"]:
        if p["key"] in truths:
            lo, hi = p["interval"]
            t = truths[p["key"]]
            rows.append({"source": source, "case": case, "key": p["key"], "value": p["value"], "lo": lo, "hi": hi,
                         "identified": p["identified"], "truth": t, "covered": lo <= t <= hi})
    return rows


def weight_row(source: str, case: str, truth_label: str, d: dict[str, Any], wall: float | None) -> dict[str, Any]:
    """A case's top weight and whether its hypothesis is the truth: the same effects
    (in any order), or `outside` where no hypothesis compared is the truth."""
    weights = d["verdict"]["weights"]
    top = weights[0]

    def same(a: str, b: str) -> bool:
        return set(a.split("+")) == set(b.split("+"))

    compared = [w["hypothesis"] for w in weights if w["hypothesis"] != OUTSIDE]
    if top["hypothesis"] == OUTSIDE:
        right = not any(same(h, truth_label) for h in compared)
    else:
        right = same(top["hypothesis"], truth_label)
    return {"source": source, "case": case, "truth": truth_label, "top": top["hypothesis"], "weight": top["weight"],
            "right": right, "kind": d["verdict"]["kind"], "seconds": wall}


def numpy_cases(per_kind: int, work: Path) -> list[tuple[str, str, Path, Path, list[float]]]:
    """(case, truth label, fit run, held-out run, true base factors) of every NumPy case;
    the runs and factors are read back from `work` when an earlier run kept them."""
    work.mkdir(parents=True, exist_ok=True)
    jobs = [(kind, k, 100 + 7 * i + k, 60.0, work) for i, kind in enumerate(NUMPY_KINDS) for k in range(per_kind)]
    kept = work / "truths.json"
    truths: dict[str, Any] = json.loads(kept.read_text()) if kept.exists() else {}
    todo = [j for j in jobs if f"{j[0]}_{j[1]}" not in truths]
    with concurrent.futures.ProcessPoolExecutor(max_workers=2) as ex:
        for (kind, k, *_), (truth, files, _rate, _set) in zip(todo, ex.map(independent.make_case, todo), strict=True):
            truths[f"{kind}_{k}"] = {"factors": [float(f) for f in truth.factors], "files": [str(f) for f in files]}
    kept.write_text(json.dumps(truths))
    return [(f"{kind}_{k}", NUMPY_KINDS[kind], Path(truths[f"{kind}_{k}"]["files"][0]),
             Path(truths[f"{kind}_{k}"]["files"][1]), truths[f"{kind}_{k}"]["factors"]) for kind, k, *_ in jobs]


def independent_cases(kept: Path, rediagnose: Path | None) -> list[tuple[str, str, dict[str, Any], list[float], dict[str, Any], float | None]]:
    """(case, truth label, diagnosis, true base factors, truth record, wall time) of every
    case that `benches/independent.py --keep` left in `kept` with its diagnosis and
    truth; with `rediagnose` (a work directory) each is diagnosed again by the binary
    built now, one at a time, and timed."""
    out = []
    for path in sorted(kept.glob("*_truth.json")):
        case = path.name.removesuffix("_truth.json")
        report = kept / f"{case}_diagnosis.json"
        if not report.exists() and not rediagnose:
            continue
        truth = json.loads(path.read_text())
        label = LABELS.get(truth["kind"], OUTSIDE)
        if rediagnose is not None:
            try:
                d, wall = diagnose(NUMPY_MODEL, kept / f"{case}_fit.csv", kept / f"{case}_holdout.csv",
                                   rediagnose / case)
            except SystemExit as refused:  # a run the diagnosis refuses has no weights to score
                print(f"independent/{case}: {refused}", flush=True)
                continue
        else:
            d, wall = json.loads(report.read_text()), None
        out.append((case, label, d, truth["factors"], truth, wall))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--per-effect", type=int, default=3, help="twin cases per hidden effect, per wheel law")
    ap.add_argument("--numpy", type=int, default=2, help="NumPy cases per kind")
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--keep", type=Path, help="keep the cases and reports in this directory")
    ap.add_argument("--independent", type=Path, help="score the cases benches/independent.py --keep left here too")
    ap.add_argument("--rediagnose", action="store_true",
                    help="diagnose the --independent cases again with the binary built now, one at a time, timed")
    ap.add_argument("--write-docs", action="store_true")
    a = ap.parse_args()
    subprocess.run(["cargo", "build", "--release", "--bin", "frw"], cwd=ROOT, check=True)
    work = a.keep or Path(tempfile.mkdtemp(prefix="frw-uncertainty-"))
    work.mkdir(parents=True, exist_ok=True)
    coverage: list[dict[str, Any]] = []
    weights: list[dict[str, Any]] = []
    for law, model in (("quadratic", QUADRATIC), ("linear", linear_model(work))) if a.per_effect > 0 else ():
        for label, fit, hold, answer in twin_cases(model, a.per_effect, a.seed, work / law):
            case = f"{law}/{fit.stem.removesuffix('_fit')}"
            d, wall = diagnose(model, fit, hold, work / "reports" / case)
            coverage += coverage_rows(f"twin, {law} wheel", case, label, twin_truths(answer), d)
            weights.append(weight_row("twin", case, label if label != "hull_bending" else OUTSIDE, d, wall))
            print(f"{case:28s} {label:18s} -> {weights[-1]['top']:18s} w {weights[-1]['weight']:.2f}", flush=True)
    for case, label, fit, hold, factors in numpy_cases(a.numpy, work / "numpy"):
        d, wall = diagnose(NUMPY_MODEL, fit, hold, work / "reports" / "numpy" / case)
        truths = dict(zip(RECAL, factors, strict=True))
        coverage += coverage_rows("NumPy, paper mode", f"numpy/{case}", label if label in ("none", "sensor") else "-", truths, d)
        weights.append(weight_row("NumPy", f"numpy/{case}", label, d, wall))
        print(f"numpy/{case:22s} {label:18s} -> {weights[-1]['top']:18s} w {weights[-1]['weight']:.2f}", flush=True)
    if a.independent is not None:
        again = work / "reports" / "independent" if a.rediagnose else None
        for case, label, d, factors, truth, wall in independent_cases(a.independent, again):
            measured = "measured inputs" if truth["inputs"] is not None else "exact inputs"
            source = f"independent, {measured}"
            truths = dict(zip(RECAL, factors, strict=True))
            coverage += coverage_rows(source, f"independent/{case}", label if label in ("none", "sensor") else "-", truths, d)
            weights.append(weight_row("independent", f"independent/{case}", label, d, wall))
            print(f"independent/{case:22s} {label:18s} -> {weights[-1]['top']:18s} w {weights[-1]['weight']:.2f}", flush=True)
    (work / "coverage.json").write_text(json.dumps(coverage, indent=1))
    (work / "weights.json").write_text(json.dumps(weights, indent=1))
    body, ok = tables(coverage, weights)
    print(body)
    if a.write_docs:
        head = (f"Written by `benches/uncertainty.py --per-effect {a.per_effect} --numpy {a.numpy} --seed {a.seed}` "
                f"{report_md.machine()}.\n\n")
        if a.per_effect == 0 and a.numpy == 0 and a.independent is not None:
            again = " --rediagnose" if a.rediagnose else ""
            head = (f"Written by `benches/uncertainty.py --per-effect 0 --numpy 0 --independent DIR{again}` on the cases "
                    f"that `benches/independent.py --keep DIR` left {report_md.machine()}.\n\n")
            report_md.write_section("uncertainty-independent", "Uncertainty on the independent truths "
                                    "(`benches/uncertainty.py --independent`)", head + body)
        else:
            report_md.write_section("uncertainty", "Uncertainty: interval coverage and the weights' reliability "
                                    "(`benches/uncertainty.py`)", head + body)
    return 0 if ok else 1


def tables(coverage: list[dict[str, Any]], weights: list[dict[str, Any]]) -> tuple[str, bool]:
    """The coverage and reliability tables as markdown, and whether both targets hold."""
    out = ["### Coverage of the 90 % intervals", "",
           "| generator | cases | values | identified | covered | coverage | not identified |",
           "|---|---:|---:|---:|---:|---:|---:|"]
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in coverage:
        groups.setdefault(r["source"], []).append(r)
    groups["all"] = coverage
    for name, rows in groups.items():
        ident = [r for r in rows if r["identified"]]
        cov = sum(r["covered"] for r in ident)
        share = cov / len(ident) if ident else float("nan")
        out.append(f"| {name} | {len({r['case'] for r in rows})} | {len(rows)} | {len(ident)} | {cov} | "
                   f"{100 * share:.0f} % | {len(rows) - len(ident)} |")
    ident_all = [r for r in coverage if r["identified"]]
    total = sum(r["covered"] for r in ident_all) / max(len(ident_all), 1)
    out += ["", "By parameter (identified values, every generator):", "",
            "| value | identified | covered | median \\|fit − truth\\| / half-width |", "|---|---:|---:|---:|"]
    for key in sorted({r["key"] for r in ident_all}, key=lambda k: (not k.startswith(("vehicle", "wheel")), k)):
        rows = [r for r in ident_all if r["key"] == key]
        ratio = statistics.median(abs(r["value"] - r["truth"]) / max(0.5 * (r["hi"] - r["lo"]), 1e-300) for r in rows)
        out.append(f"| `{key}` | {len(rows)} | {sum(r['covered'] for r in rows)} | {ratio:.2f} |")
    out += ["", "### Reliability of the weights", "",
            "Every case binned by its top weight; its top hypothesis is right when it names the true effects, or "
            f"when it is `{OUTSIDE}` (none of those compared) and no hypothesis compared is the truth:", "",
            "| top weight | cases | mean top weight | top hypothesis right | share right |", "|---|---:|---:|---:|---:|"]
    reliable = True
    for lo, hi in ((0.0, 0.5), (0.5, 0.7), (0.7, 0.9), (0.9, 1.01)):
        rows = [w for w in weights if lo <= w["weight"] < hi]
        right = sum(w["right"] for w in rows)
        share = right / len(rows) if rows else float("nan")
        mean = statistics.fmean(w["weight"] for w in rows) if rows else float("nan")
        if len(rows) >= RELIABILITY_BIN and abs(share - mean) > TARGET_RELIABLE:
            reliable = False
        label = f"{lo:.1f}–{min(hi, 1.0):.1f}"
        out.append(f"| {label} | {len(rows)} | {'-' if not rows else f'{mean:.2f}'} | {right} | "
                   f"{'-' if not rows else f'{100 * share:.0f} %'} |")
    doubt = sum(w["weight"] < 0.9 for w in weights) / max(len(weights), 1)
    wrong = [w for w in weights if not w["right"]]
    if wrong:
        out += ["", "Wrong tops: " + ", ".join(f"{w['case'].rsplit('/', 1)[-1]} (truth {w['truth']}: {w['top']} "
                                              f"{w['weight']:.2f})" for w in wrong) + "."]
    secs = [w["seconds"] for w in weights if w["seconds"] is not None]
    if secs:
        out += ["", f"Wall time of a diagnosis with intervals, weights and limited speeds (each in its own "
                f"process, one at a time): median {statistics.median(secs):.1f} s, max {max(secs):.1f} s over "
                f"{len(secs)} cases."]
    ok = TARGET_COVERAGE[0] <= total <= TARGET_COVERAGE[1] and reliable and doubt >= TARGET_DOUBT
    out += ["", f"Targets: coverage {100 * total:.0f} % (85–95 %): {'met' if TARGET_COVERAGE[0] <= total <= TARGET_COVERAGE[1] else 'NOT met'}; "
            f"every bin of {RELIABILITY_BIN}+ cases within {100 * TARGET_RELIABLE:.0f} points of its mean weight: "
            f"{'met' if reliable else 'NOT met'}; cases below 0.9 {100 * doubt:.0f} % (at least "
            f"{100 * TARGET_DOUBT:.0f} %): {'met' if doubt >= TARGET_DOUBT else 'NOT met'}."]
    return "\n".join(out) + "\n", ok


if __name__ == "__main__":
    sys.exit(main())
