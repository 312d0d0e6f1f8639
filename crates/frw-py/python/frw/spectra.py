"""Spectral estimates with ``scipy.signal``'s conventions and numbers (numpy in, numpy out).

Welch: periodic Hann window, 50 % overlap, constant detrend, one-sided density.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from . import _frw

Array = npt.NDArray[np.float64]
CArray = npt.NDArray[np.complex128]


def _f64(x: npt.ArrayLike) -> Array:
    return np.ascontiguousarray(x, dtype=np.float64)


def welch(x: npt.ArrayLike, fs: float = 1.0, nperseg: int = 256) -> tuple[Array, Array]:
    """One-sided PSD (unit²/Hz) -> (f, Pxx), as ``scipy.signal.welch(x, fs, nperseg=nperseg)``."""
    return _frw.welch(_f64(x), float(fs), int(nperseg))


def csd(x: npt.ArrayLike, y: npt.ArrayLike, fs: float = 1.0, nperseg: int = 256) -> tuple[Array, CArray]:
    """Cross-spectral density -> (f, Pxy), as ``scipy.signal.csd``."""
    return _frw.csd(_f64(x), _f64(y), float(fs), int(nperseg))


def coherence(x: npt.ArrayLike, y: npt.ArrayLike, fs: float = 1.0, nperseg: int = 256) -> tuple[Array, Array]:
    """Magnitude-squared coherence -> (f, Cxy), as ``scipy.signal.coherence``."""
    return _frw.coherence(_f64(x), _f64(y), float(fs), int(nperseg))


def frf(x: npt.ArrayLike, y: npt.ArrayLike, fs: float = 1.0, nperseg: int = 256) -> tuple[Array, CArray]:
    """H1 frequency-response estimate Pxy/Pxx from input x to output y -> (f, H)."""
    return _frw.frf_h1(_f64(x), _f64(y), float(fs), int(nperseg))


def band_levels(f: npt.ArrayLike, p: npt.ArrayLike, fmin: float = 0.5, fmax: float = 50.0) -> dict[str, Array]:
    """1/3-octave bands (base-10 centres) of a PSD on a uniform grid ->
    ``{"center", "lower", "upper", "power", "level_db"}`` arrays (power in unit²)."""
    bands = _frw.band_levels(_f64(f), _f64(p), float(fmin), float(fmax))
    keys = ("center", "lower", "upper", "power", "level_db")
    return {k: np.array([b[k] if b[k] is not None else -np.inf for b in bands], dtype=np.float64) for k in keys}


def find_peaks(f: npt.ArrayLike, p: npt.ArrayLike, min_prominence_db: float = 6.0) -> list[dict[str, Any]]:
    """Peaks of a positive spectrum with at least this prominence (dB) ->
    ``[{"index", "f", "value", "prominence_db"}]`` sorted by frequency."""
    return _frw.find_peaks(_f64(f), _f64(p), float(min_prominence_db))
