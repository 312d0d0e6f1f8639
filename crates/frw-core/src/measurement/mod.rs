//! A measurement description: real ride-test data as it comes off the logger, turned
//! into the measured runs the diagnosis compares (`diagnose::measured::MeasuredRun`).
//!
//! The description (TOML, read by frw-io) names the runs and their files, each sensor's
//! column, unit and mounting ([`crate::sensors`]), where the speed comes from, the
//! course profile z(x), how each run is aligned to the course, the windows to use and
//! how dropouts are handled. This module does the computation on data already read:
//!
//! 1. **Channels.** Each sensor's samples (its own time stamps and rate; NaN where the
//!    logger dropped out) are converted to SI (`scale·(raw − offset)`) and put on one
//!    uniform grid at the fastest channel's rate by linear interpolation. A gap longer
//!    than 1.5 sample steps is a dropout: up to `dropouts.max_gap` it is interpolated;
//!    beyond, `split` (default) leaves it out, `interpolate` bridges it, `refuse`
//!    stops with its time.
//! 2. **Speed.** From a speed channel, a distance (odometer) channel, GNSS latitude and
//!    longitude (equirectangular distance increments), or a constant; smoothed by a
//!    centred moving average over `speed.smoothing` seconds, and bridged across its
//!    own dropouts.
//! 3. **Alignment.** The front station's start on the course, given or found: the
//!    nominal model drives the whole course at the run's mean speed; every channel,
//!    measured and simulated, is mapped to distance (the measured one by its own
//!    travelled distance, so a varying speed does not smear it), band-limited to
//!    0.5–10 Hz at that speed, and the normalised cross-correlations (FFT, masked where
//!    data are missing) are averaged over channels in magnitude. The peak, refined by a
//!    parabola, is the start; a best correlation below `align.min_correlation` is
//!    refused with its value.
//! 4. **Segments.** The usable stretches (inside `windows`, outside `exclude`, free of
//!    dropouts) become runs of their own, each with its speed profile and its start on
//!    the course, so no sample is guessed. Stretches too short for the diagnosis are
//!    left out and said so.
//!
//! (Over 600 lines on purpose: the description's types and the one pipeline that reads
//! them, place, align and diagnose, are kept together so the keys and their use are read
//! side by side.)

mod align;
mod prepare;

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use self::align::REALIGN_SPAN;
pub use self::align::align;
pub(crate) use self::prepare::prepare;
pub use self::prepare::{
    MAX_GRID_SAMPLES, OnGrid, Prepared, RawRun, RunPrep, Series, course_profile, on_grid,
};
use crate::diagnose::compare::{FINE_DELAY, MAX_DELAY, median};
use crate::diagnose::fit::MAX_ITERATIONS;
pub use crate::diagnose::measured::Between;
use crate::diagnose::measured::{MeasuredRun, RoadInput};
use crate::diagnose::{Diagnosis, Options, diagnose_again, diagnose_runs, fit_for_placing};
use crate::error::{Error, Result};
use crate::road::Profile;
use crate::scenario::Scenario;
use crate::sensors::{Quantity, Sensor, SensorSpec, resolve_all, unit};

/// Whether a run is fitted on or held out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Fitted on.
    Fit,
    /// Held out: judged only.
    Holdout,
}

/// Where the speed comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpeedKind {
    /// `value` (m/s, or `unit`).
    Constant,
    /// A speed channel `column`.
    Speed,
    /// A travelled-distance (odometer) channel `column`.
    Distance,
    /// GNSS `latitude` and `longitude` channels (degrees).
    Gnss,
}

/// How dropouts longer than `max_gap` are handled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Dropouts {
    /// Split the run around them (default).
    #[default]
    Split,
    /// Interpolate linearly across them.
    Interpolate,
    /// Refuse the run.
    Refuse,
}

/// How each run is placed on the course.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum AlignMethod {
    /// By correlating the measured response with the simulated one (default).
    #[default]
    Auto,
    /// At the start distance given (`align.start`, or the run's `start`).
    Given,
}

