"""The paper's wheel stiffness fit (Section III, Table 1)."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from . import _frw


def fit(deflection: npt.ArrayLike, load: npt.ArrayLike) -> dict[str, Any]:
    """Least squares without intercept of F = K·δ and F = k1·δ + k2·δ² (δ in m, F in N) ->
    ``{"linear": {...}, "quadratic": {...}}`` with coefficients, reduced chi-square and adjusted R²."""
    return _frw.wheel_fit(np.ascontiguousarray(deflection, dtype=np.float64), np.ascontiguousarray(load, dtype=np.float64))
