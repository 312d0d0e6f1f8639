"""docs/model.md's paper-mode equations in NumPy, written apart from frw's Rust: the baselines'
model and the independent truth's."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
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


@dataclass(frozen=True)
class Bending:
    """A first free-free bending mode of the hull: shape values `phi` at the five
    stations (1 at the hull's ends), frequency (Hz), damping ratio and modal mass (kg).
    Its coordinate q and rate are two more states after the 14 rigid ones."""

    phi: Vec
    frequency: float
    damping_ratio: float
    modal_mass: float


def paper_rhs(
    p: dict[str, Any],
    stations: Vec,
    road: Road,
    extra: Callable[[Vec], Vec] | None = None,
    wheel_extra: Callable[[Vec], Vec] | None = None,
    bending: Bending | None = None,
    wheel_time: Callable[[float], Vec] | None = None,
    internal: tuple[int, Callable[[Vec, Vec, Vec], tuple[Vec, Vec]]] | None = None,
    wheel_state: Callable[[Vec], Vec] | None = None,
) -> Callable[[float, Vec], Vec]:
    """dy/dt of the 14-state model (paper mode: no gravity, bilateral quadratic wheel),
    16 states with a bending mode. `p` holds mb, inertia, mw, ks, cs, cw, k1, k2 (SI; the
    station ones may be arrays of five); `extra(defl)` is an added suspension force (N,
    on the hull, up) for the deflections defl (m); `wheel_extra(rate)` an added contact
    force (N, on the wheel, up) for the tyre compression rates (m/s); `bending` deforms
    the hull above each station by phi_i*q, driven by the suspension forces;
    `wheel_time(t)` an added force (N, on each wheel, up) at time t, an excitation the
    road does not carry; `internal = (n, f)` n more states (after the 14 rigid ones, not
    with a bending mode) of an element with internal state in each suspension, `f(defl,
    rate, s)` giving its force on the hull (N, up) and the states' rates;
    `wheel_state(zw)` an added force (N, on each wheel, up) for the wheels' heights zw
    (m), one wheel pulling on another."""
    l = stations

    def rhs(t: float, y: Vec) -> Vec:
        zb, th, zw, vb, om, vw = y[0], y[1], y[2:7], y[7], y[8], y[9:14]
        zr, vr = road(t)
        q, qd = (y[14], y[15]) if bending is not None else (0.0, 0.0)
        phi = bending.phi if bending is not None else 0.0
        defl = zw - zb - l * th - phi * q
        fs = p["ks"] * defl + p["cs"] * (vw - vb - l * om - phi * qd)
        if extra is not None:
            fs = fs + extra(defl)
        if internal is not None:
            rate = vw - vb - l * om
            f_int, ds = internal[1](defl, rate, y[14 : 14 + internal[0]])
            fs = fs + f_int
        d = zr - zw
        fc = p["k1"] * d + p["k2"] * d * np.abs(d) + p["cw"] * (vr - vw)
        if wheel_extra is not None:
            fc = fc + wheel_extra(vr - vw)
        if wheel_time is not None:
            fc = fc + wheel_time(t)
        out = np.empty(y.size)
        out[:7] = y[7:14]
        out[7] = fs.sum() / p["mb"]
        out[8] = (l * fs).sum() / p["inertia"]
        out[9:14] = (fc - fs + (wheel_state(zw) if wheel_state is not None else 0.0)) / p["mw"]
        if internal is not None:
            out[14 : 14 + internal[0]] = ds
        if bending is not None:
            w = 2.0 * np.pi * bending.frequency
            out[14] = qd
            out[15] = (bending.phi * fs).sum() / bending.modal_mass - 2.0 * bending.damping_ratio * w * qd - w * w * q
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