/// `[course]`: the profile of the course, measured once by a profilometer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CourseSpec {
    /// CSV of the profile (relative to the description).
    pub profile: String,
    /// Column of the distance along the course (default `x`).
    #[serde(default = "default_x")]
    pub x_column: String,
    /// Column of the elevation (default `z`).
    #[serde(default = "default_z")]
    pub z_column: String,
    /// Unit of both columns: `m` (default), `cm` or `mm`.
    #[serde(default = "default_m")]
    pub unit: String,
    /// Unit of the distance column alone, over `unit` (a profilometer's usual file has
    /// x in m and z in mm).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_unit: Option<String>,
    /// Unit of the elevation column alone, over `unit`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub z_unit: Option<String>,
    /// Sample spacing (m) the profile is interpolated to when its x is not uniform
    /// (default: the median spacing).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dx: Option<f64>,
    /// What the course is between its samples: `linear` (its linear interpolant, as
    /// `frw run` reads it; the default) or `band-limited` (a profilometer's anti-aliased
    /// samples).
    #[serde(default)]
    pub between: Between,
}

impl CourseSpec {
    /// The factors (m per unit) of the distance and the elevation columns, each from
    /// its own `x_unit` / `z_unit` or else from `unit`.
    pub fn scales(&self) -> Result<(f64, f64)> {
        let factor = |key: &str, unit: &str| match unit {
            "m" => Ok(1.0),
            "cm" => Ok(1e-2),
            "mm" => Ok(1e-3),
            _ => Err(Error::param(
                key,
                unit,
                "is not a length unit for the course",
                "use \"m\", \"cm\" or \"mm\"",
            )),
        };
        let own = |key: &str, unit: &Option<String>| match unit {
            Some(u) => factor(key, u),
            None => factor("course.unit", &self.unit),
        };
        Ok((
            own("course.x_unit", &self.x_unit)?,
            own("course.z_unit", &self.z_unit)?,
        ))
    }
}

fn default_x() -> String {
    "x".into()
}
fn default_z() -> String {
    "z".into()
}
fn default_m() -> String {
    "m".into()
}
fn default_t() -> String {
    "t".into()
}
fn default_s() -> String {
    "s".into()
}

/// `[speed]`: the speed source.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedSpec {
    /// `constant`, `speed`, `distance` or `gnss`.
    pub source: SpeedKind,
    /// The constant speed (`source = "constant"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub value: Option<f64>,
    /// The speed or distance column.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub column: Option<String>,
    /// Its unit: m/s or km/h for a speed, m or km for a distance (default SI).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unit: Option<String>,
    /// GNSS latitude column (degrees).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub latitude: Option<String>,
    /// GNSS longitude column (degrees).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub longitude: Option<String>,
    /// Moving-average length the speed is smoothed over (s), default 0.5.
    #[serde(default = "default_smoothing")]
    pub smoothing: f64,
}

fn default_smoothing() -> f64 {
    0.5
}

/// `[time]`: the time column of CSV files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSpec {
    /// Column name (default `t`); MCAP files use each message's log time.
    #[serde(default = "default_t")]
    pub column: String,
    /// `s` (default) or `ms`.
    #[serde(default = "default_s")]
    pub unit: String,
}

impl Default for TimeSpec {
    fn default() -> Self {
        TimeSpec {
            column: default_t(),
            unit: default_s(),
        }
    }
}

impl TimeSpec {
    /// Seconds per time unit.
    pub fn scale(&self) -> Result<f64> {
        match self.unit.as_str() {
            "s" => Ok(1.0),
            "ms" => Ok(1e-3),
            u => Err(Error::param(
                "time.unit",
                u,
                "is not a time unit",
                "use \"s\" or \"ms\"",
            )),
        }
    }
}

/// `[align]`: how runs are placed on the course.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AlignSpec {
    /// `auto` (default) or `given`.
    #[serde(default)]
    pub method: AlignMethod,
    /// The front station's position on the course at each run's first sample (m), for
    /// `given` (a run's own `start` overrides it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<f64>,
    /// Least mean correlation an automatic alignment must reach (default 0.5).
    #[serde(default = "default_min_correlation")]
    pub min_correlation: f64,
    /// Range of starts (m) the automatic alignment searches (default the whole course).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub search: Option<[f64; 2]>,
}

