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

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::diagnose::compare::{FINE_DELAY, MAX_DELAY, shaped};
use crate::diagnose::measured::{MeasuredRun, RoadInput, low_passed, resample, speed_travel};
use crate::diagnose::{Diagnosis, Options, diagnose_runs};
use crate::error::{Error, Result};
use crate::road::Profile;
use crate::scenario::Scenario;
use crate::sensors::{Quantity, Sensor, SensorSpec, resolve_all, unit};
use crate::simulate::Simulation;
use crate::travel::{Speed, Travel};
use crate::vehicle::STATIONS;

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
    /// Unit of both columns: `m` (default) or `mm`.
    #[serde(default = "default_m")]
    pub unit: String,
    /// Sample spacing (m) the profile is interpolated to when its x is not uniform
    /// (default: the median spacing).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dx: Option<f64>,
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
        if !matches!(self.course.unit.as_str(), "m" | "mm") {
            return Err(Error::param(
                "course.unit",
                &self.course.unit,
                "is not a length unit for the course",
                "use \"m\" or \"mm\"",
            ));
        }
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

/// One column as read: its time stamps (s) and raw values (NaN where missing).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Time (s).
    pub t: Vec<f64>,
    /// Values (raw unit).
    pub v: Vec<f64>,
}

/// One run's data as read: a series per sensor (in the description's order), then the
/// speed source's columns ([`MeasurementSpec::speed_columns`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RawRun {
    /// The run's file, for messages.
    pub file: String,
    /// Sensor series, then speed series.
    pub series: Vec<Series>,
}

/// How one run was prepared.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunPrep {
    /// Run name.
    pub name: String,
    /// `fit` or `holdout`.
    pub role: Role,
    /// The front station's position on the course at the run's first sample (m).
    pub start: f64,
    /// The alignment's mean correlation (`None` when the start was given).
    pub correlation: Option<f64>,
    /// The start the nominal model's alignment found, when the chosen model's moved it.
    pub first_start: Option<f64>,
    /// The grid's rate (Hz) and the slowest channel's (Hz).
    pub rates: [f64; 2],
    /// Mean and range of the speed (m/s).
    pub speed: [f64; 3],
    /// Dropouts found `[t0, t1]` (s), each longer than `max_gap`.
    pub dropouts: Vec<[f64; 2]>,
    /// The segments used `[t0, t1]` (s).
    pub segments: Vec<[f64; 2]>,
    /// What was left out and why.
    pub notes: Vec<String>,
}

/// The runs a description yields, ready for the diagnosis.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// Fit runs (segments).
    pub fit: Vec<MeasuredRun>,
    /// Held-out runs (segments).
    pub holdout: Vec<MeasuredRun>,
    /// How each run was prepared.
    pub runs: Vec<RunPrep>,
    /// The run (index in `runs`) each fit segment comes from.
    pub fit_owner: Vec<usize>,
    /// The run each held-out segment comes from.
    pub holdout_owner: Vec<usize>,
}

impl Prepared {
    /// Moves run `i`'s start on the course by `delta` (m), in every segment.
    fn shift(&mut self, i: usize, delta: f64) {
        let segs = self
            .fit
            .iter_mut()
            .zip(&self.fit_owner)
            .chain(self.holdout.iter_mut().zip(&self.holdout_owner));
        for (run, _) in segs.filter(|(_, o)| **o == i) {
            if let RoadInput::Course { start, .. } = &mut run.road {
                *start += delta;
            }
        }
        self.runs[i].start += delta;
    }

    /// Run `i`'s segments.
    fn segments(&self, i: usize) -> Vec<MeasuredRun> {
        self.fit
            .iter()
            .zip(&self.fit_owner)
            .chain(self.holdout.iter().zip(&self.holdout_owner))
            .filter(|(_, o)| **o == i)
            .map(|(r, _)| r.clone())
            .collect()
    }
}

/// A course profile from (x, z) as read, in the course's unit: uniform, or
/// interpolated to `dx` (default the median spacing).
pub fn course_profile(spec: &CourseSpec, x: &[f64], z: &[f64]) -> Result<Profile> {
    let f = if spec.unit == "mm" { 1e-3 } else { 1.0 };
    let x: Vec<f64> = x.iter().map(|v| v * f).collect();
    let z: Vec<f64> = z.iter().map(|v| v * f).collect();
    if let Ok(p) = Profile::from_samples(&x, &z)
        && spec.dx.is_none()
    {
        return Ok(p);
    }
    let dx = match spec.dx {
        Some(d) => d,
        None => {
            let mut d: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
            d.sort_by(f64::total_cmp);
            d.get(d.len() / 2).copied().unwrap_or(0.0)
        }
    };
    Profile::through(&x, &z, dx)
}

