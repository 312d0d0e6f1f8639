"""`frw diagnose` on runs from an independent truth: a NumPy implementation of docs/model.md's
paper-mode equations, written apart from frw's Rust, with hidden effects in forms the
library does not have.

    .venv/bin/python benches/independent.py [--cases 2] [--duration 60] [--kinds ...]

Kinds of truth (`--kinds`, all by default):

- `progressive_stop`: F = k_p·max(0, |defl| − c)², signed, a smooth stop that the
  library's piecewise-linear `bump_stop` approximates (in-library: expect bump_stop);
  c is 12–16 mm for a class D road and, with `--inputs measured`, scales with the road's
  deflections (half on class C, twice on E; k_p inversely), so every stop is touched;
- `none`: only parameter errors and sensor artefacts (expect nothing claimed);
- `v2_wheel_damper`: a velocity-squared wheel damper c2·δ̇·|δ̇| (outside the library:
  expect *unexplained*, with a wheel or load channel among those named);
- `hull_bending`: a hull bending mode of 12–25 Hz, driven by the suspension forces,
  seen by the hull accelerometer 1.0 m ahead of the centre of mass (outside: expect
  *unexplained*, body_acc named first, in a band within an octave of the mode: the
  suspension dampers couple to the mode and smear its peak);
- `sensor_delay`: one channel delayed 20–200 ms (expect *sensor*, that channel);
- `sensor_flip`: one channel's sign flipped (expect *sensor*, that channel);
- `stop+delay`: a progressive stop and a sensor delay together (expect bump_stop
  claimed and the delayed channel named as a sensor fault).

Kinds no earlier benchmark held, of which frw's library has none (a "none" for any of
them is the most expensive answer to get wrong):

- `hysteresis`: a Bouc–Wen element in every suspension, F = k_h·s with internal state
  ṡ = ẋ − β|ẋ|s − βẋ|s|, k_h 0.3–0.8 of k_s, yielding at 3–8 mm (expect anything but
  none or sensor: the residual tests must see what the incoherent floor used to hide);
- `periodic`: a track-shoe order, a force F₀·sin(2π(vt + l_i)/p) on each wheel with a
  shoe pitch p of 0.35–0.6 m, that the measured road does not carry (expect
  *unexplained* with a spectral line on a named channel);
- `clipping`: one channel saturates at 1.4–2.2 of its standard deviation (expect
  *sensor*, the channel named as clipping);
- `stuck`: one channel holds its value for 2–6 s (expect *sensor*, named as stuck);
- `spikes`: 5–20 isolated spikes of 8–15 standard deviations on one channel (expect
  *sensor*, named as spikes);
- `stop+friction`, `stop+friction+asymmetry`: a progressive stop with a Coulomb friction
  of 300–800 N (F·tanh(v/0.02)), and with 30–60 % more damping in rebound (expect every
  one of them named, and each one's share of the gain);
- `speed_friction`: a Coulomb friction whose force grows as the square of the speed,
  300–600 N at 10 m/s (expect friction named, its change between the runs reported);
- `speed_coupling`: the track belt as a string under a tension that grows as the square
  of the speed (the belt's centrifugal tension), 1.0–2.0e5 N at 10 m/s: each wheel is
  pulled towards its neighbours by T·(z_j − z_i)/d_ij over the span d_ij between their
  stations (0.66–0.68 m), a stiffness of 1.5–3e5 N/m at 10 m/s and 2.25× that at 15
  m/s (expect track_coupling named, with its change between the runs);
- `gain_drift`: one channel's gain drifts linearly by 15–40 % (either way) along each
  run, a sensor warming up (expect *sensor*, the channel named with its gain drift);
- `gyro_delay`: the pitch-rate gyro delayed by 20–60 ms (expect *sensor*, pitch_rate
  named as delayed).

`--nulls N` adds N null cases (`none`) drawn across sensor noise of 1–6 % and the rates
100–1000 Hz, `--twin-nulls N` N null `frw twin` cases across 1–6 % and 100 Hz – 2 kHz,
and prints each residual test's and data-quality check's false-alarm rate
over every channel of the nulls and the share of nulls still called none; with
`--write-docs` the table goes into `docs/benchmarks.md`.

Each truth run is integrated by RK4 at 0.5 ms on a class-D road from
`frw.road.synthesize`, starting mid-drive (the first 5 s are driven and dropped). The
base parameters are off by up to ±5 %. Accelerations are central differences of the
velocity states. Cases cycle through logger rates (200, 500, 1000, 100 Hz: anti-alias
decimation by `scipy.signal.decimate`) and channel sets (hull + deflections + wheel
accelerometers; hull + deflections + wheel loads; hull + deflections only), and 3 %
coloured noise is added. The nominal model is `configs/paper_nonlinear.toml`, and
`frw diagnose` runs in its own process on the CSV files.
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
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.signal

import frw
import report as report_md
from numpy_model import Bending, Vec, linear_road, paper_rhs, rk4_step

ROOT = Path(__file__).resolve().parent.parent
FRW = ROOT / "target" / "release" / "frw"
MODEL = ROOT / "configs" / "paper_nonlinear.toml"
TWIN_MODEL = ROOT / "configs" / "diagnose_nominal.toml"
TWIN_RATES = [100, 200, 500, 1000, 2000]
STATIONS = np.array([1.35, 0.69, 0.02, -0.66, -1.32])
HULL = ["body_acc", "pitch_rate"] + [f"defl_{i}" for i in range(1, 6)]
CHANNEL_SETS = {
    "wheel_acc": HULL + [f"wheel_acc_{i}" for i in range(1, 6)],
    "loads": HULL + [f"load_{i}" for i in range(1, 6)],
    "hull": HULL,
}
RATES = [200, 500, 1000, 100]
MEASURED_RATES = [100, 200, 500, 1000, 2000, 200, 100]
KINDS = ["progressive_stop", "none", "v2_wheel_damper", "hull_bending", "sensor_delay", "sensor_flip", "stop+delay"]
NEW_KINDS = ["hysteresis", "periodic", "clipping", "stuck", "spikes", "stop+friction", "stop+friction+asymmetry", "speed_friction",
             "speed_coupling", "gain_drift", "gyro_delay"]
TARGETS = {"inside": 0.90, "null": 0.90, "outside": 0.90, "sensor": 0.90, "shrink": 0.80, "seconds": 30.0,
           "new": 0.90, "quality": 0.90, "several": 0.90}
DT = 1e-3
LEAD = 5.0
SENSOR_X = 1.0


def beam_shape(x: Vec, length: float = 4.9) -> Vec:
    """First free-free bending mode of a uniform beam of `length` centred on x = 0,
    scaled to 1 at its ends."""
    beta, sigma = 4.730040745, 0.982502215
    u = beta * (x / length + 0.5)
    out: Vec = 0.5 * (np.cosh(u) + np.cos(u) - sigma * (np.sinh(u) + np.sin(u)))
    return out


ISO_CLASSES = {"A": 16e-6, "B": 64e-6, "C": 256e-6, "D": 1024e-6, "E": 4096e-6}


def iso_road(rng: np.random.Generator, road_class: str, waviness: float, length: float, dx: float) -> tuple[Vec, Vec]:
    """An ISO 8608 road of `road_class` (Gd(0.1 cycles/m) of the class's middle) at
    waviness `waviness`, `length` m at spacing `dx`, from 0.011 cycles/m up to its
    Nyquist wavenumber: complex Gaussian Fourier bins (Rayleigh amplitudes, uniform
    phases), not frw's harmonic road."""
    n = 1 << int(np.ceil(np.log2(length / dx)))
    f = np.fft.rfftfreq(n, dx)
    g = np.zeros_like(f)
    band = f >= 0.011
    g[band] = ISO_CLASSES[road_class] * (f[band] / 0.1) ** -waviness
    df = 1.0 / (n * dx)
    # one-sided G: E|Z_k|^2 = G df n^2 / 2 gives var z = sum G df
    bins = np.sqrt(g * df * n * n / 4.0) * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size))
    bins[-1] = bins[-1].real
    z = np.fft.irfft(bins, n)
    return np.asarray(np.arange(n) * dx, dtype=np.float64), np.asarray(z - z[0], dtype=np.float64)