fn default_min_correlation() -> f64 {
    0.5
}

impl Default for AlignSpec {
    fn default() -> Self {
        AlignSpec {
            method: AlignMethod::Auto,
            start: None,
            min_correlation: default_min_correlation(),
            search: None,
        }
    }
}

/// `[dropouts]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DropoutSpec {
    /// `split` (default), `interpolate` or `refuse`.
    #[serde(default)]
    pub handle: Dropouts,
    /// Gaps up to this long (s) are always interpolated, default 0.05.
    #[serde(default = "default_max_gap")]
    pub max_gap: f64,
}

fn default_max_gap() -> f64 {
    0.05
}

impl Default for DropoutSpec {
    fn default() -> Self {
        DropoutSpec {
            handle: Dropouts::Split,
            max_gap: default_max_gap(),
        }
    }
}

/// `[[runs]]`: one run's file and use.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    /// Name in reports.
    pub name: String,
    /// CSV or MCAP file (relative to the description).
    pub file: String,
    /// `fit` or `holdout`.
    pub role: Role,
    /// The front station's start on the course (m), for `align.method = "given"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<f64>,
    /// Time windows `[t0, t1]` (s, the file's time) to use; default the whole run.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub windows: Vec<[f64; 2]>,
    /// Time windows to leave out.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub exclude: Vec<[f64; 2]>,
}

/// A whole measurement description.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasurementSpec {
    /// The nominal model's scenario (relative to the description), if not given apart.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scenario: Option<String>,
    /// The course.
    pub course: CourseSpec,
    /// The speed source.
    pub speed: SpeedSpec,
    /// The time column.
    #[serde(default)]
    pub time: TimeSpec,
    /// Alignment.
    #[serde(default)]
    pub align: AlignSpec,
    /// Dropouts.
    #[serde(default)]
    pub dropouts: DropoutSpec,
    /// The sensors.
    pub sensors: Vec<SensorSpec>,
    /// The runs.
    pub runs: Vec<RunSpec>,
}

impl MeasurementSpec {
    /// Checks everything that does not need the data: sensors, units, roles, windows.
    /// Returns the checked sensors.
    pub fn validate(&self, seat_x: f64) -> Result<Vec<Sensor>> {
        if self.sensors.is_empty() {
            return Err(Error::param(
                "sensors",
                "none",
                "a measurement needs at least one sensor",
                "add [[sensors]] entries with name, column, kind and unit",
            ));
        }
        let sensors = resolve_all(&self.sensors, seat_x)?;
        for (i, s) in self.sensors.iter().enumerate() {
            if s.column.is_none() {
                return Err(Error::param(
                    &format!("sensors[{i}].column"),
                    "missing",
                    "every measured sensor needs its column",
                    "give the CSV column, or the MCAP topic and field as \"/topic.field\"",
                ));
            }
        }
        self.speed_columns()?;
        self.course.scales()?;
        self.time.scale()?;
        if !(self.dropouts.max_gap >= 0.0 && self.dropouts.max_gap.is_finite()) {
            return Err(Error::param(
                "dropouts.max_gap",
                self.dropouts.max_gap,
                "must be >= 0 s",
                "e.g. 0.05",
            ));
        }
        if !(self.align.min_correlation > 0.0 && self.align.min_correlation < 1.0) {
            return Err(Error::param(
                "align.min_correlation",
                self.align.min_correlation,
                "must lie between 0 and 1",
                "e.g. 0.5",
            ));
        }
        if self.runs.is_empty() {
            return Err(Error::param(
                "runs",
                "none",
                "a measurement needs at least one run",
                "add [[runs]] entries with name, file and role",
            ));
        }
        if !self.runs.iter().any(|r| r.role == Role::Fit) {
            return Err(Error::param(
                "runs",
                "no fit run",
                "at least one run needs role = \"fit\"",
                "mark a run as fit",
            ));
        }
        for (i, r) in self.runs.iter().enumerate() {
            if self.runs[..i].iter().any(|o| o.name == r.name) {
                return Err(Error::param(
                    &format!("runs[{i}].name"),
                    &r.name,
                    "is used by an earlier run",
                    "give every run its own name",
                ));
            }
            if self.align.method == AlignMethod::Given && r.start.or(self.align.start).is_none() {
                return Err(Error::param(
                    &format!("runs[{i}].start"),
                    "missing",
                    "align.method = \"given\" needs a start distance",
                    "give align.start or the run's start (m along the course)",
                ));
            }
            for (what, list) in [("windows", &r.windows), ("exclude", &r.exclude)] {
                for (k, w) in list.iter().enumerate() {
                    if !(w[0] < w[1] && w[0].is_finite() && w[1].is_finite()) {
                        return Err(Error::param(
                            &format!("runs[{i}].{what}[{k}]"),
                            format!("[{}, {}]", w[0], w[1]),
                            "is not a time window",
                            "give [start, end] in s, start < end",
                        ));
                    }
                    if let Some(j) = (0..k).find(|&j| list[j][0] < w[1] && w[0] < list[j][1]) {
                        return Err(Error::param(
                            &format!("runs[{i}].{what}[{k}]"),
                            format!("[{}, {}]", w[0], w[1]),
                            &format!("overlaps {what}[{j}] = [{}, {}]", list[j][0], list[j][1]),
                            "merge the overlapping windows",
                        ));
                    }
                }
            }
        }
        Ok(sensors)
    }

