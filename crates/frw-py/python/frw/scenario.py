"""Scenarios: the same TOML files and validation as the ``frw`` command line."""

from __future__ import annotations

import copy
import difflib
import json
import os
from pathlib import Path
from typing import Any

from . import _frw
from .errors import InputError

# Keyword shortcuts for ``Scenario(...)`` and ``Scenario.with_(...)``: leaf name -> dotted key.
_SHORTCUTS: dict[str, str] = {
    "name": "name",
    "mode": "mode",
    **{
        k: f"vehicle.{k}"
        for k in (
            "hull_mass",
            "pitch_inertia",
            "wheel_mass",
            "suspension_stiffness",
            "suspension_damping",
            "wheel_damping",
            "stations",
            "gravity",
        )
    },
    **{k: f"wheel.{k}" for k in ("law", "k", "k1", "k2", "contact")},
    "road_class": "road.class",
    **{k: f"road.{k}" for k in ("method", "seed", "dx", "cutoff", "lead_in", "profile")},
    **{k: f"run.{k}" for k in ("speed", "duration", "dt", "output_rate")},
    "seat_x": "comfort.seat_x",
}


class Scenario:
    """A validated scenario: vehicle (Table 2 defaults), wheel law and contact, mode
    (``"paper"`` or ``"physical"``), road, time stepping and seat position, in SI units.

    >>> sc = Scenario(mode="paper", law="linear", duration=5.0)
    >>> sc["run.speed"]
    10.0
    >>> sc.with_(speed=15.0)["run.speed"]
    15.0
    """

    def __init__(self, **values: Any) -> None:
        self._path = "<scenario>"
        self._data: dict[str, Any] = json.loads(_frw.validate("{}", self._path))
        if values:
            self._data = self.with_(**values)._data

    @classmethod
    def from_file(cls, path: str | os.PathLike[str]) -> Scenario:
        """Reads a scenario TOML file (``road.profile`` resolves against its directory)."""
        data, _ = _frw.load_toml(os.fspath(path))
        return cls._from(json.loads(data), os.fspath(path))

    @classmethod
    def from_toml(cls, text: str, path: str | os.PathLike[str] = "<string>") -> Scenario:
        """Parses TOML text; ``path`` names it in errors and anchors relative profile paths."""
        return cls._from(json.loads(_frw.parse_toml(text, os.fspath(path))), os.fspath(path))

    @classmethod
    def _from(cls, data: dict[str, Any], path: str) -> Scenario:
        sc = cls.__new__(cls)
        sc._data, sc._path = data, path
        return sc

    def to_dict(self) -> dict[str, Any]:
        """A deep copy of the scenario as nested dicts (TOML sections)."""
        return copy.deepcopy(self._data)

    def to_toml(self) -> str:
        """The scenario as TOML text, every key explicit."""
        return _frw.to_toml(json.dumps(self._data))

    @property
    def path(self) -> str:
        """The file the scenario came from (``<string>``/``<scenario>`` otherwise)."""
        return self._path

    def __getitem__(self, key: str) -> Any:
        node: Any = self._data
        for part in self._resolve(key).split("."):
            if not isinstance(node, dict) or part not in node:
                raise InputError(f"scenario has no key `{key}`")
            node = node[part]
        return copy.deepcopy(node)

    def with_(self, **values: Any) -> Scenario:
        """A copy with some values changed, validated like a file. Keys are shortcuts
        (``speed``, ``hull_mass``, ``law``, ``road_class``, …) or dotted keys passed as
        ``**{"road.class": "E"}``."""
        data = copy.deepcopy(self._data)
        for key, value in values.items():
            dotted = self._resolve(key)
            node = data
            *parents, leaf = dotted.split(".")
            for p in parents:
                node = node.setdefault(p, {})
            if isinstance(value, Path):
                value = os.fspath(value)
            node[leaf] = list(value) if isinstance(value, tuple) else value
            if dotted == "wheel.law":
                # Coefficients belong to one law; switching laws drops the other's.
                for k in ("k", "k1", "k2"):
                    if k not in values:
                        node.pop(k, None)
        return Scenario._from(json.loads(_frw.validate(json.dumps(data), self._path)), self._path)

    @staticmethod
    def _resolve(key: str) -> str:
        if "." in key:
            return key
        if key in _SHORTCUTS:
            return _SHORTCUTS[key]
        near = difflib.get_close_matches(key, list(_SHORTCUTS), n=1)
        hint = f" (did you mean `{near[0]}`?)" if near else ""
        raise InputError(f"unknown scenario key `{key}`{hint}; valid shortcuts: {', '.join(sorted(_SHORTCUTS))}")

    def __repr__(self) -> str:
        d = self._data
        return (
            f"Scenario(mode={d['mode']!r}, law={d['wheel']['law']!r}, class={d['road']['class']!r}, "
            f"speed={d['run']['speed']}, duration={d['run']['duration']})"
        )

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Scenario) and self._data == other._data

    __hash__ = None  # type: ignore[assignment]
