"""`frw design` on the bundled M113 design file, against a grid search of the same budget.

    .venv/bin/python benches/design.py [--design configs/design_m113.toml] [--write-docs]

Runs the release binary twice in this process's machine, one after the other, with the
same flags: `frw design FILE` (argmin's particle swarm) and `frw design FILE --search
grid` (a grid of the same front budget; both then run the same four quadratic-vs-linear
searches). It prints each one's wall time and designs evaluated, the ratio, and the two
fronts' hypervolume and coverage, computed here with numpy from the JSON reports (an
implementation apart from the Rust one), the objectives scaled by the bundled design's.

Targets (issue: design the wheel): at least 2 000 designs over at least 6 conditions ×
60 s in under 2 minutes on 2 cores; the swarm's front dominating the grid's.

With `--write-docs` the measured section of docs/design.md is rewritten (the front, the
marked designs, the best-ride table, the paper's question in both modes, this benchmark)
and the front's plot is copied to docs/design_front.svg.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

import report as report_md

ROOT = Path(__file__).resolve().parent.parent
FRW = ROOT / "target" / "release" / "frw"
TARGET_SECONDS = 120.0
TARGET_DESIGNS = 2000


def run(args: list[str]) -> tuple[dict[str, Any], float]:
    t = time.perf_counter()
    out = subprocess.run([str(FRW), "--json", *args], check=True, capture_output=True, text=True)
    return json.loads(out.stdout), time.perf_counter() - t


def designs(r: dict[str, Any]) -> int:
    """Designs a run evaluated: the front's search, the marks, the law comparisons."""
    return int(r["evaluations"]) + len(r["marks"]) + sum(int(law["evaluations"]) for law in r["laws"])


def points(r: dict[str, Any], scale: np.ndarray) -> np.ndarray:
    names = [o[0] for o in r["objectives"]]
    p: np.ndarray = np.array([[d["objectives"][n] for n in names] for d in r["front"]], dtype=float) / scale
    return p