    /// The columns the speed source reads, with their SI factor.
    pub fn speed_columns(&self) -> Result<Vec<(String, f64)>> {
        let s = &self.speed;
        let need = |key: &str, v: &Option<String>| {
            v.clone().ok_or_else(|| {
                Error::param(
                    key,
                    "missing",
                    &format!("speed.source = \"{}\" needs it", source_name(s.source)),
                    "name the column",
                )
            })
        };
        let factor = |q: Quantity| -> Result<f64> {
            match &s.unit {
                None => Ok(1.0),
                Some(u) => {
                    let (uq, f) = unit(u, "speed.unit")?;
                    if uq != q {
                        return Err(Error::param(
                            "speed.unit",
                            u,
                            &format!("is not a unit of {}", q.si()),
                            if q == Quantity::Speed {
                                "use m/s or km/h"
                            } else {
                                "use m or km"
                            },
                        ));
                    }
                    Ok(f)
                }
            }
        };
        if !(s.smoothing >= 0.0 && s.smoothing.is_finite()) {
            return Err(Error::param(
                "speed.smoothing",
                s.smoothing,
                "must be >= 0 s",
                "e.g. 0.5",
            ));
        }
        match s.source {
            SpeedKind::Constant => {
                let v = s.value.ok_or_else(|| {
                    Error::param(
                        "speed.value",
                        "missing",
                        "speed.source = \"constant\" needs it",
                        "give the speed",
                    )
                })? * factor(Quantity::Speed)?;
                crate::error::require_positive("speed.value", v)?;
                Ok(vec![])
            }
            SpeedKind::Speed => Ok(vec![(
                need("speed.column", &s.column)?,
                factor(Quantity::Speed)?,
            )]),
            SpeedKind::Distance => Ok(vec![(
                need("speed.column", &s.column)?,
                factor(Quantity::Length)?,
            )]),
            SpeedKind::Gnss => Ok(vec![
                (need("speed.latitude", &s.latitude)?, 1.0),
                (need("speed.longitude", &s.longitude)?, 1.0),
            ]),
        }
    }
}

fn source_name(k: SpeedKind) -> &'static str {
    match k {
        SpeedKind::Constant => "constant",
        SpeedKind::Speed => "speed",
        SpeedKind::Distance => "distance",
        SpeedKind::Gnss => "gnss",
    }
}

