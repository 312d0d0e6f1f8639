"""Whole-body vibration per ISO 2631-1 on any vertical acceleration record."""

from __future__ import annotations

import json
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


def evaluate(acc: npt.ArrayLike, fs: float) -> dict[str, Any]:
    """a_w, VDV, MTVV, crest factor, ratios and the Annex C reaction of a record (m/s²)."""
    out: dict[str, Any] = json.loads(_frw.comfort_evaluate(np.ascontiguousarray(acc, dtype=np.float64), float(fs)))
    return out
