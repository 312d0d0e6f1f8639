//! The verdict, decided channel by channel so that a gap on one channel is never diluted
//! by how many others were measured.
//!
//! - A channel **fits** when the final model's held-out NMSE is at most
//!   [`FLOOR_FACTOR`] × its noise floor + [`FLOOR_MARGIN`], and its road-coherent residual
//!   is at most the unexplained level (2 % of its variance by default). The floor is the
//!   measured channel's part incoherent with a model's prediction ([`super::gap`]), the
//!   least over the models compared (nominal, recalibrated, chosen): a property of the
//!   measurement, one value per channel, not of the model judged.
//! - A **sensor fault** is a channel whose fitted sensor is not a normal one: a flipped
//!   polarity, or a delay more than [`FINE_DELAY`] from the median of the channels' delays
//!   (one logger's channels share a clock); and whose held-out NMSE with a normal
//!   sensor (the median delay, positive polarity) is clearly worse than with the fitted
//!   one. Faults are corrected in every fit, so no physical effect is fitted to them.
//! - A model's **excess** is the cost-weighted sum over channels of what its NMSE exceeds
//!   the fit level (`FLOOR_FACTOR·floor + FLOOR_MARGIN`) by.
//! - The verdict is *effect* when a candidate is claimed and either every channel fits,
//!   or the chosen model removes at least [`EXPLAINED`] of the recalibrated model's
//!   excess, or it closes at least [`MOSTLY`] of the recalibrated model's held-out gap (a
//!   mechanism the library has, in another form; low confidence, the unfit channels
//!   named). It is *unexplained* when a channel does not fit and no claimed effect does
//!   that much (a claimed effect is then named as the nearest library form only);
//!   otherwise *sensor* when faults were found; otherwise *none*: recalibration leaves
//!   every channel at its noise floor.

use serde::Serialize;

use crate::diagnose::compare::{Case, Comparison, FINE_DELAY, Held, Sensor, compare, median};
use crate::diagnose::gap::{ChannelGap, Gap};
use crate::diagnose::quality::{Action, Finding};
use crate::diagnose::residual::{FloorSource, ResidualCheck};
use frw_core::spectra::nominal_center;

/// The kind of answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum VerdictKind {
    /// One or more library effects close the gap.
    Effect,
    /// Recalibration leaves every channel at its noise floor: the model's structure fits.
    None,
    /// Sensor faults (delay, polarity) explain the gap; with them corrected every channel
    /// is at its noise floor.
    Sensor,
    /// A gap remains on some channel that no candidate closes: a mechanism outside the
    /// library (or a sensor fault of a kind not modelled).
    Unexplained,
}

impl VerdictKind {
    /// Its name in reports: `effect`, `none`, `sensor` or `unexplained`.
    pub fn name(self) -> &'static str {
        match self {
            VerdictKind::Effect => "effect",
            VerdictKind::None => "none",
            VerdictKind::Sensor => "sensor",
            VerdictKind::Unexplained => "unexplained",
        }
    }
}

impl std::fmt::Display for VerdictKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A channel the final model does not fit on the held-out run, and what its gap looks
/// like.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Unfit {
    /// Channel.
    pub channel: String,
    /// Held-out NMSE of the final model.
    pub nmse: f64,
    /// The channel's noise floor (NMSE units), from [`Unfit::floor_source`].
    pub floor: f64,
    /// Where the floor comes from.
    pub floor_source: FloorSource,
    /// What the residual tests found (empty when they passed).
    pub residual_tests: String,
    /// The nearest library form of what they found, if any.
    pub nearest: Option<String>,
    /// Road-coherent part of the residual (fraction of the measured variance).
    pub coherent_nmse: f64,
    /// Whether the residual is coherent with the road (above the unexplained level).
    pub road_coherent: bool,
    /// Centre (Hz) of the 1/3-octave band carrying most of its residual.
    pub band: f64,
    /// That band's share of the channel's residual.
    pub band_share: f64,
    /// Measured minus model level in that band (dB).
    pub band_diff_db: f64,
    /// The state condition under which its gap concentrates most, if any does (lift >
    /// 1.5), with the lift.
    pub condition: Option<(String, f64)>,
    /// What it looks like, in words.
    pub description: String,
}