/// The diagnosis of a measurement, and how its runs were prepared.
#[derive(Debug, Clone, Serialize)]
pub struct MeasurementDiagnosis {
    /// The diagnosis over every usable segment of the runs.
    pub diagnosis: Diagnosis,
    /// How each run was prepared (alignment, dropouts, segments).
    pub runs: Vec<RunPrep>,
}

/// The shortest segment the diagnosis can score under `opt` (s): the lowest band's
/// five periods twice, the warm-up and the tail its delays need.
pub(crate) fn min_seconds(opt: &Options) -> f64 {
    let edge = MAX_DELAY + FINE_DELAY;
    2.0 * 5.0 / opt.f_low + opt.warmup.max(edge) + edge + 0.1
}

/// Diagnoses `nominal` on the runs of `spec` (their data in `raw`, on `course`).
///
/// Runs aligned automatically are placed first with the nominal model, then, after a
/// diagnosis, where the model it chose fits them best, each sensor's delay held at
/// what the diagnosis found less the channels' median, and diagnosed again. A start
/// misplaced by δ is a time shift δ/v(t) that varies with the speed, which no sensor
/// delay absorbs: on a 60 s logger twin 7 mm raised the held-out cost 2.7×. The first
/// pass only fits ([`fit_for_placing`]: no report is assembled), single effects only,
/// each in at most [`FIRST_PASS`] iterations; the diagnosis then continues each fit
/// from where it ended ([`diagnose_again`]) and grows the combinations. The first starts are kept in [`RunPrep::first_start`].
pub fn diagnose_measurement(
    spec: &MeasurementSpec,
    nominal: &Scenario,
    course: Arc<Profile>,
    raw: &[RawRun],
    opt: &Options,
) -> Result<MeasurementDiagnosis> {
    opt.validate()?;
    let min = min_seconds(opt);
    let first = prepare(spec, nominal, course, raw, min)?;
    let first_copy = first.clone();
    if spec.align.method == AlignMethod::Given {
        return Ok(MeasurementDiagnosis {
            diagnosis: diagnose_runs(nominal, first.fit, first.holdout, opt)?,
            runs: first.runs,
        });
    }
    let placing = Options {
        max_effects: 1,
        ..opt.clone()
    };
    let placed = fit_for_placing(nominal, first.fit, first.holdout, &placing, FIRST_PASS)?;
    // the chosen model places the runs better (a second placing, by the model fitted
    // after the first, did not bring the held-out cost down on a 60 s logger twin)
    let mut prep = first_copy;
    let delays = relative_delays(&placed.delays);
    for i in 0..prep.runs.len() {
        if prep.runs[i].correlation.is_none() || prep.segments(i).is_empty() {
            continue;
        }
        let delta = realign(&prep.segments(i), &placed.model, opt, &delays, REALIGN_SPAN)?;
        if delta != 0.0 {
            prep.runs[i].first_start = Some(prep.runs[i].start);
            prep.shift(i, delta);
        }
    }
    // the continuation, on the runs as placed again: every structure, combinations
    // too, to its full iterations
    let d = diagnose_again(
        nominal,
        prep.fit.clone(),
        prep.holdout.clone(),
        opt,
        &placed.candidates,
        MAX_ITERATIONS,
    )?;
    Ok(MeasurementDiagnosis {
        diagnosis: d,
        runs: prep.runs,
    })
}

/// Each channel's fitted delay (s) less the median over the channels: what a sensor
/// has apart from the others (a fault) stays with it, and what all share is left to
/// [`crate::diagnose::run_cost`] to find at each trial start.
fn relative_delays(delays: &[f64]) -> Vec<f64> {
    let m = median(delays.to_vec());
    delays.iter().map(|d| d - m).collect()
}

/// Most iterations of each fit in the first pass over runs placed automatically: half
/// a diagnosis's own, as its fits are continued once the runs are placed again. That
/// pass fits single effects only and assembles no report: it has to find the model
/// that places the runs, and combinations are grown once, in the continuation. (With
/// a whole diagnosis, combinations included, as the first pass, a 60 s logger twin of a
/// damper asymmetry took 34 s against 17 s for its ideal-layout copy; with the fits of
/// single effects alone, 22.5 s, the same verdict and held-out cost. Placing by the
/// recalibrated model alone was cheaper but left a contact-patch twin's held-out cost
/// 5× higher, and its continuation had no single fits to start from.)
const FIRST_PASS: usize = MAX_ITERATIONS / 2;

