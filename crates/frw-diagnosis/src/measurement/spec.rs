//! The measurement description's schema and its one validator: the TOML keys of a ride
//! test (runs, sensors, speed source, course, time, alignment, dropouts) as types, and
//! [`MeasurementSpec::validate`], which refuses a description no diagnosis could use,
//! naming the key.

use frw_core::antialias::AntiAlias;
use serde::{Deserialize, Serialize};

use crate::diagnose::measured::Between;
use crate::error::{Error, Result};
use frw_core::sensors::{Quantity, Sensor, SensorSpec, resolve_all, unit};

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
    /// The profile's own noise, rms in the elevation's unit (optional): the course's
    /// error is then this, not one searched for in its spectrum (docs/diagnosis.md
    /// "Inputs measured as a ride test measures them").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<f64>,
    /// The profilometer's footprint along the road (m, optional): the length it
    /// averages the road over, so the profile resolves wavenumbers up to about
    /// 0.44/footprint cycles/m (its moving average's −3 dB point) and no finer.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub footprint: Option<f64>,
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

/// `[logger]`: what the data logger did between its sensors and its samples.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoggerSpec {
    /// The anti-alias filter of every channel: `"none"` (point samples),
    /// `"linear_phase"` (a digital FIR) or `{ kind = "butterworth" | "bessel", order,
    /// corner }` (an analog low-pass, corner in Hz). Left out: detected from the data.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub anti_alias: Option<AntiAliasSpec>,
}

/// A `[logger] anti_alias` as written: a name, or an analog filter's table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum AntiAliasSpec {
    /// `"none"` or `"linear_phase"`.
    Name(String),
    /// `{ kind, order, corner }`.
    Analog {
        /// `"butterworth"` or `"bessel"`.
        kind: String,
        /// Order, 1–10.
        order: usize,
        /// −3 dB corner (Hz).
        corner: f64,
    },
}

impl LoggerSpec {
    /// The filter described, checked, if one is.
    pub fn anti_alias(&self) -> Result<Option<AntiAlias>> {
        let key = "logger.anti_alias";
        let Some(a) = &self.anti_alias else {
            return Ok(None);
        };
        let hint = "write \"none\", \"linear_phase\" or { kind = \"butterworth\" | \"bessel\", order = 2..8, corner = Hz }";
        Ok(Some(match a {
            AntiAliasSpec::Name(n) if n == "none" => AntiAlias::None,
            AntiAliasSpec::Name(n) if n == "linear_phase" => AntiAlias::LinearPhase,
            AntiAliasSpec::Name(n) => {
                return Err(Error::param(key, n, "not a filter name", hint));
            }
            AntiAliasSpec::Analog {
                kind,
                order,
                corner,
            } => {
                if !(1..=10).contains(order) {
                    return Err(Error::param(
                        &format!("{key}.order"),
                        order,
                        "an analog filter's order is 1-10",
                        hint,
                    ));
                }
                if !(corner.is_finite() && *corner > 0.0) {
                    return Err(Error::param(
                        &format!("{key}.corner"),
                        corner,
                        "the corner must be a frequency > 0 (Hz)",
                        hint,
                    ));
                }
                let (order, corner) = (*order, *corner);
                match kind.as_str() {
                    "butterworth" => AntiAlias::Butterworth { order, corner },
                    "bessel" => AntiAlias::Bessel { order, corner },
                    _ => {
                        return Err(Error::param(
                            &format!("{key}.kind"),
                            kind,
                            "not an analog filter",
                            hint,
                        ));
                    }
                }
            }
        }))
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
    /// `road = "estimate"`: the road under each run estimated from the vehicle's own
    /// channels, the course only compared with it (as `frw diagnose --road estimate`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub road: Option<crate::diagnose::RoadSource>,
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
    /// The logger's filter.
    #[serde(default)]
    pub logger: LoggerSpec,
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
        if let Some(n) = self.course.noise
            && !(n >= 0.0 && n.is_finite())
        {
            return Err(Error::param(
                "course.noise",
                n,
                "must be a finite rms >= 0, in the elevation's unit",
                "e.g. 0.3 with z in mm, or leave it out to estimate it from the profile",
            ));
        }
        if let Some(l) = self.course.footprint
            && !(l > 0.0 && l.is_finite())
        {
            return Err(Error::param(
                "course.footprint",
                l,
                "must be a finite length > 0 m",
                "e.g. 0.1 for a 10 cm contact wheel or laser footprint, or leave it out",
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
                frw_core::error::require_positive("speed.value", v)?;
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
