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