/// A sensor fault: a channel whose own sensor, not the physics, makes the gap.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorFault {
    /// Channel.
    pub channel: String,
    /// What is wrong: `delay`, `polarity`, `gain_drift`, or several.
    pub faults: Vec<String>,
    /// Fitted delay (s).
    pub delay: f64,
    /// Fitted gain (negative: flipped).
    pub gain: f64,
    /// The gain's change along the held-out window, a share of its mean ([`gain_drift`]:
    /// the gain is g·(1 + β·τ), τ the time from the window's middle over its length);
    /// 0 when it does not drift.
    pub gain_drift: f64,
    /// Held-out NMSE with a normal sensor (the other channels' delay, positive polarity,
    /// a steady gain).
    pub nmse_uncorrected: f64,
    /// Held-out NMSE with the fitted sensor.
    pub nmse_corrected: f64,
    /// The correction, in words.
    pub correction: String,
}

/// A channel fits when its NMSE is within this multiple of its noise floor … (a model
/// that is right leaves about the floor itself: 1.0-1.05 of it measured on null cases
/// at 100-1000 Hz; a larger factor would credit a floor swollen by a response the model
/// gets wrong non-linearly)
pub const FLOOR_FACTOR: f64 = 1.25;
/// … plus this much of its variance (model error no one would call a gap: NRMSE 7 %).
pub const FLOOR_MARGIN: f64 = 0.005;
/// Share of the recalibrated model's excess over the floor a claimed effect must remove
/// to be called the cause.
pub const EXPLAINED: f64 = 0.9;
/// Share of the recalibrated model's held-out gap a claimed effect closing it counts as
/// the cause even when channels stay above their floor.
pub const MOSTLY: f64 = 0.5;
/// A state condition counts as where a gap concentrates above this lift.
pub const CONDITION_LIFT: f64 = 1.5;

/// With a floor from the measurement description (the sensor noise itself), the model
/// error a channel that fits may leave beyond it (NRMSE 3 %).
pub const DESCRIBED_MARGIN: f64 = 0.001;

/// Whether channel `ch` fits at unexplained level `unexplained`, judged against the floor
/// of its residual tests `check`: its NMSE within the floor's multiple and margin, its
/// road-coherent residual below the level, and every residual test passed.
pub fn fits(ch: &ChannelGap, check: &ResidualCheck, unexplained: f64) -> bool {
    ch.nrmse.powi(2) <= fit_level(check) && ch.coherent_nmse <= unexplained && check.passed
}

/// The NMSE up to which a channel with residual tests `check` fits: its floor's
/// multiple and the margin of the floor's source.
fn fit_level(check: &ResidualCheck) -> f64 {
    let margin = match check.floor_source {
        FloorSource::Description => DESCRIBED_MARGIN,
        FloorSource::Residual => FLOOR_MARGIN,
    };
    FLOOR_FACTOR * check.floor + margin
}

/// The share of the remaining residual on `gap` (channels weighted by `weights`, as in
/// the cost) that lies beyond what each channel's floor allows ([`fit_level`]: its
/// noise and its inputs' errors): what no hypothesis compared explains, the weight of
/// "a mechanism outside them" (0 when every channel fits, towards 1 when the floor
/// is a small part of what is left).
pub(crate) fn beyond_floor(nmse: &[f64], checks: &[ResidualCheck], weights: &[f64]) -> f64 {
    residual_share(nmse, checks, weights, |nmse, check| {
        (nmse - fit_level(check)).max(0.0)
    })
}

/// Each channel's held-out NMSE on `gap`.
pub(crate) fn nmse_of(gap: &Gap) -> Vec<f64> {
    gap.channels.iter().map(|c| c.nrmse.powi(2)).collect()
}

/// The share of the remaining residual, each channel's NMSE `nmse` (weighted by
/// `weights`, as in the cost), that `part` takes of it, given its residual tests.
pub(crate) fn residual_share(
    nmse: &[f64],
    checks: &[ResidualCheck],
    weights: &[f64],
    part: impl Fn(f64, &ResidualCheck) -> f64,
) -> f64 {
    let (mut taken, mut total) = (0.0, 0.0);
    for ((&e, check), w) in nmse.iter().zip(checks).zip(weights) {
        taken += w * part(e, check);
        total += w * e;
    }
    if total > 0.0 { taken / total } else { 0.0 }
}

/// Gives every gap in `gaps` (one run, one channel list) the least floor of each channel
/// among them.
pub(crate) fn share_floor(gaps: &mut [&mut Gap]) {
    let n = gaps[0].channels.len();
    for c in 0..n {
        let least = gaps
            .iter()
            .map(|g| g.channels[c].floor)
            .fold(f64::INFINITY, f64::min);
        for g in gaps.iter_mut() {
            g.channels[c].floor = least;
        }
    }
}

