"""The military ride criteria from Python, checked against scipy's own discretisation."""

from __future__ import annotations

import numpy as np
import scipy.signal

import frw

FT = 3.280839895


def test_absorbed_power_equals_scipys_bilinear_filter() -> None:
    fs = 500.0
    rng = np.random.default_rng(3)
    t = np.arange(0, 40, 1 / fs)
    acc = 9.81 + scipy.signal.lfilter(*scipy.signal.butter(2, 15.0, fs=fs), rng.standard_normal(t.size))
    # H(s) = 14.5 s (s + 44) / ((s + 63)(s^2 + 24 s + 750)), Tustin without prewarping
    b, a = scipy.signal.bilinear([14.5, 14.5 * 44.0, 0.0], np.polymul([1.0, 63.0], [1.0, 24.0, 750.0]), fs=fs)
    # the filter starts in its steady state at the first sample (1 g absorbs nothing)
    y, _ = scipy.signal.lfilter(b, a, (acc - acc[0]) * FT, zi=np.zeros(3))
    want = float(np.mean(y**2))
    got = frw.comfort.absorbed_power(acc, fs, filter="bilinear")
    assert abs(got / want - 1.0) < 1e-9, (got, want)
    assert frw.comfort.absorbed_power(np.full(5000, 9.81), 1000.0) == 0.0


def test_the_exact_filter_is_the_analogue_k_at_250_hz_where_the_bilinear_one_is_not() -> None:
    # a ride-like random record at 250 Hz (Chrono's lowest rate), its absorbed power from
    # the analogue |H(j2πf)|² on the record's own spectrum (scipy.signal.freqs)
    fs = 250.0
    rng = np.random.default_rng(11)
    n = int(120 * fs)
    acc = scipy.signal.lfilter(*scipy.signal.butter(2, 30.0, fs=fs), rng.standard_normal(n))
    num, den = [14.5, 14.5 * 44.0, 0.0], np.polymul([1.0, 63.0], [1.0, 24.0, 750.0])
    spec = np.fft.rfft(acc * FT)
    f = np.fft.rfftfreq(n, 1 / fs)
    _, h = scipy.signal.freqs(num, den, worN=2 * np.pi * f)
    weight = np.full(f.size, 2.0)
    weight[0] = 1.0
    if n % 2 == 0:
        weight[-1] = 1.0
    analogue = float(np.sum(weight * np.abs(h * spec) ** 2) / n**2)
    exact = frw.comfort.absorbed_power(acc, fs)
    chrono = frw.comfort.absorbed_power(acc, fs, filter="bilinear")
    assert abs(exact / analogue - 1.0) < 5e-3, (exact, analogue)
    # the bilinear filter's warping reads this record low
    assert chrono / analogue - 1.0 < -0.01, (chrono, analogue)


def test_a_4_hz_sine_absorbs_the_spec_figure() -> None:
    fs = 1000.0
    t = np.arange(0, 60, 1 / fs)
    acc = np.sqrt(2.0) * np.sin(2 * np.pi * 4.0 * t)
    # docs/ride-criteria.md: 2.1115 W for 1 m/s^2 rms at 4 Hz; the filter's start-up is
    # in the first second
    assert abs(frw.comfort.absorbed_power(acc, fs) / 2.1115 - 1.0) < 5e-3


def test_the_shock_peak_is_two_butterworth_low_passes() -> None:
    fs = 2000.0
    t = np.arange(0, 2, 1 / fs)
    bump = np.where((t >= 0.5) & (t < 0.55), 3 * 9.80665 * np.sin(np.pi * (t - 0.5) / 0.05), 0.0)
    # scipy's 4-pole Butterworth, bilinear without prewarping (analog design, then Tustin)
    out = bump / 9.80665
    for fc in (75.0, 30.0):
        b_s, a_s = scipy.signal.butter(4, 2 * np.pi * fc, analog=True)
        b, a = scipy.signal.bilinear(b_s, a_s, fs=fs)
        out = scipy.signal.lfilter(b, a, out)
    peak, at = frw.comfort.shock_peak(bump, fs)
    # the same filter as sections (frw) and as one polynomial (scipy): equal to rounding
    assert abs(peak - float(out.max())) < 1e-9 and at == int(np.argmax(out)), (peak, out.max(), at)
