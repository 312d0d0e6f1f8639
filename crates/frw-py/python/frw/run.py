"""Runs: every channel of the dictionary as numpy arrays, from a simulation or a log."""

from __future__ import annotations

import copy
import os
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from . import _frw
from .scenario import Scenario

if TYPE_CHECKING:
    import pandas

Array = npt.NDArray[np.float64]


class Run:
    """One run: ``run.t``, ``run["body_acc"]``, ``run.channels`` (name -> float64 array,
    SI units, names from the channel dictionary), static loads and metrics."""

    def __init__(self, channels: dict[str, Array], info: dict[str, Any], scenario: Scenario | None) -> None:
        self._channels = channels
        self._info = info
        self.scenario = scenario
        self._metrics: dict[str, Any] | None = None

    @property
    def t(self) -> Array:
        """Time (s)."""
        return self._channels["t"]

    @property
    def channels(self) -> dict[str, Array]:
        """All channels by name (the arrays themselves, not copies)."""
        return dict(self._channels)

    def __getitem__(self, name: str) -> Array:
        try:
            return self._channels[name]
        except KeyError:
            import difflib

            from .errors import InputError

            near = difflib.get_close_matches(name, list(self._channels), n=1)
            hint = f" (did you mean `{near[0]}`?)" if near else ""
            raise InputError(f"no channel `{name}`{hint}") from None

    def __contains__(self, name: object) -> bool:
        return name in self._channels

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def fs(self) -> float:
        """Sample rate (Hz)."""
        t = self.t
        return float((len(t) - 1) / (t[-1] - t[0])) if len(t) > 1 else 0.0

    @property
    def static_load(self) -> Array:
        """Static wheel loads W_i (N), zero in paper mode."""
        return np.asarray(self._info.get("static_load", [0.0] * 5), dtype=np.float64)

    @property
    def delta0(self) -> Array:
        """Static wheel compressions δ_i0 (m), zero in paper mode."""
        return np.asarray(self._info.get("delta0", [0.0] * 5), dtype=np.float64)

    @property
    def info(self) -> dict[str, Any]:
        """Run information (mode, output rate, stability bound, log metadata…)."""
        return dict(self._info)

    def metrics(self) -> dict[str, Any]:
        """Tables 5–7 and ISO 2631-1 figures, as ``frw run --json`` prints them:
        ``{"channels": {name: {"max", "rms"}}, "comfort": {"cg", "seat", "seat_x"}}``."""
        if self._metrics is None:
            sc = self.scenario
            seat = float(sc["comfort.seat_x"]) if sc is not None else None
            power = str(sc["comfort.absorbed_power_filter"]) if sc is not None else "exact"
            names = [n for n in self._channels if n != "t"]
            self._metrics = _frw.channel_figures(names, [self._channels[n] for n in names], self.fs, seat, power)
        return copy.deepcopy(self._metrics)

    def to_pandas(self) -> pandas.DataFrame:
        """The channels as a DataFrame indexed by ``t`` (needs pandas)."""
        import pandas as pd

        return pd.DataFrame({n: c for n, c in self._channels.items() if n != "t"}, index=pd.Index(self.t, name="t"))

    def __repr__(self) -> str:
        return f"Run({len(self)} samples at {self.fs:g} Hz, {len(self._channels)} channels)"


def simulate(scenario: Scenario) -> Run:
    """Simulates ``scenario`` (the GIL is released while it runs)."""
    names, cols, info = _frw.simulate(scenario._native)
    return Run(dict(zip(names, cols, strict=True)), info, scenario)


def read_log(path: str | os.PathLike[str]) -> Run:
    """Reads an frw log: the MCAP files ``frw run`` writes (CRCs checked) or a CSV whose
    header holds dictionary channel names, ``t`` first."""
    names, cols, md, loads = _frw.read_log(os.fspath(path))
    scenario = Scenario.from_toml(md["scenario"]["toml"]) if "scenario" in md else None
    info: dict[str, Any] = {"metadata": md}
    if loads is not None:
        info["static_load"], info["delta0"] = loads
    return Run(dict(zip(names, cols, strict=True)), info, scenario)