/// A model's excess over the fit level on `gap`, channels weighted as in the cost.
pub(crate) fn excess(gap: &Gap, weights: &[f64]) -> f64 {
    gap.channels
        .iter()
        .zip(weights)
        .map(|(ch, w)| w * (ch.nrmse.powi(2) - FLOOR_FACTOR * ch.floor - FLOOR_MARGIN).max(0.0))
        .sum()
}

/// The channels of `gap` that do not fit, with what their gap looks like, largest
/// excess over the floor first.
pub fn unfit(gap: &Gap, checks: &[ResidualCheck], unexplained: f64) -> Vec<Unfit> {
    let mut out: Vec<Unfit> = gap
        .channels
        .iter()
        .zip(checks)
        .filter(|(ch, check)| !fits(ch, check, unexplained))
        .map(|(ch, check)| {
            let cells: Vec<_> = gap
                .bands
                .iter()
                .filter(|b| b.channel == ch.channel)
                .collect();
            let total: f64 = cells.iter().map(|b| b.residual).sum();
            let top = cells
                .iter()
                .max_by(|a, b| a.residual.total_cmp(&b.residual))
                .expect("every channel has bands");
            let mut diffs: Vec<f64> = cells
                .iter()
                .map(|b| b.diff_db)
                .filter(|d| d.is_finite())
                .collect();
            diffs.sort_by(f64::total_cmp);
            let median = diffs.get(diffs.len() / 2).copied().unwrap_or(0.0);
            let f = nominal_center(top.center);
            let above = diffs.iter().filter(|&&d| d > 1.0).count();
            let below = diffs.iter().filter(|&&d| d < -1.0).count();
            let mut description = if top.diff_db > 2.0 && top.diff_db - median > 3.0 {
                format!(
                    "a resonance near {f} Hz that the model lacks (measured {:+.1} dB above it)",
                    top.diff_db
                )
            } else if top.diff_db < -2.0 && top.diff_db - median < -3.0 {
                format!(
                    "a response near {f} Hz that the model has and the measurement lacks ({:+.1} dB)",
                    top.diff_db
                )
            } else if 2 * above >= diffs.len() {
                format!(
                    "broadband excess: the measurement is over 1 dB above the model in {above} of {} bands",
                    diffs.len()
                )
            } else if 2 * below >= diffs.len() {
                format!(
                    "broadband deficit: the measurement is over 1 dB below the model in {below} of {} bands",
                    diffs.len()
                )
            } else {
                format!(
                    "a residual centred at {f} Hz with the levels matched there ({:+.1} dB): a phase or timing difference",
                    top.diff_db
                )
            };
            let condition = ch
                .conditions
                .iter()
                .filter(|c| c.lift > CONDITION_LIFT)
                .max_by(|a, b| a.lift.total_cmp(&b.lift))
                .map(|c| (c.name.clone(), c.lift));
            if let Some((name, lift)) = &condition {
                description += &format!("; it grows {lift:.1}× while {name}");
            }
            if !check.passed {
                description = format!("{}; {description}", check.finding);
            }
            let road_coherent = ch.coherent_nmse > unexplained;
            description += if road_coherent {
                "; coherent with the road"
            } else {
                "; not coherent with the road (noise-like, or a response not linear in it)"
            };
            Unfit {
                channel: ch.channel.clone(),
                nmse: ch.nrmse.powi(2),
                floor: check.floor,
                floor_source: check.floor_source,
                residual_tests: check.finding.clone(),
                nearest: check.nearest.clone(),
                coherent_nmse: ch.coherent_nmse,
                road_coherent,
                band: f,
                band_share: if total > 0.0 { top.residual / total } else { 0.0 },
                band_diff_db: top.diff_db,
                condition,
                description,
            }
        })
        .collect();
    out.sort_by(|a, b| (b.nmse - b.floor).total_cmp(&(a.nmse - a.floor)));
    out
}

/// Least change of a channel's gain along the held-out window, a share of its mean gain,
/// that is reported as a drift (a sensor's calibration holds to a few per cent).
pub const GAIN_DRIFT_MIN: f64 = 0.05;

/// Most of a channel's held-out residual (its NMSE) a drifting gain may leave: the drift
/// must explain at least the rest (half). A residual a wrong model leaves, stationary
/// along a run, projects on the prediction times the time by chance alone (a share of
/// order 1/N of it); a gain drift of 15 % leaves 0.2 % NMSE, less than the margin a
/// fitting channel may keep ([`FLOOR_MARGIN`]), so the floor's test would miss it.
pub const GAIN_DRIFT_LEAVES: f64 = 0.5;

