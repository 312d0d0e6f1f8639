"""Modes and linear frequency response of the linearised half-vehicle model."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from . import _frw
from .scenario import Scenario

Array = npt.NDArray[np.float64]
CArray = npt.NDArray[np.complex128]


def modes(scenario: Scenario, wheel_stiffness: float | None = None) -> dict[str, Any]:
    """Undamped natural frequencies (Table 3 layout, labelled) and damped modes, as
    ``frw modes --json``. ``wheel_stiffness`` (N/m) overrides the tangent stiffness
    (Table 3 uses 6.24e5)."""
    return _frw.modes(scenario._native, wheel_stiffness)


def frf(scenario: Scenario, f: npt.ArrayLike) -> dict[str, CArray]:
    """Frequency response at f (Hz) from the road under station 1 to every channel."""
    names, cols = _frw.frf(scenario._native, np.ascontiguousarray(f, dtype=np.float64))
    return {n: c for n, c in zip(names, cols, strict=True) if n not in ("t",) and not n.startswith("contact")}


def response_psd(scenario: Scenario, f: npt.ArrayLike) -> dict[str, Array]:
    """Analytic one-sided response PSDs (unit²/Hz) on the scenario's synthetic road."""
    names, cols = _frw.response_psd(scenario._native, np.ascontiguousarray(f, dtype=np.float64))
    return {n: c for n, c in zip(names, cols, strict=True) if n not in ("t",) and not n.startswith("contact")}


def response_rms(scenario: Scenario, f: npt.ArrayLike) -> dict[str, float]:
    """Analytic RMS of each channel: the trapezoidal integral of :func:`response_psd` over f."""
    names, rms = _frw.response_rms(scenario._native, np.ascontiguousarray(f, dtype=np.float64))
    return {n: r for n, r in zip(names, rms, strict=True) if n not in ("t",) and not n.startswith("contact")}
