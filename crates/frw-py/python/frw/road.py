"""ISO 8608 / GB 7031 road profiles: synthesis and the PSD check."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from . import _frw

Array = npt.NDArray[np.float64]

#: Geometric-mean Gd(n0) of each class (m³), n0 = 0.1 cycles/m (Table 4).
GD_N0: dict[str, float] = dict(_frw.GD_N0)


def iso_psd(n: npt.ArrayLike, road_class: str = "D") -> Array:
    """Target one-sided spatial PSD Gd(n) = Gd(n0)·(n/n0)^-2 (m³), n in cycles/m."""
    return _frw.road_iso_psd(np.ascontiguousarray(n, dtype=np.float64).ravel(), road_class).reshape(np.shape(n))


def synthesize(
    road_class: str = "D", length: float = 2000.0, method: str = "fwn", seed: int = 1, dx: float = 0.025
) -> tuple[Array, Array]:
    """A class road ``length`` m long -> (x, z) in m; ``method`` is ``"fwn"`` (exact
    Ornstein–Uhlenbeck filtered white noise) or ``"harmonic"``; ChaCha20 ``seed``."""
    return _frw.road_synthesize(road_class, float(length), method, int(seed), float(dx))


def psd_check(z: npt.ArrayLike, dx: float, road_class: str = "D") -> dict[str, Any]:
    """Welch PSD of a profile against Gd(n) in 1/3-octave bands over 0.05–5 cycles/m, as
    ``frw road --json``: ``bands`` (n, measured, target, deviation_db) and
    ``max_band_deviation_db``."""
    return _frw.road_psd_check(np.ascontiguousarray(z, dtype=np.float64), float(dx), road_class)