/// Prepares every run of `spec` (data in `raw`, one per `spec.runs`) on `course` for
/// the nominal model `nominal`. `min_seconds` is the shortest segment worth keeping.
pub fn prepare(
    spec: &MeasurementSpec,
    nominal: &Scenario,
    course: Arc<Profile>,
    raw: &[RawRun],
    min_seconds: f64,
) -> Result<Prepared> {
    let sensors = spec.validate(nominal.comfort.seat_x)?;
    let speed_cols = spec.speed_columns()?;
    let mut out = Prepared {
        fit: vec![],
        holdout: vec![],
        runs: vec![],
        fit_owner: vec![],
        holdout_owner: vec![],
    };
    for (i, (rs, rr)) in spec.runs.iter().zip(raw).enumerate() {
        let (runs, prep) = prepare_run(
            spec,
            rs,
            rr,
            &sensors,
            &speed_cols,
            nominal,
            &course,
            min_seconds,
        )?;
        match rs.role {
            Role::Fit => {
                out.fit_owner.extend(std::iter::repeat_n(i, runs.len()));
                out.fit.extend(runs);
            }
            Role::Holdout => {
                out.holdout_owner.extend(std::iter::repeat_n(i, runs.len()));
                out.holdout.extend(runs);
            }
        }
        out.runs.push(prep);
    }
    if out.fit.is_empty() {
        return Err(Error::InvalidInput(
            "no fit run has a usable segment (see the notes on dropouts and windows)".into(),
        ));
    }
    Ok(out)
}

/// A series on the grid: values and whether each grid point is backed by data.
struct Gridded {
    v: Vec<f64>,
    ok: Vec<bool>,
    rate: f64,
    dropouts: Vec<[f64; 2]>,
}

fn bad(run: &str, reason: String, hint: &str) -> Error {
    Error::MeasuredData {
        run: run.to_string(),
        reason,
        hint: hint.to_string(),
    }
}

/// Median step of increasing times `t`, or an error naming the first row that is not.
fn median_step(run: &str, col: &str, t: &[f64]) -> Result<f64> {
    if t.len() < 3 {
        return Err(bad(
            run,
            format!("column `{col}` has only {} samples", t.len()),
            "give at least a few seconds of data",
        ));
    }
    if let Some(k) = (1..t.len()).find(|&k| !(t[k] > t[k - 1])) {
        return Err(bad(
            run,
            format!(
                "column `{col}`: time does not increase at sample {} (t = {} s after {} s)",
                k + 1,
                t[k],
                t[k - 1]
            ),
            "sort the samples by time and drop duplicates",
        ));
    }
    let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    d.sort_by(f64::total_cmp);
    Ok(d[d.len() / 2])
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
pub fn min_seconds(opt: &Options) -> f64 {
    let edge = MAX_DELAY + FINE_DELAY;
    2.0 * 5.0 / opt.f_low + opt.warmup.max(edge) + edge + 0.1
}

/// Diagnoses `nominal` on the runs of `spec` (their data in `raw`, on `course`).
///
/// Runs aligned automatically are aligned twice: with the nominal model, then, after
/// a first diagnosis, with the model it chose, whose phase is closer to the vehicle's.
/// A start misplaced by δ is a time shift δ/v(t) that varies with the speed, which no
/// sensor delay absorbs. When a start moves by more than 5 mm the runs are diagnosed
/// again; the first starts are kept in [`RunPrep::first_start`].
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
    let d = diagnose_runs(nominal, first.fit, first.holdout, opt)?;
    if spec.align.method == AlignMethod::Given {
        return Ok(MeasurementDiagnosis {
            diagnosis: d,
            runs: first.runs,
        });
    }
    let mut second = first_copy;
    let mut moved: f64 = 0.0;
    for i in 0..second.runs.len() {
        if second.runs[i].correlation.is_none() || second.segments(i).is_empty() {
            continue;
        }
        let delta = realign(&second.segments(i), &d.corrected, opt)?;
        if delta != 0.0 {
            second.runs[i].first_start = Some(second.runs[i].start);
            second.shift(i, delta);
            moved = moved.max(delta.abs());
        }
    }
    if moved < 0.005 {
        return Ok(MeasurementDiagnosis {
            diagnosis: d,
            runs: second.runs,
        });
    }
    let d = diagnose_runs(nominal, second.fit, second.holdout, opt)?;
    Ok(MeasurementDiagnosis {
        diagnosis: d,
        runs: second.runs,
    })
}