/// How far either way of the first start [`realign`] looks first (m): the first
/// alignment, by correlation below 10 Hz, has put the logger twins' runs within 2.5 cm.
const NEAR: f64 = 0.06;

/// The shift (m) of a run's start, within ±`half`, that minimises the diagnosis's own
/// cost of `model` on its segments `runs`, each channel's delay held at `delays` plus
/// the common delay that fits best at that shift, its gain fitted: a grid of 1 cm
/// steps over ±[`NEAR`] (of 30 steps over ±`half` when its best is at an edge), then
/// golden-section search to 0.5 mm within a step of the best (the cost rises a few
/// times over from 1 cm off).
///
/// A start misplaced by δ delays every channel by δ/v(t). With each channel's delay
/// free, they take up most of it between them and the start is seen only through the
/// speed's variation (on a 60 s logger twin the starts came out 7 mm off and the
/// held-out cost was 5× the ideal layout's); with one common delay, only its mean
/// δ/v̄ can be taken up.
fn realign(
    runs: &[MeasuredRun],
    model: &Scenario,
    opt: &Options,
    delays: &[f64],
    half: f64,
) -> Result<f64> {
    // resampled once, not at every trial
    let runs: Vec<MeasuredRun> = runs
        .iter()
        .map(|r| crate::diagnose::at_analysis_rate(r.clone(), opt))
        .collect();
    let cost = |delta: f64| -> Result<f64> {
        let mut total = 0.0;
        for r in &runs {
            let mut r = r.clone();
            if let RoadInput::Course { start, .. } = &mut r.road {
                *start += delta;
            }
            total += crate::diagnose::run_cost(model, r, opt, Some(delays))?;
        }
        Ok(total)
    };
    // a coarse grid in parallel (the cost has a minimum every wavelength of the
    // highest band, a few tens of cm), near the first start in 1 cm steps, and across
    // all of ±half only when the best of those is at its edge; then golden-section
    // search within a step of its best to 0.5 mm (the cost is one smooth valley there)
    use rayon::prelude::*;
    let grid = |reach: f64, steps: usize| -> Result<(f64, f64, bool)> {
        let step = 2.0 * reach / steps as f64;
        let pts: Vec<(f64, f64)> = (0..=steps)
            .into_par_iter()
            .map(|k| {
                let d = -reach + step * k as f64;
                cost(d).map(|c| (d, c))
            })
            .collect::<Result<_>>()?;
        let (k, _) = pts
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.1.total_cmp(&b.1.1))
            .expect("a grid has points");
        Ok((pts[k].0, step, k == 0 || k == steps))
    };
    let near = NEAR.min(half);
    let (mut best, mut step, edge) = grid(near, (2.0 * near / 0.01).round() as usize)?;
    if edge && half > near {
        (best, step, _) = grid(half, 30)?;
    }
    golden(cost, best - step, best + step, 5e-4)
}

/// The minimum of `f` over [`lo`, `hi`] by golden-section search, to within `tol`.
fn golden(f: impl Fn(f64) -> Result<f64>, lo: f64, hi: f64, tol: f64) -> Result<f64> {
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (lo, hi);
    let (mut x1, mut x2) = (b - r * (b - a), a + r * (b - a));
    let (mut f1, mut f2) = (f(x1)?, f(x2)?);
    while b - a > tol {
        if f1 <= f2 {
            b = x2;
            (x2, f2) = (x1, f1);
            x1 = b - r * (b - a);
            f1 = f(x1)?;
        } else {
            a = x1;
            (x1, f1) = (x2, f2);
            x2 = a + r * (b - a);
            f2 = f(x2)?;
        }
    }
    Ok(if f1 <= f2 { x1 } else { x2 })
}
