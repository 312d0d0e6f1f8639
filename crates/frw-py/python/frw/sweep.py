"""Design sweeps: the cartesian product of scenario axes, run locally in threads or on any
``concurrent.futures.Executor`` (for example a Dask ``distributed`` cluster's
``client.get_executor()``)."""

from __future__ import annotations

import itertools
import json
import os
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor, ThreadPoolExecutor
from typing import Any

from . import _frw
from .errors import InputError
from .scenario import Scenario


def _point(payload: tuple[str, str]) -> dict[str, Any]:
    """Runs one point (module level, so executors can pickle it by reference)."""
    out: dict[str, Any] = json.loads(_frw.run_metrics(*payload))
    return out


def sweep(base: Scenario, axes: Mapping[str, Any], executor: Executor | None = None) -> list[dict[str, Any]]:
    """Runs ``base`` at every combination of ``axes`` (name -> values; names as for
    :meth:`Scenario.with_`, the last axis varying fastest) and returns one row per run,
    ``{"index", "coordinates", "metrics": {channel: {"max", "rms"}}, "comfort": {"cg", "seat"}}``,
    the same as the rows of ``frw sweep --json``.

    Every point is validated before any run starts. Without ``executor`` the runs go to
    one thread per core (the GIL is released while each runs). Results do not depend on
    the executor: each run is seeded by its own scenario.
    """
    if not axes:
        raise InputError("sweep needs at least one axis")
    keys = list(axes)
    resolved = [Scenario._resolve(k) for k in keys]
    for i, k in enumerate(resolved):
        if k in resolved[:i]:
            raise InputError(f"axes `{keys[resolved.index(k)]}` and `{keys[i]}` both set {k}: keep one")
    for k in keys:
        if isinstance(axes[k], str | bytes) or not isinstance(axes[k], Sequence):
            raise InputError(f"axis `{k}` must be a list of values, got {type(axes[k]).__name__}")
    values = [list(axes[k]) for k in keys]
    for k, v in zip(keys, values, strict=True):
        if not v:
            raise InputError(f"axis `{k}` has no values")
    combos = list(itertools.product(*values))
    scenarios = [base.with_(**dict(zip(keys, c, strict=True))) for c in combos]
    payloads = [(json.dumps(sc.to_dict()), sc.path) for sc in scenarios]
    if executor is None:
        with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as local:
            results = list(local.map(_point, payloads))
    else:
        results = list(executor.map(_point, payloads))
    return [
        {"index": i, "coordinates": dict(zip(resolved, c, strict=True)), **r}
        for i, (c, r) in enumerate(zip(combos, results, strict=True))
    ]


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
    ride = dict(ride_limit or {})
    unknown = set(ride) - {"a_w", "absorbed_power", "position"}
    if unknown:
        raise InputError(f"unknown ride_limit key(s) {sorted(unknown)}: use a_w, absorbed_power, position")
    shock = dict(shock_limit or {})
    if set(shock) - {"peak"}:
        raise InputError(f"unknown shock_limit key(s) {sorted(set(shock) - {'peak'})}: use peak")
    position = str(ride.get("position", "seat"))
    groups: list[str] = []
    coords: dict[str, dict[str, Any]] = {}
    speeds: list[float] = []
    for r in rows:
        c = dict(r["coordinates"])
        if "run.speed" not in c:
            raise InputError("limits need a speed axis (run.speed) in the sweep")
        speeds.append(float(c.pop("run.speed")))
        label = json.dumps(c, sort_keys=True)
        groups.append(label)
        coords[label] = c
    place = "seat" if position == "seat" else "cg"
    out = _frw.sweep_limits(
        groups,
        speeds,
        [float(r["comfort"][place]["a_w"]) for r in rows],
        [float(r["comfort"][place]["absorbed_power"]) for r in rows],
        [[(s["shape"], s["at"], s["size"], s["peak_g"]) for s in r.get("shock", [])] for r in rows],
        position,
        [float(v) for v in ride.get("a_w", [])],
        None if ride.get("absorbed_power") is None else float(ride["absorbed_power"]),
        None if shock.get("peak") is None else float(shock["peak"]),
    )
    return [
        {
            "group": coords[g],
            "criterion": crit,
            "position": pos,
            "obstacle": None if ob is None else {"shape": ob[0], "at": ob[1], "size": ob[2]},
            "limit": limit,
            "unit": unit,
            "crossing": kind,
            "speed": speed,
            "speeds": sp,
            "values": vals,
        }
        for g, crit, pos, ob, limit, unit, kind, speed, sp, vals in out
    ]
