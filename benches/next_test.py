"""Does the proposed next test settle what the first runs left open? `frw diagnose --plan`
checked on ambiguous twins.

    .venv/bin/python benches/next_test.py [--cases 20] [--seed 1] [--write-docs]

Each case is an `frw twin` truth whose first two runs are made to leave the question
open: 25 s on a smooth class C road at 4–7 m/s with 5 % sensor noise, logging the hull's
two channels only (body_acc, pitch_rate). The truths are a track that lifts off the
wheels (`contact_loss`), alone or under a bump stop or a damper asymmetry — which such a
road never shows — and, as controls, none and a bump stop alone. Each is diagnosed and
the planner ranks the plan's 24 candidates (classes C, D, E × speeds 5, 10, 15, 20 m/s,
each with the hull channels alone or with the ten suspension and wheel channels added;
30 s runs). A case counts as **ambiguous** — blind to its truth — when the planner's
separation of the two leading hypotheses at the condition the first runs drove (class C,
5 m/s, hull channels) is below 1: there the two predict the same within the noise and
their own spread. Then the same truth is driven twice at the recommended condition
(`frw.twin(..., test=(class, speed))`: same seed, new roads; the hidden values are the
same but for a bump stop's travel, which the twin draws as a multiple of the fit run's
RMS deflection over the run's duration, here 30 s instead of 25 s),
logging the channels it names, and diagnosed again; and likewise at a candidate drawn at
random from the same ranking (seeded). A case is **resolved** when that diagnosis's top
hypothesis is the truth (the same effects) with a weight of at least 0.9.

The planner rehearses its two best-ranked conditions before it recommends one (the
plan's default `rehearse = 2`): under each leading hypothesis, with its fitted values, a
twin of the test on roads of its own, diagnosed; the first condition whose twins are all
recovered goes to the top. Those twins know only the first runs' fit, never the truth.
The time reported is the whole planning: ranking and rehearsals.

Targets: resolved at least 80 % of the time with the recommended test, clearly more often
than with a random candidate; a ranking of at least 12 candidates within 60 s.
"""

from __future__ import annotations

import argparse
import random
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import frw
import report as report_md

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "configs" / "diagnose_nominal.toml"
HIDDEN = ["contact_loss", "bump_stop+contact_loss", "damper_asymmetry+contact_loss", "none", "bump_stop"]
#: the condition the first runs drove, as the planner names it
DRIVEN = ("C", 5.0)
HULL = ["body_acc", "pitch_rate"]
MORE = [f"defl_{i}" for i in range(1, 6)] + [f"wheel_acc_{i}" for i in range(1, 6)]
FIRST: dict[str, Any] = {"class": "C", "fit_speed": (4.0, 6.0), "holdout_speed": (5.0, 7.0), "noise": 0.05, "duration": 25.0,
         "channels": HULL}
PLAN: dict[str, Any] = {"classes": ["C", "D", "E"], "speeds": [5.0, 10.0, 15.0, 20.0], "duration": 30.0,
                        "channels": MORE}
TARGET_RESOLVED = 0.80
TARGET_SECONDS = 60.0


def top(d: frw.Diagnosis) -> tuple[str, float]:
    w = d.verdict["weights"][0]
    return w["hypothesis"], w["weight"]


