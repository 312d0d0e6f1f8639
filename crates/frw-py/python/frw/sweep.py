"""Design sweeps: the cartesian product of scenario axes, run locally in threads or on any
``concurrent.futures.Executor`` (for example a Dask ``distributed`` cluster's
``client.get_executor()``)."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor, ThreadPoolExecutor
from typing import Any

from . import _frw
from .scenario import Scenario


def _point(scenario: _frw.ScenarioFile) -> dict[str, Any]:
    """Runs one point (module level, so executors can pickle it by reference)."""
    return _frw.run_figures(scenario)


def sweep(base: Scenario, axes: Mapping[str, Any], executor: Executor | None = None) -> list[dict[str, Any]]:
    """Runs ``base`` at every combination of ``axes`` (name -> values; names as for
    :meth:`Scenario.with_` and ``frw sweep``, the last axis varying fastest) and returns
    one row per run, ``{"index", "coordinates", "metrics": {channel: {"max", "rms"}},
    "comfort": {"cg", "seat"}, "shock"}``, the same as the rows of ``frw sweep --json``.

    The grid is the library's (the one ``frw sweep`` expands), and every point is
    validated before any run starts. Without ``executor`` the runs go to one thread per
    core (the GIL is released while each runs). Results do not depend on the executor:
    each run is seeded by its own scenario.
    """
    grid = _frw.Grid(base._native, dict(axes))
    points = [grid.point(i) for i in range(len(grid))]
    if executor is None:
        with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as local:
            results = list(local.map(_point, points))
    else:
        results = list(executor.map(_point, points))
    return [{"index": i, "coordinates": grid.coordinates(i), **r} for i, r in enumerate(results)]


def limits(
    rows: Sequence[Mapping[str, Any]],
    ride_limit: Mapping[str, Any] | None = None,
    shock_limit: Mapping[str, Any] | None = None,
) -> list[dict[str, Any]]:
    """The ride- and shock-limited speeds of sweep ``rows`` (from :func:`sweep`, with a
    ``run.speed`` axis), computed by the same analysis as ``frw sweep``'s ``limits``.

    ``ride_limit`` takes ``a_w`` (m/s² limits), ``absorbed_power`` (W, 6.0 in NRMM
    practice) and ``position`` (``"seat"`` or ``"cg"``); ``shock_limit`` takes ``peak``
    (g, 2.5). One dict per group of the other axes and limit (and per obstacle for the
    shock): ``group`` (coordinates), ``criterion``, ``position``, ``obstacle``, ``limit``,
    ``unit``, ``speed`` (m/s, or None), ``crossing`` (``at``, ``below_range`` or
    ``not_reached``), ``speeds`` and ``values``.
    """
    out = _frw.sweep_limits(
        [dict(r) for r in rows],
        None if ride_limit is None else dict(ride_limit),
        None if shock_limit is None else dict(shock_limit),
    )
    for row in out:
        # The library's crossing is "below_range", "not_reached" or {"at": speed}.
        c = row.pop("speed")
        row["crossing"], row["speed"] = ("at", c["at"]) if isinstance(c, dict) else (c, None)
        row.setdefault("obstacle", None)
    return out
