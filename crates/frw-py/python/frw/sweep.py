"""Design sweeps: the cartesian product of scenario axes, run locally in threads or on any
``concurrent.futures.Executor`` (for example a Dask ``distributed`` cluster's
``client.get_executor()``)."""

from __future__ import annotations

import itertools
import os
from collections import deque
from collections.abc import Iterator, Mapping, Sequence
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from typing import Any

from . import _frw
from .scenario import Scenario


def _chunk(points: list[tuple[int, dict[str, Any], _frw.ScenarioFile]]) -> list[dict[str, Any]]:
    """Runs a few consecutive points into their rows (module level, so executors can
    pickle it by reference); those on one road run together in the library's ensemble."""
    return _frw.sweep_rows(points)


def sweep_iter(base: Scenario, axes: Mapping[str, Any], executor: Executor | None = None) -> Iterator[dict[str, Any]]:
    """The rows of :func:`sweep`, yielded one by one in grid order as they are done, with
    a bounded number of runs in flight: memory stays flat in the number of points.

    Points go to the workers a few at a time (``frw._frw.CHUNK`` consecutive points);
    those that drive the same road at the same speed with different vehicles run in
    lockstep in one ensemble, with the same numbers as alone.
    """
    grid = _frw.Grid(base._native, dict(axes))
    n = len(grid)
    chunks = [range(i, min(i + _frw.CHUNK, n)) for i in range(0, n, _frw.CHUNK)]
    own = executor is None
    pool: Executor = ThreadPoolExecutor(max_workers=os.cpu_count() or 1) if own else executor  # type: ignore[assignment]
    try:
        in_flight: deque[tuple[range, Future[list[dict[str, Any]]]]] = deque()
        todo = iter(chunks)
        depth = 2 * (os.cpu_count() or 1)
        for c in itertools.islice(todo, depth):
            in_flight.append((c, pool.submit(_chunk, grid.points(list(c)))))
        while in_flight:
            c, fut = in_flight.popleft()
            results = fut.result()
            nxt = next(todo, None)
            if nxt is not None:
                in_flight.append((nxt, pool.submit(_chunk, grid.points(list(nxt)))))
            yield from results
    finally:
        if own:
            pool.shutdown(cancel_futures=True)


def sweep(base: Scenario, axes: Mapping[str, Any], executor: Executor | None = None) -> list[dict[str, Any]]:
    """Runs ``base`` at every combination of ``axes`` (name -> values; names as for
    :meth:`Scenario.with_` and ``frw sweep``, the last axis varying fastest) and returns
    one row per run, ``{"index", "coordinates", "metrics": {channel: {"max", "rms"}},
    "comfort": {"cg", "seat"}, "shock"}``, the same as the rows of ``frw sweep --json``.

    The grid is the library's (the one ``frw sweep`` expands), and every point is
    validated before any run starts. Without ``executor`` the runs go to one thread per
    core (the GIL is released while each runs). Results do not depend on the executor:
    each run is seeded by its own scenario. :func:`sweep_iter` yields the same rows one
    by one.
    """
    return list(sweep_iter(base, axes, executor))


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
    shock), exactly as ``frw sweep --json`` prints its ``limits``: ``group``
    (coordinates), ``criterion``, ``position``, ``obstacle`` (shock only), ``limit``,
    ``unit``, ``speed`` (``{"at": m/s}``, ``"below_range"`` or ``"not_reached"``),
    ``speeds`` and ``values``.
    """
    return _frw.sweep_limits(
        [dict(r) for r in rows],
        None if ride_limit is None else dict(ride_limit),
        None if shock_limit is None else dict(shock_limit),
    )