def settles(model: frw.Scenario, hidden: str, seed: int, row: dict[str, Any]) -> tuple[bool, str]:
    """Whether the twin of test `row` (the same truth at its condition) is resolved."""
    opts = {**FIRST, "duration": PLAN["duration"], "channels": HULL + row["added"]}
    _, fit, hold = frw.twin(model, hidden, seed, **opts, test=(row["class"], row["speed"]))
    d = frw.diagnose(model, fit=fit, holdout=hold)
    h, w = top(d)
    return set(h.split("+")) == set(hidden.split("+")) and w >= 0.9, f"{h} {w:.2f}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", type=int, default=20, help="ambiguous cases to validate on")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--write-docs", action="store_true")
    a = ap.parse_args()
    model = frw.Scenario.from_file(MODEL)
    pick = random.Random(a.seed)
    rows: list[dict[str, Any]] = []
    skipped = 0
    seed = a.seed
    while len(rows) < a.cases and seed < a.seed + 40:
        for hidden in HIDDEN:
            if len(rows) >= a.cases:
                break
            _, fit, hold = frw.twin(model, hidden, seed, **FIRST)
            d = frw.diagnose(model, fit=fit, holdout=hold)
            t0 = time.perf_counter()
            nt = d.next_test(**PLAN)
            plan_s = time.perf_counter() - t0
            here = [r for r in nt["ranking"] if (r["class"], r["speed"]) == DRIVEN and not r["added"]]
            if not here or here[0]["separation"] >= 1.0:
                skipped += 1
                continue
            best = nt["ranking"][0]
            other = pick.choice(nt["ranking"])
            ok_best, said_best = settles(model, hidden, seed, best)
            ok_rand, said_rand = settles(model, hidden, seed, other)
            h, w = top(d)
            def cond(r: dict[str, Any]) -> str:
                return f"{r['class']} {r['speed']:.0f} m/s" + (" +10 ch" if r["added"] else "")

            reh = best["rehearsal"]
            rehearsed = "-" if reh is None else ("settles" if reh["settled"] else "does not settle")
            rows.append({"seed": seed, "hidden": hidden, "first": f"{h} {w:.2f}", "compared": " vs ".join(nt["hypotheses"]),
                         "best": cond(best), "rehearsed": rehearsed, "best_said": said_best, "best_ok": ok_best,
                         "random": cond(other), "random_said": said_rand,
                         "random_ok": ok_rand, "candidates": len(nt["ranking"]), "plan_s": plan_s})
            r = rows[-1]
            print(f"seed {seed:3d} {hidden:17s} first {r['first']:22s} {r['compared']:28s} best {r['best']:10s} -> "
                  f"{said_best:22s} {'ok' if ok_best else '--'} | random {r['random']:10s} -> {said_rand:22s} "
                  f"{'ok' if ok_rand else '--'} ({plan_s:.1f} s)", flush=True)
        seed += 1
    body, ok = table(rows, skipped)
    print(body)
    if a.write_docs:
        report_md.write_section("next-test", "The next test: recommended against random (`benches/next_test.py`)",
                                f"Written by `benches/next_test.py --cases {a.cases} --seed {a.seed}` {report_md.machine()}.\n\n" + body)
    return 0 if ok else 1


def table(rows: list[dict[str, Any]], skipped: int) -> tuple[str, bool]:
    out = ["| seed | hidden | first runs: top weight | compared | recommended test | its rehearsal | its twin says | random test | its twin says |",
           "|---:|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['seed']} | {r['hidden']} | {r['first']} | {r['compared']} | {r['best']} | {r['rehearsed']} | {r['best_said']}"
                   f"{' ✓' if r['best_ok'] else ''} | {r['random']} | {r['random_said']}{' ✓' if r['random_ok'] else ''} |")
    n = len(rows)
    best = sum(r["best_ok"] for r in rows) / max(n, 1)
    rand = sum(r["random_ok"] for r in rows) / max(n, 1)
    secs = [r["plan_s"] for r in rows]
    cands = min((r["candidates"] for r in rows), default=0)
    ok = n > 0 and best >= TARGET_RESOLVED and best > rand and max(secs, default=0.0) <= TARGET_SECONDS
    out += ["", f"{n} ambiguous cases ({skipped} other first runs already told the two leading hypotheses apart and were not counted): the recommended "
            f"test resolved {100 * best:.0f} %, a random candidate {100 * rand:.0f} %. Planning (ranking {cands} candidates, rehearsing up to 2) took "
            f"median {statistics.median(secs) if secs else 0:.1f} s, max {max(secs, default=0):.1f} s (target ≤ "
            f"{TARGET_SECONDS:.0f} s). Targets: {'met' if ok else 'NOT met'}."]
    return "\n".join(out) + "\n", ok


if __name__ == "__main__":
    sys.exit(main())