def logger_filter(inputs: Inputs, fine: float, rate: float) -> Callable[[Vec], Vec]:
    """The logger's filter of `inputs` at the truth's rate `fine` (Hz) before samples are
    taken at `rate`: a function of one channel's fine samples."""
    if inputs.filter == "point":
        return lambda v: v
    if inputs.filter == "linear_phase":
        taps = scipy.signal.firwin(8 * round(fine / rate) + 1, 0.4 * rate, fs=fine)
        return lambda v: np.asarray(scipy.signal.convolve(v, taps)[: v.size], dtype=np.float64)
    corner = inputs.corner * rate
    if inputs.filter == "butterworth":
        sos = scipy.signal.butter(inputs.order, corner, fs=fine, output="sos")
    else:
        sos = scipy.signal.bessel(inputs.order, corner, fs=fine, output="sos", norm="mag")
    return lambda v: np.asarray(scipy.signal.sosfilt(sos, v), dtype=np.float64)


def draw_inputs(rng: np.random.Generator, index: int) -> Inputs:
    """The measurement conditions of case `index`, cycling filters and classes."""
    filters = ["point", "linear_phase", "butterworth", "bessel"]
    return Inputs(
        road_class="CDE"[index % 3],
        waviness=1.8 + 0.7 * rng.random(),
        road_noise=1e-4 + 4e-4 * rng.random(),
        filter=filters[(index // 2) % 4],
        order=int(rng.integers(2, 9)),
        corner=0.2 + 0.2 * rng.random(),
        colour="white" if index % 2 else "coloured",
    )


@dataclass
class Truth:
    kind: str
    factors: Vec
    stop: tuple[float, float] | None = None
    c2: float = 0.0
    bending: tuple[float, float] | None = None
    fault: tuple[str, str, float] | None = None  # (channel, "delay" | "flip" | "drift", delay s or drift share)
    noise: float = 0.03
    hysteresis: tuple[float, float] | None = None  # (k_h N/m, beta = gamma 1/m)
    periodic: tuple[float, float] | None = None  # (F0 N, shoe pitch m)
    quality: tuple[str, str, float] | None = None  # (channel, "clipping" | "stuck" | "spikes", size)
    friction: float | None = None  # Coulomb force N (at 10 m/s for speed_friction)
    tension: float | None = None  # the track belt's tension N at 10 m/s (speed_coupling)
    asymmetry: float = 0.0  # extra rebound damping, a fraction of c_s
    inputs: Inputs | None = None  # the inputs measured as a ride test measures them


@dataclass
class Inputs:
    """How a ride test measures its inputs and channels, in conventions frw does not share
    (`--inputs measured`): the road is this script's own ISO 8608 synthesis (complex
    Gaussian bins, waviness `waviness`) at `dx` spacing; the road channel is a point
    sample of it under the front station at the logger's rate with white noise of
    `road_noise` m rms; each channel goes through `filter` (`point`: point samples;
    `linear_phase`: a causal FIR, a pure delay of its half length; `butterworth` or
    `bessel`: an analog filter of `order` at `corner` x the logger's rate, discretised at
    the truth's step) before it is sampled; the sensor noise is white or coloured."""

    road_class: str
    waviness: float
    road_noise: float
    filter: str
    order: int
    corner: float
    colour: str
    dx: float = 0.005


def parameters(truth: Truth) -> dict[str, Any]:
    """The truth's parameters (SI), its factors applied to the nominal ones."""
    names = ("mb", "inertia", "ks", "cs", "k1", "k2", "cw")
    nominal = (5109.0, 12856.0, 104000.0, 22520.0, 2.01e5, 3.47e7, 300.0)
    p: dict[str, Any] = {k: v * f for k, v, f in zip(names, nominal, truth.factors, strict=True)}
    p["mw"] = 113.5
    return p


def step_of(truth: Truth, rate: int) -> float:
    """The truth's RK4 step (s): 1 ms, or with measured inputs at most a quarter of the
    logger's sample interval and 0.5 ms (the filters act on what lies between samples)."""
    return DT if truth.inputs is None else min(DT / 2, 0.25 / rate)


def road_of(truth: Truth, speed: float, seed: int, total: float) -> tuple[Vec, Vec]:
    """The truth's road (x, z), long enough for `total` s at `speed`."""
    if truth.inputs is None:
        return frw.road.synthesize("D", speed * total + 20.0, "fwn", seed, 0.025)
    i = truth.inputs
    return iso_road(np.random.default_rng(seed), i.road_class, i.waviness, speed * total + 20.0, i.dx)


def truth_run(rng: np.random.Generator, truth: Truth, speed: float, seed: int, duration: float, rate: int, channels: list[str]) -> dict[str, Vec]:
    p = parameters(truth)
    l = STATIONS
    total = duration + LEAD
    dt = step_of(truth, rate)
    x, z = road_of(truth, speed, seed, total)
    road = linear_road(x, z, speed, l)

    def progressive(defl: Vec) -> Vec:
        assert truth.stop is not None
        c, kp = truth.stop
        over = np.maximum(np.abs(defl) - c, 0.0)
        out: Vec = np.sign(defl) * kp * over * over
        return out

    def v2(rate_: Vec) -> Vec:
        out: Vec = truth.c2 * rate_ * np.abs(rate_)
        return out

    bend = None
    if truth.bending is not None:
        bend = Bending(beam_shape(l), truth.bending[0], truth.bending[1], p["mb"] / 4.0)
    internal = None
    if truth.friction is not None:
        f_c = truth.friction * (speed / 10.0) ** 2 if truth.kind == "speed_friction" else truth.friction
        extra_c = truth.asymmetry * p["cs"]

        def dry(defl: Vec, rate_: Vec, s_: Vec) -> tuple[Vec, Vec]:
            force: Vec = f_c * np.tanh(rate_ / 0.02) + extra_c * np.maximum(rate_, 0.0)
            return force, np.empty(0)

        internal = (0, dry)
    if truth.hysteresis is not None:
        kh, beta = truth.hysteresis

        def bouc_wen(defl: Vec, rate_: Vec, s_: Vec) -> tuple[Vec, Vec]:
            ds: Vec = rate_ - beta * np.abs(rate_) * s_ - beta * rate_ * np.abs(s_)
            force: Vec = kh * s_
            return force, ds

        internal = (5, bouc_wen)
    wheel_time = None
    if truth.periodic is not None:
        f0, pitch = truth.periodic

        def shoes(t: float) -> Vec:
            out: Vec = f0 * np.sin(2.0 * np.pi * (speed * t + l) / pitch)
            return out

        wheel_time = shoes
    belt = None
    if truth.tension is not None:
        tension = truth.tension * (speed / 10.0) ** 2
        spans = -np.diff(l)  # m, front to rear

        def belt(zw: Vec) -> Vec:
            pull = tension * np.diff(zw) / spans  # N, span i's pull up on wheel i
            out = np.zeros(5)
            out[:-1] += pull
            out[1:] -= pull
            return out

    rhs = paper_rhs(p, l, road, progressive if truth.stop else None, v2 if truth.c2 else None, bend, wheel_time, internal,
                    belt)
    n = round(total / dt)
    y = np.zeros(16 if bend else 14 + (internal[0] if internal else 0))
    # start from the static state on a flat road: the first LEAD seconds are dropped
    rec = np.empty((n + 1, y.size))
    loads = np.empty((n + 1, 5))
    zr1 = np.empty(n + 1)
    for s in range(n + 1):
        t = s * dt
        rec[s] = y
        zr, vr = road(t)
        zr1[s] = zr[0]
        d = zr - y[2:7]
        fc = p["k1"] * d + p["k2"] * d * np.abs(d) + p["cw"] * (vr - y[9:14])
        loads[s] = fc + (v2(vr - y[9:14]) if truth.c2 else 0.0)
        if s == n:
            break
        y = rk4_step(rhs, t, y, dt)
    return logged(rng, truth, rec, loads, zr1, dt, speed, rate, channels, bend)


def logged(rng: np.random.Generator, truth: Truth, rec: Vec, loads: Vec, zr1: Vec, dt: float, speed: float, rate: int,
           channels: list[str], bend: Bending | None = None) -> dict[str, Vec]:
    """The logger's files of one truth run: its states `rec` (every step of `dt`), wheel
    loads and road under the front station turned into `channels` at `rate`, with the
    truth's faults, filter and noise."""
    l = STATIONS
    inputs = truth.inputs
    n = rec.shape[0] - 1
    acc = np.gradient(rec[:, 7:14], dt, axis=0)
    body_acc = acc[:, 0]
    phi_q = np.zeros((n + 1, 5))
    if bend is not None:
        body_acc = body_acc + beam_shape(np.array([SENSOR_X]))[0] * np.gradient(rec[:, 15], dt)
        phi_q = rec[:, 14:15] * bend.phi
    clean = {
        "body_acc": body_acc,
        "pitch_rate": rec[:, 8],
        **{f"defl_{i + 1}": rec[:, 2 + i] - rec[:, 0] - l[i] * rec[:, 1] - phi_q[:, i] for i in range(5)},
        **{f"wheel_acc_{i + 1}": acc[:, 2 + i] for i in range(5)},
        **{f"load_{i + 1}": loads[:, i] for i in range(5)},
    }
    if truth.fault is not None:
        ch, how, delay = truth.fault
        if how == "delay":
            k = round(delay / dt)
            clean[ch] = np.concatenate([np.full(k, clean[ch][0]), clean[ch][:-k]])
        elif how == "flip":
            clean[ch] = -clean[ch]
        else:
            # a gain from 1 - drift/2 to 1 + drift/2 over the logged run (the lead dropped)
            tau = np.clip((np.arange(n + 1) - round(LEAD / dt)) / (n - round(LEAD / dt)), 0.0, 1.0) - 0.5
            clean[ch] = clean[ch] * (1.0 + delay * tau)
    q = round(1.0 / (dt * rate))
    start = round(LEAD / dt)
    keep = slice(start // q, None)
    t_out: Vec = np.asarray((np.arange(0, n + 1, q) * dt)[keep] - LEAD, dtype=np.float64)
    out: dict[str, Vec] = {"t": t_out, "speed": np.full(t_out.size, speed)}

    def down(v: Vec) -> Vec:
        """Anti-alias decimation to the logger's rate, lead dropped."""
        d: Vec = scipy.signal.decimate(v, q, ftype="fir", zero_phase=True) if q > 1 else v
        return np.asarray(d[keep], dtype=np.float64)

    if inputs is None:
        out["road_1"] = down(zr1)
    else:
        # the road channel: point samples of the road under the front station, with noise
        out["road_1"] = zr1[::q][keep] + inputs.road_noise * rng.standard_normal(t_out.size)
        logger = logger_filter(inputs, 1.0 / dt, rate)

        def down(v: Vec) -> Vec:
            return np.asarray(logger(v)[::q][keep], dtype=np.float64)

    b_, a_ = scipy.signal.butter(1, min(20.0, 0.4 * rate), fs=float(rate))
    for name in channels:
        v = down(clean[name])
        white = rng.standard_normal(v.size)
        noise = white if inputs is not None and inputs.colour == "white" else scipy.signal.lfilter(b_, a_, white)
        out[name] = v + truth.noise * np.std(v) * noise / np.std(noise)
    if truth.quality is not None:
        ch, how, size = truth.quality
        x = out[ch]
        sd = float(np.std(x))
        if how == "clipping":
            m = float(np.mean(x))
            out[ch] = np.clip(x, m - size * sd, m + size * sd)
        elif how == "stuck":
            k0 = int(rng.integers(x.size // 4, x.size // 2))
            x = x.copy()
            x[k0 : k0 + round(size * rate)] = x[k0]
            out[ch] = x
        else:
            x = x.copy()
            at = rng.choice(np.arange(rate, x.size - rate), size=int(size), replace=False)
            x[at] += sd * (8.0 + 7.0 * rng.random(at.size)) * rng.choice([-1.0, 1.0], at.size)
            out[ch] = x
    return out


def plain_batch(truths: list[Truth], roads: list[tuple[Vec, Vec]], speeds: list[float], total: float, dt: float) -> list[tuple[Vec, Vec, Vec]]:
    """Truth runs with nothing hidden in the vehicle (paper mode, the parameters of each
    truth), integrated side by side by one vectorised RK4 of the same equations as
    `paper_rhs`: each run's states at every step of `dt`, its wheel loads and its road
    under the front station."""
    b = len(truths)
    ps = [parameters(t) for t in truths]
    col = {k: np.array([p[k] for p in ps])[:, None] for k in ps[0]}
    l = STATIONS
    width = max(z.size for _, z in roads)
    zz = np.zeros((b, width))
    for j, (_, z) in enumerate(roads):
        zz[j, : z.size] = z
        zz[j, z.size :] = z[-1]
    dx = np.array([x[1] - x[0] for x, _ in roads])[:, None]
    v = np.array(speeds)[:, None]
    cm0 = -l[-1]
    rows = np.arange(b)[:, None]

    def road(t: float) -> tuple[Vec, Vec]:
        u = (cm0 + v * t + l) / dx
        k = np.clip(u.astype(int), 0, width - 2)
        f = u - k
        a, c = zz[rows, k], zz[rows, k + 1]
        return a + f * (c - a), v * (c - a) / dx

    def rhs(t: float, y: Vec) -> Vec:
        zr, vr = road(t)
        defl = y[:, 2:7] - y[:, :1] - l * y[:, 1:2]
        fs = col["ks"] * defl + col["cs"] * (y[:, 9:14] - y[:, 7:8] - l * y[:, 8:9])
        d = zr - y[:, 2:7]
        fc = col["k1"] * d + col["k2"] * d * np.abs(d) + col["cw"] * (vr - y[:, 9:14])
        out = np.empty_like(y)
        out[:, :7] = y[:, 7:14]
        out[:, 7] = fs.sum(axis=1) / col["mb"][:, 0]
        out[:, 8] = (l * fs).sum(axis=1) / col["inertia"][:, 0]
        out[:, 9:14] = (fc - fs) / col["mw"]
        return out

    n = round(total / dt)
    y = np.zeros((b, 14))
    rec = np.empty((n + 1, b, 14))
    loads = np.empty((n + 1, b, 5))
    zr1 = np.empty((n + 1, b))
    for s in range(n + 1):
        t = s * dt
        rec[s] = y
        zr, vr = road(t)
        zr1[s] = zr[:, 0]
        d = zr - y[:, 2:7]
        loads[s] = col["k1"] * d + col["k2"] * d * np.abs(d) + col["cw"] * (vr - y[:, 9:14])
        if s < n:
            y = rk4_step(rhs, t, y, dt)
    return [(rec[:, j], loads[:, j], zr1[:, j]) for j in range(b)]


def write(path: Path, cols: dict[str, Vec]) -> None:
    names = list(cols)
    np.savetxt(path, np.column_stack([cols[k] for k in names]), delimiter=",", header=",".join(names), comments="", fmt="%.9g")


def draw(kind: str, rng: np.random.Generator, channels: list[str]) -> Truth:
    t = Truth(kind, 1.0 + 0.05 * (2.0 * rng.random(7) - 1.0))
    if kind in ("progressive_stop", "stop+delay"):
        # travel ~1.3x the RMS deflection of paper mode on class D; ~3e8 N/m^2
        t.stop = (0.012 + 0.004 * rng.random(), 2e8 + 2e8 * rng.random())
    if kind == "v2_wheel_damper":
        t.c2 = 4e3 + 8e3 * rng.random()
    if kind == "hull_bending":
        t.bending = (12.0 + 13.0 * rng.random(), 0.03 + 0.03 * rng.random())
    if kind in ("sensor_delay", "stop+delay"):
        t.fault = (channels[int(rng.integers(len(channels)))], "delay", 0.02 + 0.18 * rng.random())
    if kind == "sensor_flip":
        t.fault = (channels[int(rng.integers(len(channels)))], "flip", 0.0)
    if kind == "gain_drift":
        t.fault = (channels[int(rng.integers(len(channels)))], "drift", (0.15 + 0.25 * rng.random()) * rng.choice([-1.0, 1.0]))
    if kind == "gyro_delay":
        t.fault = ("pitch_rate", "delay", 0.02 + 0.04 * rng.random())
    if kind == "none":
        t.noise = 0.01 + 0.05 * rng.random()
    if kind in ("stop+friction", "stop+friction+asymmetry"):
        t.stop = (0.012 + 0.004 * rng.random(), 2e8 + 2e8 * rng.random())
        t.friction = 300.0 + 500.0 * rng.random()
    if kind == "stop+friction+asymmetry":
        t.asymmetry = 0.3 + 0.3 * rng.random()
    if kind == "speed_friction":
        t.friction = 300.0 + 300.0 * rng.random()
    if kind == "speed_coupling":
        t.tension = 1.0e5 + 1.0e5 * rng.random()
    if kind == "hysteresis":
        # k_h 0.3-0.8 of the suspension's stiffness, saturating at k_h/(2 beta): a yield
        # deflection 1/(2 beta) of 3-8 mm, about half the RMS suspension deflection
        t.hysteresis = (104000.0 * (0.3 + 0.5 * rng.random()), 1.0 / (2.0 * (0.003 + 0.005 * rng.random())))
    if kind == "periodic":
        t.periodic = (300.0 + 500.0 * rng.random(), 0.35 + 0.25 * rng.random())
    if kind in ("clipping", "stuck", "spikes"):
        ch = channels[int(rng.integers(len(channels)))]
        size = {"clipping": 1.4 + 0.8 * rng.random(), "stuck": 2.0 + 4.0 * rng.random(), "spikes": float(rng.integers(5, 21))}[kind]
        t.quality = (ch, kind, size)
    return t


def score(truth: Truth, d: dict[str, Any]) -> tuple[str, bool, str]:
    """(class, hit, what was said) for one diagnosis."""
    v = d["verdict"]
    unfit = [u["channel"] for u in v["unfit"]]
    faults = [f["channel"] for f in v["sensor_faults"]]
    said = f"{v['kind']} {'+'.join(v['effects']) or '-'} unfit {unfit[:3]} faults {faults}"
    k = truth.kind
    if k == "none":
        return "null", v["kind"] == "none", said
    if k in ("stop+friction", "stop+friction+asymmetry"):
        want = {"bump_stop", "friction"} | ({"damper_asymmetry"} if k.endswith("asymmetry") else set())
        said += f" shares {v.get('effect_shares')}"
        return "several", v["kind"] == "effect" and want <= set(v["effects"]), said
    if k == "speed_friction":
        trend = v.get("run_dependent")
        said += f" trend {trend['message'] if trend else '-'}"
        return "several", v["kind"] == "effect" and "friction" in v["effects"], said
    if k == "speed_coupling":
        trend = v.get("run_dependent")
        said += f" trend {trend['message'] if trend else '-'}"
        named = v["kind"] == "effect" and "track_coupling" in v["effects"]
        return "several", named and trend is not None and trend["effect"] == "track_coupling", said
    if k == "hysteresis":
        return "new", v["kind"] not in ("none", "sensor", "error"), said
    if k == "periodic":
        lines = [u for u in v["unfit"] if "spectral line" in u.get("residual_tests", "")]
        said += f" line on {[u['channel'] for u in lines][:3]}"
        return "new", v["kind"] == "unexplained" and bool(lines), said
    if k in ("clipping", "stuck", "spikes"):
        assert truth.quality is not None
        found = [(q["channel"], q["problem"]) for q in v.get("data_quality", [])]
        said += f" data quality {found[:4]}"
        return "quality", v["kind"] == "sensor" and (truth.quality[0], k) in found, said
    if k == "progressive_stop":
        return "inside", v["kind"] == "effect" and v["effects"][:1] == ["bump_stop"], said
    if k == "stop+delay":
        assert truth.fault is not None
        return "inside", v["kind"] == "effect" and v["effects"][:1] == ["bump_stop"] and truth.fault[0] in faults, said
    if k in ("sensor_delay", "sensor_flip", "gyro_delay"):
        assert truth.fault is not None
        return "sensor", v["kind"] == "sensor" and faults == [truth.fault[0]], said
    if k == "gain_drift":
        assert truth.fault is not None
        drifting = [f["channel"] for f in v["sensor_faults"] if "gain_drift" in f.get("faults", [])]
        return "sensor", v["kind"] == "sensor" and drifting == [truth.fault[0]], said
    if k == "hull_bending":
        assert truth.bending is not None
        first = v["unfit"][0] if v["unfit"] else None
        band_ok = first is not None and 0.5 <= first["band"] / truth.bending[0] <= 2.0
        said += f" band {first['band'] if first else '-'} Hz (mode {truth.bending[0]:.1f} Hz)"
        return "outside", v["kind"] == "unexplained" and unfit[:1] == ["body_acc"] and band_ok, said
    # v2 wheel damper: a wheel-side channel among the unfit
    wheel_side = any(c.startswith(("load_", "wheel_acc_")) for c in unfit)
    return "outside", v["kind"] == "unexplained" and wheel_side, said


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", type=int, default=2, help="cases per kind")
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--kinds", nargs="*", default=KINDS + NEW_KINDS, choices=KINDS + NEW_KINDS)
    ap.add_argument("--nulls", type=int, default=0, help="null cases across noise levels and rates, for the false-alarm rates")
    ap.add_argument("--twin-nulls", type=int, default=0, help="null `frw twin` cases across noise levels and rates 100 Hz - 2 kHz, added to the nulls")
    ap.add_argument("--write-docs", action="store_true", help="write the false-alarm table into docs/benchmarks.md")
    ap.add_argument("--keep", type=Path, help="keep the runs and diagnoses in this directory")
    ap.add_argument("--inputs", choices=["exact", "measured"], default="exact",
                    help="measured: the road, the road channel and the logger's filter as a ride test measures them (Inputs)")
    ap.add_argument("--baseline", type=Path, help="a baseline frw binary that diagnoses every null too; its share called none goes beside each condition cell")
    ap.add_argument("--reuse", action="store_true", help="take the runs already in --keep's directory instead of integrating them again (the truths are seeded)")
    ap.add_argument("--frw", type=Path, help="the frw binary to diagnose with (a baseline's); default: build target/release/frw")
    a = ap.parse_args()
    exe = a.frw or FRW
    if a.frw is None:
        subprocess.run(["cargo", "build", "--release", "--bin", "frw"], cwd=ROOT, check=True)
    rows: list[tuple[str, bool, float, int, float | None]] = []
    jobs = [(kind, k) for kind in a.kinds for k in range(a.cases)] + [("none", a.cases + k) for k in range(a.nulls)]
    nulls: list[dict[str, Any]] = []
    conditions: list[tuple[Truth, int, str, str | None]] = []
    with tempfile.TemporaryDirectory() as scratch:
        tmp = a.keep or Path(scratch)
        tmp.mkdir(parents=True, exist_ok=True)
        # the truths are made on both cores (each one is a single-threaded NumPy RK4)
        with concurrent.futures.ProcessPoolExecutor(2) as pool:
            all_jobs: list[Job] = [(kind, k, index, a.duration, tmp, a.inputs == "measured") for index, (kind, k) in enumerate(jobs)]
            # measured-input nulls are integrated side by side, half on each core
            if a.reuse:
                kept = [kept_case(j) for j in all_jobs]
                made_kept = [c for c in kept if c is not None]
                all_jobs = [j for j, c in zip(all_jobs, kept, strict=True) if c is None]
            batched = [j for j in all_jobs if j[5] and j[0] == "none"]
            single = [j for j in all_jobs if j not in batched]
            halves = [batched[0::2], batched[1::2]]
            made = list(pool.map(make_case, single)) + [c for h in pool.map(make_batch, [h for h in halves if h]) for c in h]
            if a.reuse:
                made = made_kept + made
        for truth, files, rate, set_name in made:
            kind, k = truth.kind, files[0].name.rsplit("_", 2)[1]
            start = time.perf_counter()
            out = subprocess.run(
                [str(exe), "diagnose", "--model", str(MODEL), "--fit", str(files[0]), "--holdout", str(files[1]),
                 "--corrected", str(Path(tmp) / "c.toml"), "--json"],
                capture_output=True, text=True,
            )
            seconds = time.perf_counter() - start
            label = f"{kind:<17} {k} {rate:>4} Hz {set_name:<9} noise {100 * truth.noise:3.1f} %"
            if truth.inputs is not None:
                i = truth.inputs
                label += f" {i.road_class} w {i.waviness:.2f} road {1e3 * i.road_noise:.2f} mm {i.filter}{i.order if i.filter in ('butterworth', 'bessel') else ''} {i.colour}"
            if out.returncode != 0:
                print(f"{label} REFUSED {out.stderr.strip().splitlines()[-1]}", flush=True)
                rows.append((score(truth, {"verdict": {"kind": "error", "effects": [], "unfit": [], "sensor_faults": []}})[0], False, seconds, rate, None))
                continue
            d: dict[str, Any] = json.loads(out.stdout)
            (tmp / f"{kind}_{k}_diagnosis.json").write_text(out.stdout)
            (tmp / f"{kind}_{k}_truth.json").write_text(json.dumps(truth_record(truth, rate, set_name)))
            cls, hit, said = score(truth, d)
            if kind == "none":
                nulls.append(d)
                base_kind = None
                if a.baseline is not None:
                    base = subprocess.run(
                        [str(a.baseline), "diagnose", "--model", str(MODEL), "--fit", str(files[0]), "--holdout", str(files[1]),
                         "--corrected", str(Path(tmp) / "c.toml"), "--json"],
                        capture_output=True, text=True,
                    )
                    base_kind = json.loads(base.stdout)["verdict"]["kind"] if base.returncode == 0 else "error"
                conditions.append((truth, rate, d["verdict"]["kind"], base_kind))
            shrink = None
            if cls == "inside":
                sh = d["shrink"]
                oracle = next((c["holdout_cost"] for c in d["candidates"] if c["name"] == "bump_stop"), None)
                if oracle is not None and sh["nominal_cost"] > oracle:
                    shrink = (sh["nominal_cost"] - sh["chosen_cost"]) / (sh["nominal_cost"] - oracle)
            rows.append((cls, hit, seconds, rate, shrink))
            print(
                f"{label} {said}  held-out {d['shrink']['nominal_cost']:.4f} -> {d['shrink']['chosen_cost']:.4f}"
                f"  {seconds:5.1f} s  {'ok' if hit else 'MISS'}",
                flush=True,
            )
        for j in range(a.twin_nulls):
            rate, noise = TWIN_RATES[j % len(TWIN_RATES)], 0.01 + 0.05 * ((j * 7) % 11) / 10.0
            out_dir = Path(tmp) / f"twin_null_{j}"
            subprocess.run([str(exe), "twin", "--model", str(TWIN_MODEL), "--out", str(out_dir), "--effects", "none",
                            "--rate", str(rate), "--noise", f"{noise:.3f}", "--seed", str(700 + j)],
                           check=True, capture_output=True)
            runs = out_dir / "runs"
            start = time.perf_counter()
            out = subprocess.run([str(exe), "diagnose", "--model", str(TWIN_MODEL), "--fit", str(runs / "case_000_fit.csv"),
                                  "--holdout", str(runs / "case_000_holdout.csv"), "--corrected", str(out_dir / "c.toml"), "--json"],
                                 capture_output=True, text=True)
            seconds = time.perf_counter() - start
            label = f"twin none {j} {rate:>4} Hz noise {100 * noise:3.1f} %"
            if out.returncode != 0:
                print(f"{label} REFUSED {out.stderr.strip().splitlines()[-1]}", flush=True)
                rows.append(("null", False, seconds, rate, None))
                continue
            d = json.loads(out.stdout)
            nulls.append(d)
            hit = d["verdict"]["kind"] == "none"
            rows.append(("null", hit, seconds, rate, None))
            print(f"{label} {d['verdict']['kind']}  {seconds:5.1f} s  {'ok' if hit else 'MISS'}", flush=True)
    if nulls:
        table = false_alarms(nulls, a.inputs == "measured")
        if any(c[0].inputs is not None for c in conditions):
            table += "\n\n" + by_condition(conditions)
        print()
        print(table)
        if a.write_docs:
            if a.inputs == "measured":
                report_md.write_section("independent-nulls-measured", "Null cases whose inputs are measured as a ride test measures them",
                                        f"Written by `benches/independent.py --inputs measured --nulls {a.nulls}` {report_md.machine()}"
                                        f"{'; the baseline share is the binary given as `--baseline` (the code before the inputs were measured), on the same files' if a.baseline else ''}.\n\n{table}")
            else:
                report_md.write_section("independent-nulls", "Residual tests and data-quality checks on null cases", f"Written by `benches/independent.py --nulls {a.nulls}` {report_md.machine()}.\n\n{table}")
    return report(rows)


Job = tuple[str, int, int, float, Path, bool]


def truth_record(truth: Truth, rate: int, set_name: str) -> dict[str, Any]:
    """What a kept case's truth was, for scorers that read the kept runs and diagnoses
    (`benches/uncertainty.py --independent`): the kind, the base parameters' factors in
    the order of `parameters`, the logger's rate, the channel set, the sensor fault
    (channel, how, size) and the measured inputs."""
    return {"kind": truth.kind, "factors": [float(f) for f in truth.factors], "rate": rate, "channels": set_name,
            "noise": truth.noise, "fault": None if truth.fault is None else [truth.fault[0], truth.fault[1], float(truth.fault[2])],
            "inputs": None if truth.inputs is None else asdict(truth.inputs)}


def kept_case(job: Job) -> tuple[Truth, list[Path], int, str] | None:
    """Job `job`'s case from the run files a seeded earlier run left, if both are there."""
    kind, k, index, _, tmp, measured = job
    files = [Path(tmp) / f"{kind}_{k}_{tag}.csv" for tag in ("fit", "holdout")]
    if not all(f.exists() for f in files):
        return None
    _, truth, rate, set_name = case_truth(kind, index, measured)
    return truth, files, rate, set_name


def make_batch(jobs: list[Job]) -> list[tuple[Truth, list[Path], int, str]]:
    """The null cases of `jobs` (kind `none`, measured inputs) as `make_case` makes them,
    their runs integrated side by side ([`plain_batch`]) a step size at a time."""
    drawn = []
    for kind, k, index, duration, tmp, _ in jobs:
        assert kind == "none"
        rng, truth, rate, set_name = case_truth(kind, index, True)
        runs = [(tag, 8.0 + 3.0 * rng.random() if tag == "fit" else 12.0 + 3.0 * rng.random(), int(rng.integers(1, 10**6)))
                for tag in ("fit", "holdout")]
        drawn.append((rng, truth, rate, set_name, k, duration, tmp, runs))
    out: dict[int, list[Path]] = {}
    for dt in sorted({step_of(d[1], d[2]) for d in drawn}):
        group = [(j, d) for j, d in enumerate(drawn) if step_of(d[1], d[2]) == dt]
        total = max(d[5] for _, d in group) + LEAD
        flat = [(j, d, tag, speed, seed) for j, d in group for tag, speed, seed in d[7]]
        sims = plain_batch([d[1] for _, d, *_ in flat], [road_of(d[1], sp, sd, total) for _, d, _, sp, sd in flat],
                           [sp for *_, sp, _ in flat], total, dt)
        for (j, d, tag, speed, _), (rec, loads, zr1) in zip(flat, sims, strict=True):
            rng, truth, rate, set_name, k, duration, tmp, _ = d
            n = round((duration + LEAD) / dt) + 1
            cols = logged(rng, truth, rec[:n], loads[:n], zr1[:n], dt, speed, rate, CHANNEL_SETS[set_name])
            path = Path(tmp) / f"none_{k}_{tag}.csv"
            write(path, cols)
            out.setdefault(j, []).append(path)
    return [(d[1], out[j], d[2], d[3]) for j, d in enumerate(drawn)]


def case_truth(kind: str, index: int, measured: bool) -> tuple[np.random.Generator, Truth, int, str]:
    """Case `index`'s random stream, truth, logger rate and channel set."""
    rng = np.random.default_rng(1000 + 17 * index)
    rate = (MEASURED_RATES if measured else RATES)[index % len(MEASURED_RATES if measured else RATES)]
    sets = ["wheel_acc", "loads"] if kind == "v2_wheel_damper" else list(CHANNEL_SETS)
    set_name = sets[index % len(sets)]
    truth = draw(kind, rng, CHANNEL_SETS[set_name])
    if measured:
        truth.inputs = draw_inputs(rng, index)
        if truth.stop is not None:
            # the stop's travel drawn for class D, scaled with the road's deflections (as
            # the square root of the class's level: half on C, twice on E), its rate as
            # one over it: a stop that touches on a class C road as often as on a class D
            # one, not one never reached (C) or engaged half the time (E)
            scale = float(np.sqrt(ISO_CLASSES[truth.inputs.road_class] / ISO_CLASSES["D"]))
            truth.stop = (truth.stop[0] * scale, truth.stop[1] / scale)
        if kind == "none":
            truth.noise = 0.005 + 0.055 * rng.random()
    return rng, truth, rate, set_name


def make_case(job: Job) -> tuple[Truth, list[Path], int, str]:
    """One case's truth, drawn from its index's seed, written as fit and held-out CSVs;
    with `measured`, its inputs measured as a ride test measures them ([`Inputs`])."""
    kind, k, index, duration, tmp, measured = job
    rng, truth, rate, set_name = case_truth(kind, index, measured)
    channels = CHANNEL_SETS[set_name]
    files = []
    for tag, speed in (("fit", 8.0 + 3.0 * rng.random()), ("holdout", 12.0 + 3.0 * rng.random())):
        cols = truth_run(rng, truth, speed, int(rng.integers(1, 10**6)), duration, rate, channels)
        path = Path(tmp) / f"{kind}_{k}_{tag}.csv"
        write(path, cols)
        files.append(path)
    return truth, files, rate, set_name


def false_alarms(nulls: list[dict[str, Any]], measured: bool = False) -> str:
    """Each residual test's and data-quality check's false-alarm rate over the null
    cases' channels, and the share of nulls called none, as a Markdown table."""
    channels = sum(len(d["verdict"]["residual_tests"]) for d in nulls)
    runs_channels = sum(2 * len(d["verdict"]["residual_tests"]) for d in nulls)
    tests = [r for d in nulls for r in d["verdict"]["residual_tests"]]
    count = {
        "spectral line": sum(bool(r["lines"]) for r in tests),
        "dependence on state (binned)": sum(r["state"] is not None for r in tests),
        "predicted by the states": sum(r.get("predicted") is not None for r in tests),
        "shared with other channels": sum(r.get("shared") is not None for r in tests),
        "nonstationarity": sum(r["nonstationarity"] is not None for r in tests),
        "predicted or shared on one physical group only (reported, not counted)": sum(bool(r.get("uncounted")) for r in tests),
        "spectral line the fit run does not replicate, short of the one-run rate (reported, not counted)": sum(bool(r.get("held_out_only")) for r in tests),
    }
    quality = {p: sum(q["problem"] == p for d in nulls for q in d["verdict"]["data_quality"]) for p in ("clipping", "stuck", "spikes", "noisy")}
    called = sum(d["verdict"]["kind"] == "none" for d in nulls)
    rates = sorted({round(d["analysis_rate"]) for d in nulls})
    lines = [
        f"{len(nulls)} null cases (NumPy truths and `frw twin` cases with no hidden effect; sensor noise "
        f"{'0.5–6 %, white and coloured, the inputs measured (Inputs)' if measured else '1–6 % coloured'}, logger rates "
        f"100 Hz – 2 kHz, analysed at {', '.join(map(str, rates))} Hz).",
        "",
        "| test | flagged | of | false-alarm rate |",
        "|---|---|---|---|",
    ]
    for name, c in count.items():
        lines.append(f"| residual: {name} (held-out channels) | {c} | {channels} | {c / channels:.4f} |")
    for name, c in quality.items():
        lines.append(f"| data quality: {name} (run channels) | {c} | {runs_channels} | {c / runs_channels:.4f} |")
    lines.append(f"| **nulls called none** | {called} | {len(nulls)} | {called / len(nulls):.3f} (target ≥ 0.95) |")
    return "\n".join(lines)


def by_condition(conditions: list[tuple[Truth, int, str, str | None]]) -> str:
    """The share of measured-input nulls called none in each condition cell (rate, sensor
    noise, road class, road-channel noise, logger filter), as a Markdown table, with the
    baseline binary's share on the same files where one was run."""
    cells: dict[tuple[str, str], list[tuple[bool, bool | None]]] = {}
    for t, rate, kind, base in conditions:
        i = t.inputs
        if i is None:
            continue
        keys = {
            "rate": f"{rate} Hz",
            "sensor noise": "0.5-2 %" if t.noise < 0.02 else ("2-4 %" if t.noise < 0.04 else "4-6 %"),
            "noise colour": i.colour,
            "road class": i.road_class,
            "road-channel noise": "0.1-0.25 mm" if i.road_noise < 2.5e-4 else "0.25-0.5 mm",
            "logger filter": i.filter,
            "all": "every null",
        }
        for name, value in keys.items():
            cells.setdefault((name, value), []).append((kind == "none", None if base is None else base == "none"))
    with_base = any(b is not None for got in cells.values() for _, b in got)
    head = "| condition | cell | nulls | called none | share |" + (" baseline share |" if with_base else "")
    lines = [head, "|---|---|---|---|---|" + ("---|" if with_base else "")]
    for (name, value), got in sorted(cells.items(), key=lambda kv: (kv[0][0] == "all", kv[0])):
        n_none = sum(g for g, _ in got)
        row = f"| {name} | {value} | {len(got)} | {n_none} | {n_none / len(got):.2f} |"
        if with_base:
            row += f" {sum(bool(b) for _, b in got) / len(got):.2f} |"
        lines.append(row)
    return "\n".join(lines)


def report(rows: list[tuple[str, bool, float, int, float | None]]) -> int:
    print()
    ok = True
    names = {
        "inside": "in-library top-1 (bump_stop for a progressive stop)",
        "null": "null cases claim nothing",
        "outside": "out-of-library unexplained, right channel (and band)",
        "sensor": "sensor faults named as sensor, with the channel",
        "new": "new kinds (hysteresis, periodic) not called none",
        "quality": "clipping, stuck, spikes named as data quality",
        "several": "two or three effects all named; a speed-dependent friction or coupling named with its trend",
    }
    for cls, name in names.items():
        got = [hit for c, hit, *_ in rows if c == cls]
        if not got:
            continue
        value = sum(got) / len(got)
        met = value >= TARGETS[cls]
        ok &= met
        print(f"{name:<56} {value:6.3f}  (target >= {TARGETS[cls]:.2f}, n = {len(got)})  {'met' if met else 'NOT MET'}")
    shrinks = [s for c, _, _, _, s in rows if c == "inside" and s is not None]
    if shrinks:
        m = statistics.mean(shrinks)
        ok &= m >= TARGETS["shrink"]
        print(f"{'held-out shrink / oracle (mean, in-library)':<56} {m:6.3f}  (target >= {TARGETS['shrink']:.2f}, n = {len(shrinks)})  {'met' if m >= TARGETS['shrink'] else 'NOT MET'}")
    for rate in sorted({r for *_, r, _ in rows}):
        s = [sec for _, _, sec, r, _ in rows if r == rate]
        met = max(s) <= TARGETS["seconds"]
        ok &= met
        print(f"{f'wall time at {rate} Hz, median / max (s)':<56} {statistics.median(s):6.1f} / {max(s):.1f}  (target <= {TARGETS['seconds']:.0f} s)  {'met' if met else 'NOT MET'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
