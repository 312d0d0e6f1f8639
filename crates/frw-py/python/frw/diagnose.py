"""The sim-to-real gap: where it lies, which unmodelled effect causes it, how far it
shrinks — judged on a held-out run (``frw diagnose`` in Python).

>>> import frw
>>> model = frw.Scenario(contact="bilateral")
>>> answer, fit, holdout = frw.twin(model, "bump_stop", seed=3, duration=30.0)
>>> d = frw.diagnose(model, fit=fit, holdout=holdout)
>>> d.verdict["effects"]
['bump_stop']
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping
from typing import Any, Union

import numpy as np
import numpy.typing as npt

from . import _frw
from .run import Run
from .scenario import Scenario

Array = npt.NDArray[np.float64]
#: A measured run: a CSV or MCAP path, a :class:`Run`, or a mapping of channel name to
#: array (``t`` first, ``road_1``, optional ``speed``, any response channels, SI units).
MeasuredLike = Union[str, "os.PathLike[str]", Run, Mapping[str, npt.ArrayLike]]


def _run_arg(run: MeasuredLike) -> str | tuple[list[str], list[Array]]:
    if isinstance(run, (str, os.PathLike)):
        return os.fspath(run)
    channels = run.channels if isinstance(run, Run) else run
    names = list(channels)
    return names, [np.ascontiguousarray(channels[n], dtype=np.float64) for n in names]


class Diagnosis:
    """The three answers of a diagnosis, as plain data and numpy arrays.

    - ``gap_fit``, ``gap_holdout``: where the nominal model's gap lies (per channel,
      band, window, state condition, station);
    - ``candidates``, ``verdict``, ``sensors``, ``fingerprint``: which effect, how sure;
    - ``shrink``, ``params``, ``drift``, ``corrected``: how far the held-out gap shrinks,
      the fitted parameters, and the corrected model as a :class:`Scenario`;
    - ``intervals``, ``weights``: how well each fitted value is known, and how strongly
      the held-out data prefer each hypothesis (``weights["outside"]``: a mechanism
      outside every hypothesis compared);
    - ``spectra``: channel -> {"f", "measured", "nominal", "corrected"} PSD arrays.
    """

    def __init__(self, data: dict[str, Any], model: Scenario | None = None) -> None:
        self._data = data
        self._model = model
        self.verdict: dict[str, Any] = data["verdict"]
        self.candidates: list[dict[str, Any]] = data["candidates"]
        self.gap_fit: dict[str, Any] = data["gap_fit"]
        self.gap_holdout: dict[str, Any] = data["gap_holdout"]
        self.sensors: list[dict[str, Any]] = data["sensors"]
        self.fingerprint: dict[str, Any] = data["fingerprint"]
        self.shrink: dict[str, Any] = data["shrink"]
        self.params: list[dict[str, Any]] = data["params"]
        self.drift: list[dict[str, Any]] = data["drift"]
        self.split: bool = data["split"]
        #: every run scored: nominal, recalibrated and chosen cost, and whether the
        #: verdict holds on each held-out run
        self.runs: list[dict[str, Any]] = data["runs"]
        self.holds_on_every_run: bool = data["holds_on_every_run"]
        #: each run's measured inputs: {"run", "road_error"}, the road channel's error found
        #: in its spectrum ({"level", "waviness", "noise", "fs", "rms", "source"}) or None
        self.inputs: list[dict[str, Any]] = data["inputs"]
        #: the logger's anti-alias filter the model went through: {"anti_alias", "source"
        #: (described, detected or assumed), "description", "cost_ratio"}
        self.logger: dict[str, Any] | None = data["logger"]
        #: the roads estimated from the vehicle's own channels (a run without a road, or
        #: ``road="estimate"``), fit runs first: {"run", "class", "gd_n0", "bands"
        #: [{"center", "wavelength", "psd", "error_psd", "prior_psd", "resolved"}],
        #: "blind_spots", "error_rms", "noise", "unexplained", "against_measured"}
        self.roads: list[dict[str, Any]] = data["roads"]
        #: for a measurement description: how each run was aligned and cut
        self.measurement: list[dict[str, Any]] = []
        self.corrected = Scenario.from_dict(data["corrected"], "<corrected>")
        #: coverage level of every interval (0.90)
        self.level: float = data["level"]
        #: key -> {"value", "low", "high", "unit", "identified"}: every fitted value of the
        #: chosen model with its interval at :attr:`level` (recalibration as factors); an
        #: unidentified value (at a bound, or its interval half its range) is not claimed
        self.intervals: dict[str, dict[str, Any]] = {
            p["key"]: {"value": p["value"], "low": p["interval"][0], "high": p["interval"][1], "unit": p["unit"],
                       "identified": p["identified"]}
            for p in data["params"]
        }
        #: hypothesis -> weight, heaviest first: ``none`` (or ``sensor``), each single
        #: effect, the combination chosen; the share of held-out bootstrap resamples in
        #: which the selection picks it (they add up to one)
        self.weights: dict[str, float] = {w["hypothesis"]: w["weight"] for w in self.verdict["weights"]}
        #: the chosen model's ride- and shock-limited speeds, each {"criterion", "limit",
        #: "unit", "speed", "band", "level", "draws"}; a speed is {"at": m/s},
        #: "below_range" or "not_reached"
        self.limits: list[dict[str, Any]] = data["limits"]
        self.spectra: dict[str, dict[str, Array]] = {
            s["channel"]: {k: np.asarray(s[k], dtype=np.float64) for k in ("f", "measured", "nominal", "corrected")}
            for s in data["spectra"]
        }

    def gap_map(self, run: str = "holdout") -> tuple[list[str], Array, Array]:
        """(channels, band centres in Hz, residual[channel, band]) of the nominal model:
        each cell's residual power over the channel's measured variance."""
        g = self.gap_holdout if run == "holdout" else self.gap_fit
        centers = np.asarray(g["band_centers"], dtype=np.float64)
        channels = [c["channel"] for c in g["channels"]]
        cells = np.asarray([b["residual"] for b in g["bands"]], dtype=np.float64)
        return channels, centers, cells.reshape(len(channels), len(centers))

    def next_test(self, **plan: Any) -> dict[str, Any]:
        """The test that best tells the leading hypotheses apart, as ``frw diagnose
        --plan``: ``plan`` holds the conditions that may be varied (``classes``,
        ``speeds`` m/s, ``obstacles`` half-round heights m, ``channels`` that could be
        added, ``duration`` s, ``hypotheses``, ``draws``, ``seed``, ``rehearse``,
        ``rate`` Hz; the plan file's ``[plan]`` keys, checked by the library). Returns
        {"hypotheses", "needed", "ranking" (best first: class, speed, obstacle, added,
        separation, best_channel, rehearsal — None, or {"settled", "said": [{"hypothesis",
        "diagnosed", "weight", "simulations"}]}: the test's twin under each hypothesis in turn,
        the one with the most effects first, diagnosed until one is not recovered; the
        first rehearsed test that settles is moved to the top),
        "scenario" (the best test under the leading hypothesis, as a :class:`Scenario`),
        "channels", "duration", "simulations"}."""
        if self._model is None:
            raise ValueError("this Diagnosis was not made by frw.diagnose: it does not know its nominal model")
        out: dict[str, Any] = _frw.next_test(self._model._native, self._data, plan)
        out["scenario"] = Scenario.from_dict(out["scenario"], "<next test>")
        return out

    def to_dict(self) -> dict[str, Any]:
        """Everything, as ``frw diagnose --json`` prints it."""
        return self._data

    def __repr__(self) -> str:
        v = self.verdict
        effects = " + ".join(v["effects"]) or "-"
        return f"Diagnosis({v['kind']}: {effects}, confidence {v['confidence']:.2f})"


class Measurement:
    """A measurement description: a ride test's logger files, sensors, speed source and
    course profile (docs/ride-test-data.md). Either a TOML file
    (:meth:`load`, errors name its lines) or built in code from the same keys, its file
    names relative to ``base``:

    >>> m = frw.Measurement({"course": {"profile": "course.csv"}, ...}, base="data")
    """

    def __init__(self, spec: Mapping[str, Any], base: str | os.PathLike[str] = ".") -> None:
        self.spec: dict[str, Any] = dict(spec)
        self.base = os.fspath(base)
        self.path: str | None = None

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Measurement:
        """The description in TOML file ``path`` (read and checked by the library)."""
        if sys.version_info >= (3, 11):
            import tomllib
        else:  # Python 3.10: the same parser, published as tomli
            import tomli as tomllib

        with open(path, "rb") as f:
            spec = tomllib.load(f)
        m = cls(spec, os.path.dirname(os.fspath(path)) or ".")
        m.path = os.fspath(path)
        return m

    def _arg(self) -> str | tuple[dict[str, Any], str]:
        return self.path if self.path is not None else (self.spec, self.base)


def diagnose(
    model: Scenario,
    fit: MeasuredLike | None = None,
    holdout: MeasuredLike | None = None,
    *,
    measurement: Measurement | str | os.PathLike[str] | None = None,
    **options: Any,
) -> Diagnosis:
    """Diagnoses ``model`` against a measured ``fit`` run and a ``holdout`` run (or the
    fit run split in time when ``holdout`` is None). ``options`` are those of the Rust
    ``Options``: ``f_low``, ``f_high`` (Hz; by default 50, or the highest band the
    data's rate allows), ``threshold``, ``only`` (candidate names),
    ``warmup`` (s), ``bootstrap``, ``seed``, ``max_effects``, ``split``, ``dt_max``,
    ``unexplained``, ``segments``, ``road`` (``"measured"``, or ``"estimate"`` to
    estimate the road from the vehicle's channels even where the run has one; a run
    without a road is always estimated: :attr:`Diagnosis.roads`); they are checked by the library, as for the CLI. The
    verdict's ``kind`` is ``effect``, ``none``, ``sensor`` or ``unexplained``, with the
    channels left above their noise floor in ``unfit`` and the faulty sensors in
    ``sensor_faults``. The GIL is released while it runs.

    With ``measurement`` (a :class:`Measurement` or the path of its TOML file) instead
    of ``fit``/``holdout``, the runs come from a ride test's files as described there,
    exactly as ``frw diagnose --measurement``; ``Diagnosis.measurement`` then says how
    each run was aligned to the course and cut."""
    if measurement is not None:
        if fit is not None or holdout is not None:
            raise ValueError("give either fit/holdout runs or a measurement description, not both")
        m = measurement if isinstance(measurement, Measurement) else Measurement.load(measurement)
        res = _frw.diagnose_measurement(model._native, m._arg(), options)
        d = Diagnosis(res["diagnosis"], model)
        d.measurement = res["runs"]
        return d
    if fit is None:
        raise ValueError("give a fit run, or a measurement description (measurement=...)")
    out = _frw.diagnose(model._native, _run_arg(fit), None if holdout is None else _run_arg(holdout), options)
    return Diagnosis(out, model)


def twin(
    model: Scenario, hidden: str, seed: int = 1, duration: float | None = None, **options: Any
) -> tuple[dict[str, Any], dict[str, Array], dict[str, Array]]:
    """One ``frw twin`` case in memory: (answer, fit run, held-out run); the runs map
    channel names to arrays, as measured files would hold them. ``hidden`` is ``none``,
    ``hull_bending``, ``quadratic_wheel_damper``, ``sensor_delay``, ``sensor_polarity``,
    a candidate name, or two joined by ``+``. ``duration`` (s) is the twin's default
    (``frw twin --help``) when None. ``options`` are the twin's others: ``rate`` (Hz),
    ``class``, ``fit_speed`` and ``holdout_speed`` (m/s ranges), ``noise``,
    ``param_error``, ``channels``, and ``test`` = (class, speed): the same truth driven
    at a test condition, the twin of a :meth:`Diagnosis.next_test`; they are checked by
    the library, as for the CLI."""
    if duration is not None:
        options["duration"] = duration
    answer, (fn, fc), (hn, hc) = _frw.twin_case(model._native, hidden, seed, options)
    return answer, dict(zip(fn, fc, strict=True)), dict(zip(hn, hc, strict=True))
