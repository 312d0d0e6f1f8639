"""Reproduce the paper's Fig. 7: hull bounce acceleration, linear vs nonlinear wheel,
in time (a) and frequency (b), on the same class-D road at 10 m/s (paper mode).

    python examples/fig7.py [out.png]
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

import frw

ROOT = Path(__file__).resolve().parents[1]


def main(out: Path) -> None:
    runs = {
        "LM (linear FRW)": frw.simulate(frw.Scenario.from_file(ROOT / "configs" / "paper_linear.toml")),
        "NM (quadratic FRW)": frw.simulate(frw.Scenario.from_file(ROOT / "configs" / "paper_nonlinear.toml")),
    }
    fig, (ax_t, ax_f) = plt.subplots(2, 1, figsize=(8, 7))
    for label, run in runs.items():
        ax_t.plot(run.t, run["body_acc"], lw=0.8, label=label)
        f, p = frw.spectra.welch(run["body_acc"], run.fs, 1024)
        ax_f.semilogy(f, p, lw=1.0, label=label)
        rms = run.metrics()["channels"]["body_acc"]["rms"]
        print(f"{label}: body_acc RMS {rms:.3f} m/s^2")
    ax_t.set(xlabel="t (s)", ylabel="body_acc (m/s²)", title="(a) hull bounce acceleration")
    ax_f.set(xlabel="f (Hz)", ylabel="PSD (m²/s⁴/Hz)", xlim=(0, 25), title="(b) its PSD (Welch)")
    for ax in (ax_t, ax_f):
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "out" / "fig7.png")