def dominated(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """For each row of b: whether some row of a is no worse everywhere (equal counts)."""
    return np.array([bool(np.any(np.all(a <= q, axis=1))) for q in b])


def hypervolume(p: np.ndarray, ref: np.ndarray) -> float:
    """Exact hypervolume of 2 or 3 objectives (slices along the last one)."""
    p = p[np.all(p < ref, axis=1)]
    if len(p) == 0:
        return 0.0
    if p.shape[1] == 2:
        order = np.argsort(p[:, 0], kind="stable")
        x, y = p[order, 0], np.minimum.accumulate(p[order, 1])
        widths = np.diff(np.append(x, ref[0]))
        return float(np.sum(widths * (ref[1] - y)))
    zs = np.unique(p[:, 2])
    edges = np.append(zs, ref[2])
    return float(sum(hypervolume(p[p[:, 2] <= z][:, :2], ref[:2]) * (edges[k + 1] - z) for k, z in enumerate(zs)))


def row_text(d: dict[str, Any], names: list[str], variables: list[str]) -> str:
    vals = " | ".join(f"{d['values'].get(v, float('nan')):.4g}" for v in variables)
    objs = " | ".join(f"{d['objectives'][n]:.4g}" for n in names)
    return f"{vals} | {objs} | {'yes' if d['feasible'] else 'no'}"


def says(r: dict[str, Any], spec: dict[str, Any], names: list[str], units: list[str]) -> list[str]:
    """The findings the report supports, as bullet points."""
    front, bundled = r["front"], r["marks"][0]["design"]
    out = []
    if front:
        best = front[0]
        a, b = names[0], names[1]
        out.append(
            f"- The best {a} on the front, {best['objectives'][a]:.4g} {units[0]}, is"
            f" {bundled['objectives'][a] / best['objectives'][a]:.1f} times below the bundled design's"
            f" {bundled['objectives'][a]:.4g} {units[0]}, at a {b} of {best['objectives'][b]:.4g} {units[1]} against"
            f" {bundled['objectives'][b]:.4g}: the two objectives mostly agree, so the front is short."
        )
        bounds = {v["name"]: v["bounds"] for v in r["variables"]}
        if "k2" in bounds:
            linear = sum(1 for d in front if d["values"]["k2"] <= 0.01 * bounds["k2"][1])
            out.append(f"- {linear} of the {len(front)} front designs have k2 within 1 % of 0: the linear law.")
        sag = spec.get("constraints", {}).get("sag")
        if sag and all(d["figures"].get("sag") is not None for d in front):
            worst = max(d["figures"]["sag"] for d in front)
            out.append(
                f"- The suspension is as soft as the sag limit allows: the front's largest static deflection is"
                f" {worst:.4f} m against the limit of {sag[1]} m."
            )
    for law in r["laws"]:
        q = law["quadratic"]
        if law["gain_percent"] is None or q is None:
            out.append(f"- {law['mode'].capitalize()} mode: no feasible design for one of the laws.")
            continue
        k2 = q["values"].get("k2", float("nan"))
        verdict = (
            "its best design is the linear wheel itself (k2 = 0), so the quadratic law gains nothing; the difference"
            " is the search's (one more variable for the same budget)"
            if k2 <= 0.01 * r["variables"][[v["name"] for v in r["variables"]].index("k2")]["bounds"][1]
            else ("the quadratic law rides better" if law["gain_percent"] > 0 else "the quadratic law rides worse")
        )
        out.append(
            f"- {law['mode'].capitalize()} mode: the quadratic search's best {names[0]} is"
            f" {abs(law['gain_percent']):.2f} % {'below' if law['gain_percent'] > 0 else 'above'} the linear search's;"
            f" {verdict}."
        )
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--design", type=Path, default=ROOT / "configs" / "design_m113.toml")
    ap.add_argument("--write-docs", action="store_true")
    a = ap.parse_args()
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "frw-cli"], check=True, cwd=ROOT)
    spec = tomllib.loads(a.design.read_text())
    conditions, duration = len(spec["mission"]), float(spec["design"].get("duration", 60.0))
    with tempfile.TemporaryDirectory() as tmp:
        swarm, t_swarm = run(["design", str(a.design), "--out", f"{tmp}/swarm"])
        grid, t_grid = run(["design", str(a.design), "--search", "grid"])
        svg = Path(tmp) / "swarm" / "front.svg"
        if a.write_docs:
            shutil.copy(svg, ROOT / "docs" / "design_front.svg")
    names = [o[0] for o in swarm["objectives"]]
    units = [o[1] for o in swarm["objectives"]]
    variables = [v["name"] for v in swarm["variables"]]
    bundled = swarm["marks"][0]["design"]
    scale = np.array([abs(bundled["objectives"][n]) for n in names])
    pa, pb = points(swarm, scale), points(grid, scale)
    ref = 1.1 * np.max(np.vstack([pa, pb]), axis=0)
    hv = (hypervolume(pa, ref), hypervolume(pb, ref))
    cov = (float(np.mean(dominated(pa, pb))), float(np.mean(dominated(pb, pa))))
    n_swarm, n_grid = designs(swarm), designs(grid)
    rate = n_swarm / t_swarm
    met_time = n_swarm >= TARGET_DESIGNS and conditions >= 6 and duration >= 60.0 and t_swarm < TARGET_SECONDS
    met_front = hv[0] > hv[1] and cov[0] > cov[1]
    lines = [
        f"swarm: {n_swarm} designs ({swarm['evaluations']} for the front) over {conditions} conditions x {duration:.0f} s"
        f" in {t_swarm:.1f} s ({rate:.1f} designs/s)   target < {TARGET_SECONDS:.0f} s for >= {TARGET_DESIGNS}: "
        f"{'met' if met_time else 'NOT MET'}",
        f"grid:  {n_grid} designs ({grid['evaluations']} for the front) in {t_grid:.1f} s; time ratio swarm/grid "
        f"{t_swarm / t_grid:.2f}",
        f"fronts: swarm {len(swarm['front'])} designs, grid {len(grid['front'])}; hypervolume {hv[0]:.5f} vs {hv[1]:.5f};"
        f" the swarm's front covers {100 * cov[0]:.0f} % of the grid's, the grid's {100 * cov[1]:.0f} % of the swarm's:"
        f" {'the swarm dominates' if met_front else 'NOT dominated'}",
    ]
    for law in swarm["laws"]:
        lines.append(f"{law['mode']} mode: quadratic vs best linear wheel {law['gain_percent']:+.2f} %"
                     if law["gain_percent"] is not None else f"{law['mode']} mode: no feasible design")
    print("\n".join(lines))
    if a.write_docs:
        head = "| " + " | ".join(variables + [f"{n} ({u})" for n, u in zip(names, units)] + ["feasible"]) + " |"
        rule = "|" + "---|" * (len(variables) + len(names) + 1)
        shown = swarm["front"][:: max(1, len(swarm["front"]) // 12)]
        body = [
            f"Measured {report_md.machine()} by `benches/design.py --write-docs` on "
            f"`{a.design.relative_to(ROOT)}`: {conditions} mission conditions of {duration:.0f} s each and the shock"
            " course; every figure below is from that run.",
            "",
            "![The front: absorbed power at the seat against RMS dynamic wheel load](design_front.svg)",
            "",
            f"**The front**: {len(swarm['front'])} feasible non-dominated designs of {swarm['evaluations']} "
            f"({'all' if len(shown) == len(swarm['front']) else f'{len(shown)}'} shown, by {names[0]}):",
            "",
            head,
            rule,
            *[f"| {row_text(d, names, variables)} |" for d in shown],
            "",
            "**Marked** (the same mission, the same roads):",
            "",
            "| design | " + head[2:],
            "|---" + rule,
            *[f"| {m['label']} | {row_text(m['design'], names, variables)} |" for m in swarm["marks"]],
            "",
            f"**Best {names[0]} for {names[1]} at most X** (the front's designs):",
            "",
            f"| {names[1]} ≤ | " + head[2:],
            "|---" + rule,
            *[f"| {b['at_most']:.4g} | {row_text(b['design'], names, variables)} |" for b in swarm["best"]],
            "",
            f"**The paper's question**: the best quadratic wheel against the best linear one, the suspension searched"
            f" too, for the lowest {names[0]} with {names[1]} no higher than the bundled design's"
            f" ({spec['design'].get('compare_budget', 300)} designs per search):",
            "",
            f"| mode | {names[1]} cap | quadratic: k1, k2 | {names[0]} | linear: K | {names[0]} | gain of the quadratic law |",
            "|---|---|---|---|---|---|---|",
        ]
        for law in swarm["laws"]:
            q, lin = law["quadratic"], law["linear"]
            gain = "none feasible" if law["gain_percent"] is None else f"{law['gain_percent']:+.2f} %"
            body.append(
                f"| {law['mode']} | {law['cap']:.4g} | {q['values']['k1']:.4g}, {q['values']['k2']:.4g} |"
                f" {q['objectives'][names[0]]:.4g} | {lin['values']['k1']:.4g} | {lin['objectives'][names[0]]:.4g} | {gain} |"
                if q and lin else f"| {law['mode']} | {law['cap']:.4g} | – | – | – | – | {gain} |"
            )
        body += ["", "**What it says** (computed from the report above):", ""] + says(swarm, spec, names, units)
        body += [
            "",
            "**Speed and the baseline** (the release binary, one run after the other, the same flags):",
            "",
            "| search | designs evaluated | of them for the front | wall (s) | designs/s | front | hypervolume |",
            "|---|---|---|---|---|---|---|",
            f"| particle swarm | {n_swarm} | {swarm['evaluations']} | {t_swarm:.1f} | {rate:.1f} | {len(swarm['front'])} |"
            f" {hv[0]:.5f} |",
            f"| grid, same budget | {n_grid} | {grid['evaluations']} | {t_grid:.1f} | {n_grid / t_grid:.1f} |"
            f" {len(grid['front'])} | {hv[1]:.5f} |",
            "",
            f"The swarm's front covers {100 * cov[0]:.0f} % of the grid's; the grid's covers {100 * cov[1]:.0f} % of the"
            " swarm's (hypervolume to 1.1 × the worst front value of each objective, objectives scaled by the"
            " bundled design's).",
        ]
        report_md.write_section("measured", "The M113 front, measured", "\n".join(body), ROOT / "docs" / "design.md")
    return 0 if met_time and met_front else 1


if __name__ == "__main__":
    sys.exit(main())
