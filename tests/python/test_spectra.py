"""frw.spectra equals scipy.signal to 1e-9 relative on random signals."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal as ss

import frw


def _close(a: np.ndarray, b: np.ndarray) -> None:
    scale = np.max(np.abs(b))
    assert a.shape == b.shape
    assert np.max(np.abs(a - b)) <= 1e-9 * scale


@pytest.mark.parametrize("nperseg", [16, 64, 255, 256, 1000])
def test_welch_csd_coherence_match_scipy(nperseg: int) -> None:
    rng = np.random.default_rng(nperseg)
    x = rng.standard_normal(5003)
    y = np.convolve(x, [0.5, -0.3, 0.1], mode="same") + 0.2 * rng.standard_normal(5003) + 3.0
    fs = 123.4
    f, p = frw.spectra.welch(x, fs, nperseg)
    f2, p2 = ss.welch(x, fs, nperseg=nperseg)
    _close(f, f2)
    _close(p, p2)
    f, c = frw.spectra.csd(x, y, fs, nperseg)
    _, c2 = ss.csd(x, y, fs, nperseg=nperseg)
    _close(c, c2)
    _, coh = frw.spectra.coherence(x, y, fs, nperseg)
    _, coh2 = ss.coherence(x, y, fs, nperseg=nperseg)
    _close(coh, coh2)
    _, h = frw.spectra.frf(x, y, fs, nperseg)
    _, pxx = ss.welch(x, fs, nperseg=nperseg)
    _close(h, c2 / pxx)


def test_band_levels_integrate_the_psd_and_peaks_find_a_sine() -> None:
    fs = 200.0
    t = np.arange(40_000) / fs
    x = np.sin(2 * np.pi * 8.0 * t) + 0.01 * np.random.default_rng(1).standard_normal(t.size)
    f, p = frw.spectra.welch(x, fs, 2000)
    bands = frw.spectra.band_levels(f, p, 1.0, 50.0)
    k = int(np.argmax(bands["power"]))
    assert abs(bands["center"][k] - 10 ** 0.9) < 1e-9  # the 8 Hz band
    assert abs(bands["power"].sum() - 0.5) < 0.01
    peaks = frw.spectra.find_peaks(f, p, 20.0)
    assert [round(pk["f"], 3) for pk in peaks] == [8.0]
