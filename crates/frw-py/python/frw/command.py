"""The eleven commands of ``frw`` from Python, run by the same library functions as the
command line: ``frw.command(name, **request)`` returns the report ``frw <name> --json``
prints for the same request.

>>> import frw
>>> r = frw.command("road", road_class="C", length=400.0)
>>> r["class"], r["within_1_5_db"] in (True, False)
('C', True)

The request keys are the command's options with ``-`` as ``_`` (``frw <name> --help``),
and every default is the command line's: ``run`` takes ``scenario``, ``log``,
``no_log``, ``encoding``, ``csv``; ``compare`` ``a``, ``b``; ``check`` ``scenario``;
``modes`` ``scenario``, ``wheel_stiffness``; ``road`` ``road_class`` (``class``),
``length``, ``method``, ``seed``, ``dx``, ``output``; ``fit-wheel`` ``data``;
``spectra`` ``log``, ``channel``, ``nperseg``, ``output``; ``sweep`` ``sweep``,
``output``, ``threads``, ``rows`` (every row in the report, as ``--json`` gives);
``twin`` ``model``, ``out``, ``effects``, ``per_effect``, ``seed``, ``logger``,
``options`` (a dict: ``duration``, ``rate``, ``class``, ``noise``, ``channels``, …);
``diagnose`` ``model``, ``fit``, ``holdout`` or ``measurement``, ``options`` (a dict:
``f_low``, ``f_high``, ``threshold``, ``only``), ``corrected``, ``log``, ``encoding``;
``design`` ``design``, ``out``, ``grid`` (or :func:`design`).
Progress bars and the HTML reports are the command line's alone.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import Executor
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _frw

__all__ = ["command", "design", "design_evaluate"]


def _plain(v: Any) -> Any:
    if isinstance(v, os.PathLike):
        return os.fspath(v)
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return v


def command(name: str, **request: Any) -> dict[str, Any]:
    """Runs command ``name`` (``run``, ``check``, ``compare``, ``modes``, ``road``,
    ``fit-wheel``, ``spectra``, ``sweep``, ``twin``, ``diagnose``, ``design``) on ``request`` and
    returns its ``--json`` report as Python objects."""
    if "road_class" in request:
        request["class"] = request.pop("road_class")
    out: dict[str, Any] = _frw.command(name, _plain(request))
    return out


def design(
    design: str | os.PathLike[str], out: str | os.PathLike[str] | None = None, grid: bool = False
) -> dict[str, Any]:
    """The Pareto front of design file ``design`` (``frw design``): the same report as
    ``frw design FILE --json``, ``front`` sorted by the first objective, ``marks`` (the
    bundled design and the paper's two wheels), ``best``, ``laws`` (the quadratic law
    against the best linear wheel, physical and paper mode) and, with ``grid``, the grid
    search of the same budget. ``out`` writes ``front.csv`` and each front design's
    scenario there (the SVG plot is the command line's)."""
    request: dict[str, Any] = {"design": design, "grid": grid}
    if out is not None:
        request["out"] = out
    return command("design", **request)


def _design_chunk(design: str, designs: list[list[float]]) -> list[dict[str, Any]]:
    """Evaluates a few designs (module level, so executors can pickle it by reference)."""
    return _frw.design_evaluate(design, designs)


def design_evaluate(
    design: str | os.PathLike[str],
    designs: npt.ArrayLike | Sequence[Sequence[float]],
    executor: Executor | None = None,
    chunk: int = 16,
) -> list[dict[str, Any]]:
    """Evaluates ``designs`` (one row per design, the design file's ``[variables]`` in
    the order k1, k2, suspension_stiffness, suspension_damping, those given) over the
    file's mission on its common random roads: one dict per design, as the rows of
    :func:`design` (``values``, ``objectives``, ``figures``, ``feasible``).

    This is the evaluation ``frw design`` runs a generation through, for an optimiser of
    your own (pymoo's NSGA-II, optuna): ``chunk`` designs at a time go to ``executor``
    (any ``concurrent.futures.Executor``, e.g. a Dask cluster's
    ``client.get_executor()``), where they run in lockstep. Rows do not depend on the
    executor or the chunking: the roads come from the file's seed."""
    x = np.asarray(designs, dtype=np.float64)
    if x.ndim != 2:
        raise ValueError(f"designs must be a 2-D array (designs x variables), got shape {x.shape}")
    path = os.fspath(design)
    rows = [list(map(float, r)) for r in x]
    parts = [rows[i : i + max(1, chunk)] for i in range(0, len(rows), max(1, chunk))]
    if executor is None:
        return [r for p in parts for r in _design_chunk(path, p)]
    futures = [executor.submit(_design_chunk, path, p) for p in parts]
    return [r for f in futures for r in f.result()]