/// The shift (m) of a run's start, within ±[`REALIGN_SPAN`], that minimises the
/// diagnosis's own cost of `model` on its segments `runs` (each sensor's delay and gain
/// fitted at every shift): a grid of 2 cm steps, then 2 mm steps around the best.
/// Unlike the correlation, this cost sees the part of a misplacement that no sensor
/// delay can take up, a time shift that varies as 1/v(t).
fn realign(runs: &[MeasuredRun], model: &Scenario, opt: &Options) -> Result<f64> {
    let cost = |delta: f64| -> Result<f64> {
        let mut total = 0.0;
        for r in runs {
            let mut r = r.clone();
            if let RoadInput::Course { start, .. } = &mut r.road {
                *start += delta;
            }
            total += crate::diagnose::run_cost(model, r, opt)?;
        }
        Ok(total)
    };
    let search = |centre: f64, half: f64, steps: usize| -> Result<(f64, f64)> {
        let mut best = (centre, f64::INFINITY);
        for k in 0..=steps {
            let d = centre - half + 2.0 * half * k as f64 / steps as f64;
            let c = cost(d)?;
            if c < best.1 {
                best = (d, c);
            }
        }
        Ok(best)
    };
    let (coarse, _) = search(0.0, REALIGN_SPAN, 30)?;
    let (fine, _) = search(coarse, REALIGN_SPAN / 15.0, 20)?;
    Ok(fine)
}

/// A uniform time grid: `t0 + k/fs` for k < n.
#[derive(Debug, Clone, Copy)]
struct Grid {
    t0: f64,
    fs: f64,
    n: usize,
}

/// Puts `s` on grid `g`, bridging gaps up to `max_gap` s (or all gaps with
/// `bridge_all`).
fn grid(
    run: &str,
    col: &str,
    s: &Series,
    g: Grid,
    max_gap: f64,
    bridge_all: bool,
) -> Result<Gridded> {
    let Grid { t0, fs, n } = g;
    let step = median_step(run, col, &s.t)?;
    // the samples that are there
    let (t, v): (Vec<f64>, Vec<f64>) =
        s.t.iter()
            .zip(&s.v)
            .filter(|(_, v)| v.is_finite())
            .map(|(a, b)| (*a, *b))
            .unzip();
    if t.len() < 2 {
        return Err(bad(
            run,
            format!("column `{col}` has no finite values"),
            "check the column, or leave the sensor out",
        ));
    }
    let mut dropouts = Vec::new();
    for w in t.windows(2) {
        if w[1] - w[0] > 1.5 * step && w[1] - w[0] > max_gap {
            dropouts.push([w[0], w[1]]);
        }
    }
    let mut out = Gridded {
        v: vec![0.0; n],
        ok: vec![false; n],
        rate: 1.0 / step,
        dropouts,
    };
    let mut j = 0;
    for k in 0..n {
        let tk = t0 + k as f64 / fs;
        while j + 2 < t.len() && t[j + 1] < tk {
            j += 1;
        }
        let (ta, tb) = (t[j], t[j + 1]);
        if tk < ta - 1e-9 || tk > tb + 1e-9 {
            continue;
        }
        let f = ((tk - ta) / (tb - ta)).clamp(0.0, 1.0);
        out.v[k] = v[j] + f * (v[j + 1] - v[j]);
        out.ok[k] = bridge_all || !(tb - ta > 1.5 * step && tb - ta > max_gap);
    }
    Ok(out)
}

/// Centred moving average over `w` samples (odd), shrinking at the ends.
fn smooth(x: &[f64], w: usize) -> Vec<f64> {
    if w <= 1 {
        return x.to_vec();
    }
    let h = w / 2;
    let mut cum = vec![0.0; x.len() + 1];
    for (k, v) in x.iter().enumerate() {
        cum[k + 1] = cum[k] + v;
    }
    (0..x.len())
        .map(|k| {
            let (a, b) = (k.saturating_sub(h), (k + h + 1).min(x.len()));
            (cum[b] - cum[a]) / (b - a) as f64
        })
        .collect()
}

