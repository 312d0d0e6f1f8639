"""Whole-body vibration per ISO 2631-1, and the military ride criteria (absorbed power,
the shock peak), on any vertical acceleration record."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from . import _frw

Array = npt.NDArray[np.float64]


def wk(f: npt.ArrayLike) -> npt.NDArray[np.complex128]:
    """The Wk weighting (complex) at frequencies f (Hz)."""
    return _frw.comfort_wk(np.ascontiguousarray(f, dtype=np.float64))


def weight(acc: npt.ArrayLike, fs: float) -> Array:
    """The Wk-weighted acceleration (m/s²) of a record sampled at fs (Hz)."""
    return _frw.comfort_weight(np.ascontiguousarray(acc, dtype=np.float64), float(fs))


def evaluate(acc: npt.ArrayLike, fs: float, filter: str = "exact") -> dict[str, Any]:
    """a_w, VDV, MTVV, crest factor, ratios, the Annex C reaction and the absorbed power
    of a record (m/s²); ``filter`` as in :func:`absorbed_power`."""
    return _frw.comfort_evaluate(np.ascontiguousarray(acc, dtype=np.float64), float(fs), filter)


def absorbed_power(acc: npt.ArrayLike, fs: float, filter: str = "exact") -> float:
    """Absorbed power (W) of a vertical acceleration record (m/s²) sampled at fs (Hz): the
    record in ft/s² through the filter of Project Chrono's ``ChAbsorbedPowerVertical``,
    H(s) = 14.5·s·(s + 44)/((s + 63)(s² + 24 s + 750)), and the mean square of its
    output. ``filter="exact"`` applies H's own impulse response (K(f) = |H(j2πf)|² at
    every rate); ``"bilinear"`` is Chrono's Tustin transform, which reads 4 % low at
    20 Hz when sampled at 250 Hz. 6 W at the driver's seat is the usual ride limit. A
    constant offset (1 g) absorbs nothing."""
    return _frw.comfort_absorbed_power(np.ascontiguousarray(acc, dtype=np.float64), float(fs), filter)


def shock_peak(acc: npt.ArrayLike, fs: float) -> tuple[float, int]:
    """The shock criterion of a vertical seat acceleration record (m/s²) at fs (Hz), as
    Project Chrono's shock demos compute it (4-pole Butterworth low-passes at 75 and
    30 Hz, in g): (largest value in g, its sample index). 2.5 g is the usual limit."""
    return _frw.comfort_shock_peak(np.ascontiguousarray(acc, dtype=np.float64), float(fs))
