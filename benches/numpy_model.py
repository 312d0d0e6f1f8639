"""MODEL.md's paper-mode equations in NumPy, written apart from frw's Rust: the baselines'
model and the independent truth's."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

Vec = npt.NDArray[np.float64]
#: Road elevation (m) and rate (m/s) under the five stations at time t.
Road = Callable[[float], tuple[Vec, Vec]]


def linear_road(x: Vec, z: Vec, speed: float, stations: Vec) -> Road:
    """The road (x, z) linearly interpolated under the stations, the rear one over x[0]
    at t = 0, as frw places it."""
    x0, dx = x[0], x[1] - x[0]
    slope = np.diff(z) / dx
    cm0 = x0 - stations[-1]

    def road(t: float) -> tuple[Vec, Vec]:
        u = (cm0 + speed * t + stations - x0) / dx
        k = np.clip(u.astype(int), 0, len(z) - 2)
        f = u - k
        return z[k] + f * (z[k + 1] - z[k]), speed * slope[k]

    return road


def paper_rhs(
    p: dict[str, Any],
    stations: Vec,
    road: Road,
    extra: Callable[[Vec], Vec] | None = None,
) -> Callable[[float, Vec], Vec]:
    """dy/dt of the 14-state model (paper mode: no gravity, bilateral quadratic wheel).
    `p` holds mb, inertia, mw, ks, cs, cw, k1, k2 (SI; the station ones may be arrays of
    five); `extra(defl)` is an added
    suspension force (N, on the hull, up) for the deflections defl (m)."""
    l = stations

    def rhs(t: float, y: Vec) -> Vec:
        zb, th, zw, vb, om, vw = y[0], y[1], y[2:7], y[7], y[8], y[9:14]
        zr, vr = road(t)
        defl = zw - zb - l * th
        fs = p["ks"] * defl + p["cs"] * (vw - vb - l * om)
        if extra is not None:
            fs = fs + extra(defl)
        d = zr - zw
        fc = p["k1"] * d + p["k2"] * d * np.abs(d) + p["cw"] * (vr - vw)
        out = np.empty(14)
        out[:7] = y[7:]
        out[7] = fs.sum() / p["mb"]
        out[8] = (l * fs).sum() / p["inertia"]
        out[9:] = (fc - fs) / p["mw"]
        return out

    return rhs


def rk4_step(rhs: Callable[[float, Vec], Vec], t: float, y: Vec, dt: float) -> Vec:
    """One classical RK4 step of dy/dt = rhs(t, y)."""
    k1 = rhs(t, y)
    k2 = rhs(t + dt / 2, y + dt / 2 * k1)
    k3 = rhs(t + dt / 2, y + dt / 2 * k2)
    k4 = rhs(t + dt, y + dt * k3)
    out: Vec = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return out
