"""The diagnosis from Python: blind on an in-memory twin, its spectra against scipy, a
simulated run as its own measurement, and bad data refused."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

import frw

MODEL = frw.Scenario(contact="bilateral")


@pytest.fixture(scope="module")
def stop_case() -> tuple[dict[str, object], dict[str, np.ndarray], frw.Diagnosis]:
    answer, fit, holdout = frw.twin(MODEL, "bump_stop", seed=21, duration=30.0)
    return answer, holdout, frw.diagnose(MODEL, fit=fit, holdout=holdout)


def test_a_hidden_stop_is_found_blind(stop_case: tuple[dict[str, object], dict[str, np.ndarray], frw.Diagnosis]) -> None:
    answer, _, d = stop_case
    assert answer["effect"] == "bump_stop"
    assert d.verdict["kind"] == "effect" and d.verdict["effects"] == ["bump_stop"], d.verdict
    assert d.corrected.to_dict()["effects"]["bump_stop"]["stiffness"] > 0
    assert d.shrink["chosen_cost"] < 0.05 * d.shrink["nominal_cost"]
    channels, centers, cells = d.gap_map()
    assert cells.shape == (len(channels), len(centers)) and np.all(cells >= 0)
    assert centers[0] == pytest.approx(0.5, rel=0.01) and centers[-1] == pytest.approx(50.0, rel=0.01)


def test_measured_psd_equals_scipy_welch_in_band(stop_case: tuple[dict[str, object], dict[str, np.ndarray], frw.Diagnosis]) -> None:
    _, holdout, d = stop_case
    t = holdout["t"]
    start, end = d.to_dict()["windows"][1]
    w = (t >= start - 1e-9) & (t < end - 1e-9)
    fs = 1.0 / (t[1] - t[0])
    for ch in ("body_acc", "defl_3", "wheel_acc_1"):
        f, p = scipy.signal.welch(holdout[ch][w], fs=fs, nperseg=int(round(10 * fs)))
        s = d.spectra[ch]
        band = (s["f"] >= 1.0) & (s["f"] <= 40.0)
        ref = np.interp(s["f"][band], f, p)
        # frw limits the record to 0.45-56 Hz before Welch; inside the band only the
        # removed content's leakage through the Hann window differs (< 5e-4 measured)
        np.testing.assert_allclose(s["measured"][band], ref, rtol=2e-3)


def test_a_run_is_its_own_perfect_measurement() -> None:
    # simulated at 1 kHz, then anti-alias filtered and decimated to 200 Hz by scipy, as a
    # data-acquisition system would (point samples of the road would alias its texture)
    sc = MODEL.with_(duration=60.0, output_rate=1000.0)
    run = frw.simulate(sc)
    keep = ["road_1", "body_acc", "pitch_rate", "defl_1", "defl_5", "wheel_acc_2"]
    measured = {"t": run.t[::5]}
    for k in keep:
        measured[k] = scipy.signal.decimate(run[k], 5, ftype="fir", zero_phase=True)
    d = frw.diagnose(sc, fit=measured, only=["friction"])
    assert d.split
    nrmse = {c["channel"]: c["nrmse"] for c in d.gap_holdout["channels"]}
    # the model matches its own run to under a per cent on the hull and suspensions and
    # to a few on the wheels (RK4 at 2.5 ms against 0.5 ms, the road rebuilt from 200 Hz
    # samples, the decimation filter's passband ripple)
    for ch in ("body_acc", "pitch_rate", "defl_1", "defl_5"):
        assert nrmse[ch] < 0.01, nrmse
    assert nrmse["wheel_acc_2"] < 0.03, nrmse
    assert d.verdict["kind"] == "none", d.verdict


def test_bad_runs_are_refused_with_the_nearest_name() -> None:
    t = np.arange(0, 30, 0.005)
    with pytest.raises(frw.InputError, match="did you mean `body_acc`"):
        frw.diagnose(MODEL, fit={"t": t, "road_1": 0 * t, "body_accel": np.sin(t)})
    with pytest.raises(frw.InputError, match="not finite"):
        frw.diagnose(MODEL, fit={"t": t, "road_1": 0 * t, "body_acc": np.where(t > 3, np.nan, 1.0)})
    with pytest.raises(frw.InputError, match="diagnose options"):
        frw.diagnose(MODEL, fit={"t": t, "road_1": 0 * t, "body_acc": np.sin(t)}, thresold=0.2)


def test_a_flipped_sensor_is_its_own_verdict(stop_case: tuple[dict[str, object], dict[str, np.ndarray], frw.Diagnosis]) -> None:
    # a case with no hidden effect whose pitch gyro is mounted the wrong way round, on
    # both runs: the sensor is named, no physics is claimed
    _, fit, holdout = frw.twin(MODEL, "none", seed=22, duration=30.0)
    for run in (fit, holdout):
        run["pitch_rate"] = -run["pitch_rate"]
    d = frw.diagnose(MODEL, fit=fit, holdout=holdout)
    assert d.verdict["kind"] == "sensor", d.verdict
    assert [f["channel"] for f in d.verdict["sensor_faults"]] == ["pitch_rate"]
    assert d.verdict["sensor_faults"][0]["faults"] == ["polarity"]
    assert d.verdict["effects"] == [] and d.verdict["unfit"] == []


def test_options_are_checked_in_the_library_for_every_front_end() -> None:
    t = np.arange(0, 30, 0.005)
    run = {"t": t, "road_1": 0 * t, "body_acc": np.sin(t)}
    with pytest.raises(frw.InputError, match="`threshold` = 2"):
        frw.diagnose(MODEL, fit=run, threshold=2.0)
    with pytest.raises(frw.InputError, match="`f_high` = 0.2"):
        frw.diagnose(MODEL, fit=run, f_high=0.2)


def test_how_sure_intervals_weights_and_the_limited_speed(stop_case: tuple[dict[str, object], dict[str, np.ndarray], frw.Diagnosis]) -> None:
    answer, _, d = stop_case
    assert d.level == 0.9
    # every fitted value inside its own interval; the hidden stop's values covered
    for key, iv in d.intervals.items():
        assert iv["low"] <= iv["value"] <= iv["high"], (key, iv)
    magnitude = dict(answer["magnitude"])  # type: ignore[call-overload]
    stiffness = d.intervals["effects.bump_stop.stiffness"]
    assert stiffness["identified"]
    assert stiffness["low"] < 1.5 * magnitude["stiffness"] and stiffness["high"] > 0.67 * magnitude["stiffness"]
    # the weights add up to one and the stop carries them
    assert sum(d.weights.values()) == pytest.approx(1.0)
    assert max(d.weights, key=d.weights.__getitem__) == "bump_stop"
    # the ride-limited speed, with its band around it
    (band,) = [b for b in d.limits if b["criterion"] == "absorbed_power"]
    assert band["limit"] == 6.0 and band["draws"] == 8


def test_the_next_test_is_ranked_and_its_twin_drives_the_same_truth(stop_case: tuple[dict[str, object], dict[str, np.ndarray], frw.Diagnosis]) -> None:
    answer, _, d = stop_case
    nt = d.next_test(classes=["B", "E"], speeds=[5.0, 15.0], duration=24.0, rehearse=1)
    assert len(nt["ranking"]) == 4 and nt["hypotheses"][0] == "bump_stop"
    # one rehearsal: the best-separated test, twinned under each hypothesis in turn (the
    # one with the most effects first) and diagnosed, until one twin is not recovered
    (rehearsed,) = [r for r in nt["ranking"] if r["rehearsal"] is not None]
    settled, said = rehearsed["rehearsal"]["settled"], rehearsed["rehearsal"]["said"]

    def effects(h: str) -> list[str]:
        return sorted(e for e in h.split("+") if e not in ("none", "sensor"))

    order = sorted(nt["hypotheses"], key=lambda h: -len(effects(h)))
    assert [s["hypothesis"] for s in said] == order[: len(said)]
    recovered = [s["weight"] >= 0.9 and effects(s["diagnosed"]) == effects(s["hypothesis"]) for s in said]
    if settled:
        assert len(said) == len(order) and all(recovered)
    else:
        assert all(recovered[:-1]) and not recovered[-1]
    # with one rehearsal it is the best separated, first whether it settled or not
    assert rehearsed is nt["ranking"][0]
    seps = [r["separation"] for r in nt["ranking"]]
    assert seps == sorted(seps, reverse=True) and seps[-1] >= 0.0
    assert isinstance(nt["scenario"], frw.Scenario) and nt["scenario"]["run.duration"] == 24.0
    best = nt["ranking"][0]
    # the same options but the test (a bump stop's travel is drawn against the fit run's
    # deflection over the run's duration, so the duration stays too)
    again, fit, _ = frw.twin(MODEL, "bump_stop", seed=21, duration=30.0, test=(best["class"], best["speed"]))
    assert again["base_factors"] == answer["base_factors"] and again["magnitude"] == answer["magnitude"]
    assert again["runs"][0][1] == best["speed"]
    with pytest.raises(frw.InputError, match="plan `speeds`"):
        d.next_test(speeds=[-1.0])


def test_a_road_left_out_is_estimated_and_its_band_psd_is_scipy_s() -> None:
    """A twin's runs without their road channel: the diagnosis estimates the road from
    the vehicle's channels, and each band it calls resolved in 0.5-20 Hz holds the true
    road's PSD (scipy.signal.welch of the channel left out) within 1.5 dB."""
    _, fit, holdout = frw.twin(MODEL, "none", seed=23, duration=25.0, **{"class": "D"})
    road = fit.pop("road_1")
    holdout.pop("road_1")
    d = frw.diagnose(MODEL, fit=fit, holdout=holdout)
    assert [r["against_measured"] for r in d.roads] == [None, None]
    fs = 1.0 / float(fit["t"][1] - fit["t"][0])
    f, p = scipy.signal.welch(road, fs=fs, nperseg=int(8 * fs))
    checked = 0
    for b in d.roads[0]["bands"]:
        if not (0.5 <= b["center"] <= 20.0):
            continue
        assert b["resolved"], b
        sel = (f >= b["center"] * 10**-0.05) & (f < b["center"] * 10**0.05)
        db = 10.0 * np.log10(b["psd"] / p[sel].mean())
        assert abs(db) <= 1.5, (b["center"], db)
        checked += 1
    assert checked >= 15