/// Time from `case`'s window's middle at sample `k`, over the window's length (−½ to ½
/// across the window).
fn window_time(case: &Case, k: usize) -> f64 {
    let w = &case.window;
    (k as f64 - 0.5 * (w.start + w.end) as f64) / w.len() as f64
}

/// Channel `c`'s gain drifting along held-out `case` under comparison `cmp`: the measured
/// channel read as g·(1 + β·τ)·x where the prediction is g·x (τ from [`window_time`]),
/// β fitted to the residual by least squares. Returns β and the channel's NMSE with that
/// drift in the prediction. (A residual from a wrong model is stationary along a run at
/// one speed, and projects on the prediction times τ no more than by chance.)
pub(crate) fn gain_drift(case: &Case, cmp: &Comparison, c: usize) -> (f64, f64) {
    let (m, p, offset) = (&case.measured[c], &cmp.predicted[c], cmp.sensors[c].offset);
    // (residual, regressor) of every kept sample of the window
    let ru: Vec<(f64, f64)> = case
        .window
        .clone()
        .filter(|&k| case.kept(c, k))
        .map(|k| (m[k] - p[k], (p[k] - offset) * window_time(case, k)))
        .collect();
    let (sru, suu) = ru
        .iter()
        .fold((0.0, 0.0), |(a, b), &(r, u)| (a + r * u, b + u * u));
    let beta = if suu > 0.0 { sru / suu } else { 0.0 };
    let rss: f64 = ru.iter().map(|&(r, u)| (r - beta * u).powi(2)).sum();
    (beta, rss / case.energy[c])
}

/// `cmp` with each drifting gain of `faults` put into its channel's prediction (and its
/// NMSE): what the residual tests and the verdict judge once the fault is corrected.
pub(crate) fn drift_corrected(case: &Case, cmp: &Comparison, faults: &[SensorFault]) -> Comparison {
    let mut out = cmp.clone();
    for f in faults.iter().filter(|f| f.gain_drift != 0.0) {
        let Some(c) = case.run.channels.iter().position(|(n, _)| *n == f.channel) else {
            continue;
        };
        let offset = cmp.sensors[c].offset;
        for (k, v) in out.predicted[c].iter_mut().enumerate() {
            *v += f.gain_drift * (*v - offset) * window_time(case, k);
        }
        out.nmse[c] = f.nmse_corrected;
    }
    out
}

/// The sensor faults among the sensors of `fitted` (the chosen model's comparison on
/// held-out `case`, simulated by `sim`, with the sensors fitted on the fit run): a
/// delay off the channels' median or a flipped polarity that the comparison with a
/// normal sensor confirms, and a gain drifting along the run ([`gain_drift`]) by at
/// least [`GAIN_DRIFT_MIN`] that explains most of the channel's residual
/// ([`GAIN_DRIFT_LEAVES`]).
pub fn sensor_faults(
    case: &Case,
    sim: &frw_core::channels::Channels,
    fitted: &Comparison,
) -> Vec<SensorFault> {
    let sensors = &fitted.sensors;
    let median = median(sensors.iter().map(|s| s.delay).collect());
    // a correction counts where the channel's NMSE without it exceeds what a floor
    // allows over its NMSE with it
    let matters = |before: f64, after: f64| before > FLOOR_FACTOR * after + FLOOR_MARGIN;
    sensors
        .iter()
        .enumerate()
        .filter_map(|(c, s)| {
            let mut faults = vec![];
            if (s.delay - median).abs() > FINE_DELAY {
                faults.push("delay".to_string());
            }
            if s.gain < 0.0 {
                faults.push("polarity".to_string());
            }
            let (mut before, mut after) = (fitted.nmse[c], fitted.nmse[c]);
            if !faults.is_empty() {
                let mut normal = sensors.to_vec();
                normal[c] = Sensor {
                    delay: median,
                    gain: s.gain.abs(),
                    ..*s
                };
                before = compare(case, sim, Held::Sensors(&normal)).nmse[c];
                if !matters(before, after) {
                    faults.clear();
                    before = after;
                }
            }
            let (beta, drifted) = gain_drift(case, fitted, c);
            let drifting = beta.abs() >= GAIN_DRIFT_MIN && drifted < GAIN_DRIFT_LEAVES * after;
            if drifting {
                faults.push("gain_drift".to_string());
                after = drifted;
            }
            if faults.is_empty() {
                return None;
            }
            let mut words = vec![];
            if faults.iter().any(|f| f == "delay") {
                words.push(format!(
                    "delayed {:.1} ms (the channels' median is {:.1} ms): shift it {:.1} ms earlier",
                    1e3 * s.delay,
                    1e3 * median,
                    1e3 * (s.delay - median)
                ));
            }
            if s.gain < 0.0 {
                words.push("polarity flipped: multiply it by −1".to_string());
            }
            words.push(format!("gain {:.3}", s.gain.abs()));
            if drifting {
                words.push(format!(
                    "its gain drifts {:+.0} % along the run (from {:.3} to {:.3} over the scored window): divide it by the drift",
                    100.0 * beta,
                    s.gain.abs() * (1.0 - 0.5 * beta),
                    s.gain.abs() * (1.0 + 0.5 * beta)
                ));
            }
            Some(SensorFault {
                channel: case.run.channels[c].0.clone(),
                faults,
                delay: s.delay,
                gain: s.gain,
                gain_drift: if drifting { beta } else { 0.0 },
                nmse_uncorrected: before,
                nmse_corrected: after,
                correction: words.join(", "),
            })
        })
        .collect()
}