#[allow(clippy::too_many_arguments)]
fn prepare_run(
    spec: &MeasurementSpec,
    rs: &RunSpec,
    rr: &RawRun,
    sensors: &[Sensor],
    speed_cols: &[(String, f64)],
    nominal: &Scenario,
    course: &Arc<Profile>,
    min_seconds: f64,
) -> Result<(Vec<MeasuredRun>, RunPrep)> {
    let label = format!("{} ({})", rs.name, rr.file);
    let ns = sensors.len();
    assert_eq!(
        rr.series.len(),
        ns + speed_cols.len(),
        "one series per column"
    );
    // the grid: the fastest channel's rate, over the span every channel covers
    let mut fs: f64 = 0.0;
    let (mut t_lo, mut t_hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for (s, name) in rr.series.iter().zip(
        spec.sensors
            .iter()
            .map(|s| s.column.clone().unwrap_or_default())
            .chain(speed_cols.iter().map(|c| c.0.clone())),
    ) {
        let step = median_step(&label, &name, &s.t)?;
        fs = fs.max(1.0 / step);
        t_lo = t_lo.max(s.t[0]);
        t_hi = t_hi.min(*s.t.last().expect("checked"));
    }
    let n = ((t_hi - t_lo) * fs * (1.0 + 1e-9)).floor() as usize + 1;
    let gr = Grid { t0: t_lo, fs, n };
    let dp = &spec.dropouts;
    let bridge_all = dp.handle == Dropouts::Interpolate;
    let mut channels = Vec::with_capacity(ns);
    let mut ok = vec![true; n];
    let mut slowest = f64::INFINITY;
    let mut dropouts: Vec<[f64; 2]> = Vec::new();
    for (i, s) in rr.series[..ns].iter().enumerate() {
        let col = spec.sensors[i].column.as_deref().unwrap_or_default();
        let g = grid(&label, col, s, gr, dp.max_gap, bridge_all)?;
        if dp.handle == Dropouts::Refuse
            && let Some(d) = g.dropouts.first()
        {
            return Err(bad(
                &label,
                format!("column `{col}` drops out from t = {} s to {} s", d[0], d[1]),
                "set dropouts.handle = \"split\" to use the data around it, or \"interpolate\"",
            ));
        }
        slowest = slowest.min(g.rate);
        dropouts.extend(&g.dropouts);
        for (o, k) in ok.iter_mut().zip(&g.ok) {
            *o &= *k;
        }
        let sensor = &sensors[i];
        channels.push((
            sensor.name.clone(),
            g.v.iter().map(|&r| sensor.to_si(r)).collect::<Vec<f64>>(),
        ));
    }
    dropouts.sort_by(|a, b| a[0].total_cmp(&b[0]));
    dropouts.dedup();
    // the speed on the grid (its own gaps always bridged)
    let smooth_n = ((spec.speed.smoothing * fs).round() as usize) | 1;
    let speed: Vec<f64> = match spec.speed.source {
        SpeedKind::Constant => {
            let f = spec
                .speed
                .unit
                .as_deref()
                .map_or(Ok(1.0), |u| unit(u, "speed.unit").map(|u| u.1))?;
            vec![spec.speed.value.expect("validated") * f; n]
        }
        SpeedKind::Speed => {
            let g = grid(&label, &speed_cols[0].0, &rr.series[ns], gr, 0.0, true)?;
            smooth(&g.v, smooth_n)
                .iter()
                .map(|v| (v * speed_cols[0].1).max(0.0))
                .collect()
        }
        SpeedKind::Distance | SpeedKind::Gnss => {
            let d: Vec<f64> = if spec.speed.source == SpeedKind::Distance {
                let g = grid(&label, &speed_cols[0].0, &rr.series[ns], gr, 0.0, true)?;
                g.v.iter().map(|v| v * speed_cols[0].1).collect()
            } else {
                let lat = grid(&label, &speed_cols[0].0, &rr.series[ns], gr, 0.0, true)?;
                let lon = grid(&label, &speed_cols[1].0, &rr.series[ns + 1], gr, 0.0, true)?;
                let r = 6_371_000.0f64;
                let mut d = vec![0.0; n];
                for k in 1..n {
                    let la = (lat.v[k] + lat.v[k - 1]).to_radians() / 2.0;
                    let dy = (lat.v[k] - lat.v[k - 1]).to_radians() * r;
                    let dx = (lon.v[k] - lon.v[k - 1]).to_radians() * r * la.cos();
                    d[k] = d[k - 1] + dx.hypot(dy);
                }
                d
            };
            let d = smooth(&d, smooth_n);
            let mut v: Vec<f64> = (0..n)
                .map(|k| {
                    let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
                    (d[b] - d[a]) * fs / (b - a) as f64
                })
                .collect();
            v = smooth(&v, smooth_n);
            v.iter().map(|x| x.max(0.0)).collect()
        }
    };
    let travel = speed_travel(&label, fs, &speed)?;
    let duration = (n - 1) as f64 / fs;
    let total = travel.distance(duration);
    let mean_speed = total / duration;
    let (vlo, vhi) = speed
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    // the whole run, as the alignment sees it
    let whole = MeasuredRun {
        label: label.clone(),
        fs,
        slowest,
        t0: t_lo,
        len: n,
        travel: travel.clone(),
        channels,
        sensors: sensors.to_vec(),
        road: RoadInput::Course {
            profile: course.clone(),
            start: 0.0,
        },
    };
    let l = nominal.vehicle.stations;
    let wheelbase = l[0] - l[STATIONS - 1];
    let (start, correlation) = match spec.align.method {
        AlignMethod::Given => (rs.start.or(spec.align.start).expect("validated"), None),
        AlignMethod::Auto => {
            let smooth = Arc::new(low_passed(course, 0.45 * ALIGN_RATE / vhi.max(1e-3))?);
            let (s, r) = align(&whole, &ok, nominal, &smooth, spec.align.search)?;
            if r < spec.align.min_correlation {
                return Err(bad(
                    &label,
                    format!(
                        "its best alignment to the course (start = {s:.2} m) correlates only {r:.2}, below align.min_correlation = {}",
                        spec.align.min_correlation
                    ),
                    "check that the run was driven on this course and the sensors' columns, or give the start (align.method = \"given\")",
                ));
            }
            (s, Some(r))
        }
    };
    let (need_from, need_to) = (start - wheelbase, start + total);
    if need_from < course.x_start() - 1e-9 || need_to > course.x_end() + 1e-9 {
        return Err(bad(
            &label,
            format!(
                "the run needs the course from {need_from:.1} m to {need_to:.1} m (start {start:.1} m, {total:.1} m travelled, wheelbase {wheelbase:.2} m), the profile covers {:.1} m to {:.1} m",
                course.x_start(),
                course.x_end()
            ),
            "give a longer course profile, or check the run's start and speed",
        ));
    }
    // usable samples: in a window, not excluded, backed by data
    let t_of = |k: usize| t_lo + k as f64 / fs;
    for (k, o) in ok.iter_mut().enumerate() {
        let t = t_of(k);
        let inside = rs.windows.is_empty() || rs.windows.iter().any(|w| t >= w[0] && t <= w[1]);
        let out = rs.exclude.iter().any(|w| t >= w[0] && t <= w[1]);
        *o &= inside && !out;
    }
    let mut segments: Vec<(usize, usize)> = Vec::new();
    let mut k = 0;
    while k < n {
        if !ok[k] {
            k += 1;
            continue;
        }
        let a = k;
        while k < n && ok[k] {
            k += 1;
        }
        segments.push((a, k));
    }
    let mut notes = Vec::new();
    let mut runs = Vec::new();
    let mut used = Vec::new();
    for &(a, b) in &segments {
        let secs = (b - a - 1) as f64 / fs;
        if secs < min_seconds {
            notes.push(format!(
                "{:.2}–{:.2} s left out: {secs:.1} s is shorter than the {min_seconds:.0} s the diagnosis needs",
                t_of(a),
                t_of(b - 1)
            ));
            continue;
        }
        let seg_travel = speed_travel(&label, fs, &speed[a..b])?;
        let tag = if segments.len() > 1 || a > 0 || b < n {
            format!("{} [{:.1}–{:.1} s]", rs.name, t_of(a), t_of(b - 1))
        } else {
            rs.name.clone()
        };
        runs.push(MeasuredRun {
            label: tag,
            fs,
            slowest,
            t0: t_of(a),
            len: b - a,
            travel: seg_travel,
            channels: whole
                .channels
                .iter()
                .map(|(n, c)| (n.clone(), c[a..b].to_vec()))
                .collect(),
            sensors: sensors.to_vec(),
            road: RoadInput::Course {
                profile: course.clone(),
                start: start + travel.distance(a as f64 / fs),
            },
        });
        used.push([t_of(a), t_of(b - 1)]);
    }
    let prep = RunPrep {
        name: rs.name.clone(),
        role: rs.role,
        start,
        correlation,
        first_start: None,
        rates: [fs, slowest],
        speed: [mean_speed, vlo, vhi],
        dropouts,
        segments: used,
        notes,
    };
    Ok((runs, prep))
}

/// Sample rate of the alignment's distance-domain signals (samples per second of
/// travel at the mean speed).
const ALIGN_RATE: f64 = 200.0;
/// How far a second alignment looks either way of the first (m).
const REALIGN_SPAN: f64 = 0.3;
/// The alignment's band (Hz at the mean speed).
const ALIGN_BAND: (f64, f64) = (0.5, 10.0);

/// The front station's start on `course` (m) and the mean correlation there, for run
/// `run` (its samples valid where `ok`), by the nominal model (see the module docs).
pub fn align(
    run: &MeasuredRun,
    ok: &[bool],
    nominal: &Scenario,
    course: &Arc<Profile>,
    search: Option<[f64; 2]>,
) -> Result<(f64, f64)> {
    let l = nominal.vehicle.stations;
    let wheelbase = l[0] - l[STATIONS - 1];
    let duration = run.duration();
    let total = run.travel.distance(duration);
    let v = total / duration;
    let h = v / ALIGN_RATE;
    let label = &run.label;
    // the model over the whole course at the mean speed
    let span = course.x_end() - course.x_start() - wheelbase - 1.0;
    if span < total {
        return Err(bad(
            label,
            format!(
                "the course profile covers {:.1} m, but the run travels {total:.1} m (and the vehicle is {wheelbase:.2} m long)",
                course.x_end() - course.x_start()
            ),
            "give the whole course profile",
        ));
    }
    let mut sc = nominal.clone();
    sc.run.speed = Speed::Constant(v);
    sc.run.output_rate = ALIGN_RATE;
    let sub = (1.0 / (ALIGN_RATE * 2.5e-3)).ceil();
    sc.run.dt = 1.0 / (ALIGN_RATE * sub);
    sc.run.duration = span / v;
    let sim = Simulation::on_road(&sc, course.clone())?.run_collect()?;
    let first = course.x_start() + wheelbase; // the front station at the sim's t = 0
    // the measured run at ALIGN_RATE-equivalent distance steps
    let m_len = (total / h).floor() as usize + 1;
    let times: Vec<f64> = (0..m_len)
        .map(|j| {
            run.travel
                .time_at(j as f64 * h, duration)
                .unwrap_or(duration)
        })
        .collect();
    let at = |x: &[f64], t: f64| {
        let u = (t * run.fs).clamp(0.0, (run.len - 1) as f64);
        let k = (u as usize).min(run.len - 2);
        x[k] + (u - k as f64) * (x[k + 1] - x[k])
    };
    let okf: Vec<f64> = ok.iter().map(|&b| f64::from(u8::from(b))).collect();
    let mask: Vec<f64> = times
        .iter()
        .map(|&t| if at(&okf, t) > 0.999 { 1.0 } else { 0.0 })
        .collect();
    let rate_in_x = 1.0 / h;
    let band = Some((ALIGN_BAND.0 / v, ALIGN_BAND.1 / v));
    let travel_sim = Travel::Constant(v);
    let s_len = sim.len();
    if s_len < m_len + 2 {
        return Err(bad(
            label,
            "the course is too short for the run".into(),
            "give the whole course",
        ));
    }
    let mut score = vec![0.0; s_len - m_len + 1];
    let used = aligning(run);
    for (c, sensor) in run.sensors.iter().enumerate() {
        if !used[c] {
            continue;
        }
        // band-limit before going to distance steps, so nothing aliases
        let x = &run.channels[c].1;
        let down = if run.fs > 2.0 * ALIGN_RATE {
            let n2 = (run.len as f64 * 2.0 * ALIGN_RATE / run.fs).round() as usize;
            let r = resample(x, n2, 0.45 * 2.0 * ALIGN_RATE / run.fs);
            let f2 = run.fs * n2 as f64 / run.len as f64;
            (r, f2)
        } else {
            (x.clone(), run.fs)
        };
        let at2 = |t: f64| {
            let (y, f2) = (&down.0, down.1);
            let u = (t * f2).clamp(0.0, (y.len() - 1) as f64);
            let k = (u as usize).min(y.len() - 2);
            y[k] + (u - k as f64) * (y[k + 1] - y[k])
        };
        let m: Vec<f64> = times.iter().map(|&t| at2(t)).collect();
        let mm = m.iter().zip(&mask).map(|(a, b)| a * b).sum::<f64>()
            / mask.iter().sum::<f64>().max(1.0);
        let m: Vec<f64> = m.iter().zip(&mask).map(|(a, b)| (a - mm) * b).collect();
        let m = shaped(&m, 0.0, rate_in_x, band);
        let m: Vec<f64> = m.iter().zip(&mask).map(|(a, b)| a * b).collect();
        let s_raw = sensor.si_over(&sim, &travel_sim);
        let sm = s_raw.iter().sum::<f64>() / s_len as f64;
        let s: Vec<f64> = s_raw.iter().map(|x| x - sm).collect();
        let s = shaped(&s, 0.0, rate_in_x, band);
        let num = xcorr(&m, &s);
        let s2: Vec<f64> = s.iter().map(|x| x * x).collect();
        let den_s = xcorr(&mask, &s2);
        let mn = m.iter().map(|x| x * x).sum::<f64>().sqrt();
        for (lag, sc) in score.iter_mut().enumerate() {
            let d = (den_s[lag].max(0.0)).sqrt() * mn;
            if d > 0.0 {
                *sc += (num[lag] / d).abs() / used.iter().filter(|u| **u).count() as f64;
            }
        }
    }
    // lags allowed: the search range, and past the model's first seconds from rest
    let lag_of = |x: f64| (x - first) / h;
    let (lo, hi) = search.map_or((0.0, f64::INFINITY), |[a, b]| (lag_of(a), lag_of(b)));
    let lo = lo.max(2.0 * ALIGN_RATE).max(0.0);
    let best = (0..score.len())
        .filter(|&k| (k as f64) >= lo && (k as f64) <= hi)
        .max_by(|&a, &b| score[a].total_cmp(&score[b]))
        .ok_or_else(|| {
            bad(
                label,
                "the alignment's search range holds no start that fits the run on the course"
                    .into(),
                "widen align.search, or give a longer course",
            )
        })?;
    let frac = if best > 0 && best + 1 < score.len() {
        let (a, b, c) = (score[best - 1], score[best], score[best + 1]);
        let den = a - 2.0 * b + c;
        if den < 0.0 {
            (0.5 * (a - c) / den).clamp(-0.5, 0.5)
        } else {
            0.0
        }
    } else {
        0.0
    };
    let coarse = first + (best as f64 + frac) * h;
    refine(run, ok, nominal, course, coarse, 4.0 * h)
}

/// The start within ±`span` m of `start` that best correlates the model driven with the
/// run's own speed profile with the measured channels (time domain, 0.5–10 Hz, mean
/// magnitude of the channels' correlations), on a grid of 33 starts and a parabola
/// through the best: the constant-speed search above finds the peak to a few
/// centimetres, as the response's phase lag in distance depends on the speed.
fn refine(
    run: &MeasuredRun,
    ok: &[bool],
    nominal: &Scenario,
    course: &Arc<Profile>,
    start: f64,
    span: f64,
) -> Result<(f64, f64)> {
    let fs = ALIGN_RATE.min(run.fs);
    let n2 = ((run.len as f64) * fs / run.fs).round() as usize;
    let fs = run.fs * n2 as f64 / run.len as f64;
    let cut = 0.45 * fs / run.fs;
    let down = |x: &[f64]| {
        if n2 == run.len {
            x.to_vec()
        } else {
            resample(x, n2, cut)
        }
    };
    let okf: Vec<f64> = ok.iter().map(|&b| f64::from(u8::from(b))).collect();
    let mask: Vec<f64> = down(&okf)
        .iter()
        .map(|&m| if m > 0.999 { 1.0 } else { 0.0 })
        .collect();
    let band = Some(ALIGN_BAND);
    let measured: Vec<Vec<f64>> = run
        .channels
        .iter()
        .map(|(_, c)| {
            let d = down(c);
            let m = d.iter().zip(&mask).map(|(a, b)| a * b).sum::<f64>()
                / mask.iter().sum::<f64>().max(1.0);
            let x: Vec<f64> = d.iter().map(|v| v - m).collect();
            shaped(&x, 0.0, fs, band)
        })
        .collect();
    let mut sc = nominal.clone();
    sc.run.speed = match &run.travel {
        Travel::Constant(v) => Speed::Constant(*v),
        Travel::Profile(p) => Speed::Profile {
            t: p.times().to_vec(),
            v: p.speeds().to_vec(),
        },
    };
    sc.run.output_rate = fs;
    let sub = (1.0 / (fs * 2.5e-3)).ceil();
    sc.run.dt = 1.0 / (fs * sub);
    sc.run.duration = (n2 - 1) as f64 / fs;
    let base = Simulation::on_road(&sc, course.clone())?;
    let l0 = nominal.vehicle.stations[0];
    // leave the model's start from rest out of the score
    let skip = (2.0 * fs) as usize;
    let used = aligning(run);
    let n_used = used.iter().filter(|u| **u).count() as f64;
    let lags: isize = 0;
    let score = |s: f64| -> Result<f64> {
        let mut sim = base.clone();
        sim.x0 = s - l0;
        let ch = sim.run_collect()?;
        let mut sum = vec![0.0; (2 * lags + 1) as usize];
        let (from, end) = (skip + lags as usize, n2 - lags as usize);
        for (c, sensor) in run.sensors.iter().enumerate() {
            if !used[c] {
                continue;
            }
            let p = sensor.si_over(&ch, &run.travel);
            let pm = p[skip..].iter().sum::<f64>() / (p.len() - skip) as f64;
            let p: Vec<f64> = p.iter().map(|v| v - pm).collect();
            let p = shaped(&p, 0.0, fs, band);
            let m = &measured[c];
            let smm: f64 = (from..end).map(|k| (m[k] * mask[k]).powi(2)).sum();
            for (j, lag) in (-lags..=lags).enumerate() {
                let (mut smp, mut spp) = (0.0, 0.0);
                for k in from..end {
                    let q = p[(k as isize - lag) as usize] * mask[k];
                    smp += m[k] * mask[k] * q;
                    spp += q * q;
                }
                if smm > 0.0 && spp > 0.0 {
                    sum[j] += (smp / (smm * spp).sqrt()).abs() / n_used;
                }
            }
        }
        let j = (0..sum.len())
            .max_by(|&a, &b| sum[a].total_cmp(&sum[b]))
            .expect("one lag");
        if j == 0 || j + 1 == sum.len() {
            return Ok(sum[j]);
        }
        let (a, b, c) = (sum[j - 1], sum[j], sum[j + 1]);
        let den = a - 2.0 * b + c;
        Ok(if den < 0.0 {
            b - 0.125 * (a - c) * (a - c) / den
        } else {
            b
        })
    };
    // a grid of starts (the objective is flat along δ + v·τ, so a bracketing search
    // can stall), then a parabola through the best and its neighbours
    let steps = 32;
    let grid: Vec<f64> = (0..=steps)
        .map(|k| start - span + 2.0 * span * k as f64 / steps as f64)
        .collect();
    let scores: Vec<f64> = grid.iter().map(|&s| score(s)).collect::<Result<_>>()?;
    let k = (0..scores.len())
        .max_by(|&a, &b| scores[a].total_cmp(&scores[b]))
        .expect("grid");
    let mut best = grid[k];
    if k > 0 && k + 1 < scores.len() {
        let (a, b, c) = (scores[k - 1], scores[k], scores[k + 1]);
        let den = a - 2.0 * b + c;
        if den < 0.0 {
            best += (0.5 * (a - c) / den).clamp(-0.5, 0.5) * (grid[1] - grid[0]);
        }
    }
    Ok((best, score(best)?))
}

/// The channels an alignment correlates: the road wheels' accelerometers when there
/// are any (a wheel follows the road under it nearly in phase below its hop mode, so
/// the model's errors in the hull's response, which shift the hull's phase, do not bias
/// the start), else every channel.
fn aligning(run: &MeasuredRun) -> Vec<bool> {
    let wheel: Vec<bool> = run
        .sensors
        .iter()
        .map(|s| s.family().starts_with("wheel_acc"))
        .collect();
    if wheel.iter().any(|w| *w) {
        wheel
    } else {
        vec![true; run.sensors.len()]
    }
}

/// Σ_j a_j·b_{j+lag} for lag = 0..=b.len() − a.len(), by FFT.
fn xcorr(a: &[f64], b: &[f64]) -> Vec<f64> {
    use num_complex::Complex64;
    let n = (a.len() + b.len()).next_power_of_two();
    let mut planner = rustfft::FftPlanner::<f64>::new();
    let fwd = planner.plan_fft_forward(n);
    let inv = planner.plan_fft_inverse(n);
    let mut fa: Vec<Complex64> = a.iter().map(|&x| Complex64::new(x, 0.0)).collect();
    fa.resize(n, Complex64::new(0.0, 0.0));
    let mut fb: Vec<Complex64> = b.iter().map(|&x| Complex64::new(x, 0.0)).collect();
    fb.resize(n, Complex64::new(0.0, 0.0));
    fwd.process(&mut fa);
    fwd.process(&mut fb);
    let mut p: Vec<Complex64> = fa.iter().zip(&fb).map(|(x, y)| x.conj() * y).collect();
    inv.process(&mut p);
    (0..=b.len() - a.len())
        .map(|k| p[k].re / n as f64)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xcorr_finds_a_shift() {
        let b: Vec<f64> = (0..500).map(|k| ((k * 7919) % 101) as f64 - 50.0).collect();
        let a = b[123..323].to_vec();
        let r = xcorr(&a, &b);
        let best = (0..r.len()).max_by(|&i, &j| r[i].total_cmp(&r[j])).unwrap();
        assert_eq!(best, 123);
    }

    #[test]
    fn gaps_are_bridged_up_to_max_gap_and_marked_beyond() {
        // 100 Hz, a NaN stretch of 0.03 s and a gap of 1 s in time
        let mut t: Vec<f64> = (0..300).map(|k| k as f64 / 100.0).collect();
        t.extend((400..600).map(|k| k as f64 / 100.0));
        let mut v: Vec<f64> = t.iter().map(|t| t * 2.0).collect();
        v[50] = f64::NAN;
        v[51] = f64::NAN;
        let s = Series { t, v };
        let g = grid(
            "r",
            "c",
            &s,
            Grid {
                t0: 0.0,
                fs: 100.0,
                n: 600,
            },
            0.05,
            false,
        )
        .unwrap();
        assert!(g.ok[50] && (g.v[50] - 1.0).abs() < 1e-9);
        assert!(!g.ok[350] && g.ok[299] && g.ok[400]);
        assert_eq!(g.dropouts, vec![[2.99, 4.0]]);
        let all = grid(
            "r",
            "c",
            &s,
            Grid {
                t0: 0.0,
                fs: 100.0,
                n: 600,
            },
            0.05,
            true,
        )
        .unwrap();
        assert!(all.ok[350] && (all.v[350] - 7.0).abs() < 1e-9);
    }

    #[test]
    fn smoothing_keeps_a_line() {
        let x: Vec<f64> = (0..50).map(|k| k as f64).collect();
        let y = smooth(&x, 5);
        assert!((y[20] - 20.0).abs() < 1e-12);
    }
}
