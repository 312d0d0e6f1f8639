"""Scenarios: the same TOML files and validation as the ``frw`` command line."""

from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Any

from . import _frw
from .errors import InputError

#: Keyword shortcuts for ``Scenario(...)``, ``Scenario.with_(...)`` and sweep axes:
#: leaf name -> dotted key (the library's table, shared with ``frw sweep``).
SHORTCUTS: dict[str, str] = dict(_frw.SHORTCUTS)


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
        self._native = _frw.default_scenario()
        self._cache: dict[str, Any] | None = None
        if values:
            self._native = self.with_(**values)._native

    @classmethod
    def from_file(cls, path: str | os.PathLike[str]) -> Scenario:
        """Reads a scenario TOML file (``road.profile`` resolves against its directory)."""
        return cls._wrap(_frw.ScenarioFile.load(os.fspath(path)))

    @classmethod
    def from_toml(cls, text: str, path: str | os.PathLike[str] = "<string>") -> Scenario:
        """Parses TOML text; ``path`` names it in errors and anchors relative profile paths."""
        return cls._wrap(_frw.ScenarioFile.parse(text, os.fspath(path)))

    @classmethod
    def from_dict(cls, data: dict[str, Any], path: str | os.PathLike[str] = "<scenario>") -> Scenario:
        """Validates a scenario given as nested dicts (TOML sections), as :meth:`to_dict` gives."""
        return cls._wrap(_frw.ScenarioFile.from_dict(data, os.fspath(path)))

    @classmethod
    def _wrap(cls, native: _frw.ScenarioFile) -> Scenario:
        sc = cls.__new__(cls)
        sc._native, sc._cache = native, None
        return sc

    @property
    def _data(self) -> dict[str, Any]:
        if self._cache is None:
            self._cache = self._native.to_dict()
        return self._cache

    def to_dict(self) -> dict[str, Any]:
        """A deep copy of the scenario as nested dicts (TOML sections)."""
        return copy.deepcopy(self._data)

    def to_toml(self) -> str:
        """The scenario as TOML text, every key explicit."""
        return self._native.to_toml()

    @property
    def path(self) -> str:
        """The file the scenario came from (``<string>``/``<scenario>`` otherwise)."""
        return self._native.path

    def __getitem__(self, key: str) -> Any:
        node: Any = self._data
        for part in self._native.resolve(key).split("."):
            if not isinstance(node, dict) or part not in node:
                raise InputError(f"scenario has no key `{key}`")
            node = node[part]
        return copy.deepcopy(node)

    def with_(self, **values: Any) -> Scenario:
        """A copy with some values changed, validated like a file. Keys are shortcuts
        (``speed``, ``hull_mass``, ``law``, ``road_class``, …; :data:`SHORTCUTS`) or
        dotted keys passed as ``**{"road.class": "E"}``. Setting ``law`` drops the other
        law's coefficients unless they are given too."""
        return Scenario._wrap(self._native.with_values({k: os.fspath(v) if isinstance(v, Path) else v for k, v in values.items()}))

    def __repr__(self) -> str:
        d = self._data
        return (
            f"Scenario(mode={d['mode']!r}, law={d['wheel']['law']!r}, class={d['road']['class']!r}, "
            f"speed={d['run']['speed']}, duration={d['run']['duration']})"
        )

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Scenario) and self._data == other._data

    __hash__ = None  # type: ignore[assignment]