/// The verdict's kind and sentence. `claimed` holds the effects claimed, their gain over
/// the null and the share of the null's excess they remove; `at_bound` whether a claimed
/// effect's parameter sits at a bound.
pub(crate) fn decide(
    claimed: Option<(&[String], f64, f64)>,
    unfit: &[Unfit],
    faults: &[SensorFault],
    quality: &[Finding],
    threshold: f64,
    at_bound: bool,
) -> (VerdictKind, String) {
    let quality_words = || {
        quality
            .iter()
            .map(|q| {
                let what = match q.action {
                    Action::Dropped => format!("{} (dropped: more than half masked)", q.detail),
                    _ => q.detail.clone(),
                };
                format!("{} on {}: {what}", q.channel, q.run)
            })
            .collect::<Vec<_>>()
            .join("; ")
    };
    let unfit_words = || {
        unfit
            .iter()
            .map(|u| {
                format!(
                    "{} (NMSE {:.3} against a floor of {:.3}: {})",
                    u.channel, u.nmse, u.floor, u.description
                )
            })
            .collect::<Vec<_>>()
            .join("; ")
    };
    let fault_words = || {
        faults
            .iter()
            .map(|f| format!("{} {}", f.channel, f.correction))
            .collect::<Vec<_>>()
            .join("; ")
    };
    let mut out = match claimed {
        Some((effects, g, removed)) if unfit.is_empty() || removed >= EXPLAINED || g >= MOSTLY => {
            let mut m = format!(
                "{} closes {:.0} % of the recalibrated model's held-out gap",
                effects.join(" + "),
                100.0 * g
            );
            if at_bound {
                m += "; a fitted parameter sits at its bound, so its value is a limit, not an estimate";
            }
            if !unfit.is_empty() {
                m += &format!("; still above the noise floor: {}", unfit_words());
            }
            (VerdictKind::Effect, m)
        }
        Some((effects, g, removed)) => (
            VerdictKind::Unexplained,
            format!(
                "{} closes {:.0} % of the held-out gap but removes only {:.0} % of what lies above the noise floor; {} channel(s) stay above it, a mechanism outside the library ({} is only its nearest library form): {}",
                effects.join(" + "),
                100.0 * g,
                100.0 * removed,
                unfit.len(),
                effects.join(" + "),
                unfit_words()
            ),
        ),
        None if !unfit.is_empty() => (
            VerdictKind::Unexplained,
            format!(
                "no candidate closes {:.0} % of the held-out gap, and {} channel(s) stay above their noise floor, a mechanism outside the library: {}",
                100.0 * threshold,
                unfit.len(),
                unfit_words()
            ),
        ),
        None if !faults.is_empty() || !quality.is_empty() => {
            let mut said = vec![];
            if !faults.is_empty() {
                said.push(format!("sensor fault: {}", fault_words()));
            }
            if !quality.is_empty() {
                said.push(format!("data quality: {}", quality_words()));
            }
            (
                VerdictKind::Sensor,
                format!(
                    "{}; with that corrected or masked every channel is at its noise floor and no physical effect is needed",
                    said.join("; ")
                ),
            )
        }
        None => (
            VerdictKind::None,
            format!(
                "recalibration leaves every channel at its noise floor; no candidate closes {:.0} % of the held-out gap",
                100.0 * threshold
            ),
        ),
    };
    if out.0 != VerdictKind::Sensor {
        if !faults.is_empty() {
            out.1 += &format!("; sensor fault corrected: {}", fault_words());
        }
        if !quality.is_empty() {
            out.1 += &format!("; data quality: {}", quality_words());
        }
    }
    out
}
