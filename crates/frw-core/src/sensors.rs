//! Virtual sensors: what an instrument mounted where it really is would read from the
//! model, in its own unit.
//!
//! Readings in SI (small angles, as the model; x is m ahead of the hull's centre of mass,
//! z up, pitch nose-up positive, `docs/model.md`):
//! - **vertical accelerometer at hull point x**: `body_acc + x·pitch_acc`, plus g
//!   (9.80665 m/s²) when it includes gravity (a resting accelerometer reads +1 g);
//! - **seat**: the same at the seat's x (default `comfort.seat_x`);
//! - **longitudinal accelerometer**: the travel's acceleration dv/dt, plus g·θ when it
//!   includes gravity (a forward axis tilted nose-up by θ sees g·sin θ of gravity);
//! - **pitch-rate gyro** `pitch_rate`, **inclinometer** `pitch`;
//! - **suspension potentiometer at station i** `defl_i` (compression positive), **wheel
//!   load cell** `load_i` (N), or any dictionary channel by name.
//!
//! A reading in unit u is `SI / scale(u)`; a measured value becomes SI as
//! `scale·(raw − offset)`, with `offset` in the raw unit (the logger's zero).

use serde::{Deserialize, Serialize};

use crate::channels::{self, Channels, Sample};
use crate::error::{Error, Result};
use crate::travel::Travel;
use crate::vehicle::STATIONS;

/// Standard gravity (m/s²).
pub const G: f64 = 9.80665;

/// What a sensor measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// Vertical accelerometer on the hull at `x`.
    VerticalAcc,
    /// Vertical accelerometer at the seat (`x`, default `comfort.seat_x`).
    Seat,
    /// Longitudinal accelerometer on the hull.
    LongitudinalAcc,
    /// Pitch-rate gyro.
    PitchRate,
    /// Pitch inclinometer.
    Pitch,
    /// Suspension potentiometer at `station`.
    Deflection,
    /// Wheel-load cell at `station`.
    WheelLoad,
    /// A dictionary channel, by `channel`.
    Channel,
}

/// Physical quantities, for unit checks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// m/s².
    Acceleration,
    /// m.
    Length,
    /// rad.
    Angle,
    /// rad/s.
    AngularRate,
    /// N.
    Force,
    /// m/s.
    Speed,
    /// rad/s².
    AngularAcceleration,
    /// 1 (contact flags).
    Ratio,
}

impl Quantity {
    /// The SI unit.
    pub fn si(self) -> &'static str {
        match self {
            Quantity::Acceleration => "m/s^2",
            Quantity::Length => "m",
            Quantity::Angle => "rad",
            Quantity::AngularRate => "rad/s",
            Quantity::Force => "N",
            Quantity::Speed => "m/s",
            Quantity::AngularAcceleration => "rad/s^2",
            Quantity::Ratio => "1",
        }
    }

    fn of_si(unit: &str) -> Quantity {
        match unit {
            "m/s^2" => Quantity::Acceleration,
            "m" => Quantity::Length,
            "rad" => Quantity::Angle,
            "rad/s" => Quantity::AngularRate,
            "N" => Quantity::Force,
            "m/s" => Quantity::Speed,
            "rad/s^2" => Quantity::AngularAcceleration,
            _ => Quantity::Ratio,
        }
    }
}

/// Units frw converts: (name, quantity, SI per unit).
pub const UNITS: [(&str, Quantity, f64); 17] = [
    ("m/s^2", Quantity::Acceleration, 1.0),
    ("m/s²", Quantity::Acceleration, 1.0),
    ("g", Quantity::Acceleration, G),
    ("m", Quantity::Length, 1.0),
    ("mm", Quantity::Length, 1e-3),
    ("cm", Quantity::Length, 1e-2),
    ("rad", Quantity::Angle, 1.0),
    ("deg", Quantity::Angle, std::f64::consts::PI / 180.0),
    ("rad/s", Quantity::AngularRate, 1.0),
    ("deg/s", Quantity::AngularRate, std::f64::consts::PI / 180.0),
    ("N", Quantity::Force, 1.0),
    ("kN", Quantity::Force, 1e3),
    ("m/s", Quantity::Speed, 1.0),
    ("km/h", Quantity::Speed, 1.0 / 3.6),
    ("rad/s^2", Quantity::AngularAcceleration, 1.0),
    (
        "deg/s^2",
        Quantity::AngularAcceleration,
        std::f64::consts::PI / 180.0,
    ),
    ("1", Quantity::Ratio, 1.0),
];

/// The quantity and SI factor of unit `name`, or an error listing the known units.
pub fn unit(name: &str, key: &str) -> Result<(Quantity, f64)> {
    UNITS
        .iter()
        .find(|u| u.0 == name)
        .map(|u| (u.1, u.2))
        .ok_or_else(|| {
            let known: Vec<&str> = UNITS.iter().map(|u| u.0).collect();
            Error::param(
                key,
                name,
                "is not a unit frw knows",
                &format!(
                    "use one of {}, or give scale (SI per raw unit)",
                    known.join(", ")
                ),
            )
        })
}

/// One `[[sensors]]` entry as written (a scenario's, or a measurement description's).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// Channel name in logs and reports (letters, digits, `_`).
    pub name: String,
    /// What it measures.
    pub kind: Kind,
    /// Hull point (m ahead of the centre of mass): `vertical_acc` (required), `seat`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x: Option<f64>,
    /// Station 1–5: `deflection`, `wheel_load`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub station: Option<usize>,
    /// Dictionary channel: `channel`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub channel: Option<String>,
    /// Whether an accelerometer's reading includes gravity (default false).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub gravity: bool,
    /// The reading's unit (default the SI unit of its quantity).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unit: Option<String>,
    /// SI per raw unit, instead of `unit`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<f64>,
    /// Raw reading at zero (raw unit), default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset: Option<f64>,
    /// Measurement descriptions only: the file's column, or MCAP `topic.field`
    /// (`/imu.linear_acceleration.z`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub column: Option<String>,
    /// The sensor's noise as an rms in its unit (raw unit), over the analysed band: the
    /// diagnosis's noise floor for the channel (`frw_diagnosis::diagnose::residual`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<f64>,
    /// The sensor's noise as a white density (raw unit per √Hz), instead of `noise`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise_density: Option<f64>,
}

/// What a checked sensor reads.
#[derive(Debug, Clone, PartialEq)]
pub enum Reads {
    /// Vertical acceleration at hull point x (m).
    Vertical {
        /// Hull point (m ahead of the centre of mass).
        x: f64,
    },
    /// Longitudinal acceleration.
    Longitudinal,
    /// A dictionary channel.
    Channel(&'static str),
}

/// A checked virtual sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensor {
    /// Its name.
    pub name: String,
    /// Its kind as given.
    pub kind: Kind,
    /// What it reads.
    pub reads: Reads,
    /// Gravity included (accelerometers).
    pub gravity: bool,
    /// SI per raw unit.
    pub scale: f64,
    /// Raw zero.
    pub offset: f64,
    /// The raw unit's name.
    pub unit: String,
    /// The sensor noise given in the description (SI), if any.
    pub noise: Option<Noise>,
}

/// A sensor's noise as given in a measurement description, in SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Noise {
    /// An rms over the analysed band (SI unit).
    Rms(f64),
    /// A white density (SI unit per √Hz).
    Density(f64),
}

impl Noise {
    /// Its variance over a band of `bandwidth` Hz (SI unit²).
    pub fn variance(self, bandwidth: f64) -> f64 {
        match self {
            Noise::Rms(r) => r * r,
            Noise::Density(d) => d * d * bandwidth,
        }
    }
}

impl SensorSpec {
    /// An entry of `kind` named `name`, every other key unset.
    pub fn new(name: &str, kind: Kind) -> Self {
        SensorSpec {
            name: name.to_string(),
            kind,
            x: None,
            station: None,
            channel: None,
            gravity: false,
            unit: None,
            scale: None,
            offset: None,
            column: None,
            noise: None,
            noise_density: None,
        }
    }

    /// Checks the entry (`key`, e.g. `sensors[2]`, names it in messages); `seat_x` is the
    /// seat's default position (m).
    pub fn resolve(&self, key: &str, seat_x: f64) -> Result<Sensor> {
        let k = |f: &str| format!("{key}.{f}");
        if self.name.is_empty()
            || !self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_')
            || self.name.starts_with(|c: char| c.is_ascii_digit())
        {
            return Err(Error::param(
                &k("name"),
                &self.name,
                "must be letters, digits and _, not starting with a digit",
                "e.g. name = \"acc_seat_z\"",
            ));
        }
        let need = |what: &str, v: Option<()>| -> Result<()> {
            v.ok_or_else(|| {
                Error::param(
                    &k(what),
                    "missing",
                    &format!("kind = \"{}\" needs it", kind_name(self.kind)),
                    match what {
                        "x" => "give the hull point in m ahead of the centre of mass",
                        "station" => "give the station, 1 (front) to 5 (rear)",
                        _ => "give a dictionary channel, e.g. wheel_acc_1",
                    },
                )
            })
        };
        let refuse = |what: &str, present: bool| -> Result<()> {
            if present {
                return Err(Error::param(
                    &k(what),
                    "given",
                    &format!("does not apply to kind = \"{}\"", kind_name(self.kind)),
                    "remove it",
                ));
            }
            Ok(())
        };
        let station = |s: Option<usize>| -> Result<usize> {
            need("station", s.map(|_| ()))?;
            let s = s.expect("checked");
            if !(1..=STATIONS).contains(&s) {
                return Err(Error::param(
                    &k("station"),
                    s,
                    "is not a station",
                    "give 1 (front) to 5 (rear)",
                ));
            }
            Ok(s)
        };
        let dict = |stem: &str, s: usize| -> &'static str {
            let n = format!("{stem}_{s}");
            channels::NAMES
                .iter()
                .find(|c| **c == n)
                .copied()
                .expect("dictionary")
        };
        let is_acc = matches!(
            self.kind,
            Kind::VerticalAcc | Kind::Seat | Kind::LongitudinalAcc
        );
        refuse("gravity", self.gravity && !is_acc)?;
        refuse(
            "x",
            self.x.is_some() && !matches!(self.kind, Kind::VerticalAcc | Kind::Seat),
        )?;
        refuse(
            "station",
            self.station.is_some() && !matches!(self.kind, Kind::Deflection | Kind::WheelLoad),
        )?;
        refuse(
            "channel",
            self.channel.is_some() && self.kind != Kind::Channel,
        )?;
        let reads = match self.kind {
            Kind::VerticalAcc => {
                need("x", self.x.map(|_| ()))?;
                Reads::Vertical {
                    x: self.x.expect("checked"),
                }
            }
            Kind::Seat => Reads::Vertical {
                x: self.x.unwrap_or(seat_x),
            },
            Kind::LongitudinalAcc => Reads::Longitudinal,
            Kind::PitchRate => Reads::Channel("pitch_rate"),
            Kind::Pitch => Reads::Channel("pitch"),
            Kind::Deflection => Reads::Channel(dict("defl", station(self.station)?)),
            Kind::WheelLoad => Reads::Channel(dict("load", station(self.station)?)),
            Kind::Channel => {
                need("channel", self.channel.as_ref().map(|_| ()))?;
                let c = self.channel.as_deref().expect("checked");
                let found = channels::NAMES
                    .iter()
                    .find(|n| **n == c && **n != "t")
                    .copied();
                Reads::Channel(found.ok_or_else(|| {
                    let hint = channels::nearest(c, channels::NAMES.iter().copied())
                        .map_or("see docs/model.md's channel dictionary".to_string(), |n| {
                            format!("did you mean `{n}`?")
                        });
                    Error::param(&k("channel"), c, "is not a dictionary channel", &hint)
                })?)
            }
        };
        if let Reads::Vertical { x } = reads
            && !x.is_finite()
        {
            return Err(Error::param(&k("x"), x, "must be finite", "give it in m"));
        }
        let quantity = match reads {
            Reads::Vertical { .. } | Reads::Longitudinal => Quantity::Acceleration,
            Reads::Channel(c) => Quantity::of_si(channels::unit(c)),
        };
        let (scale, unit_name) = match (&self.unit, self.scale) {
            (Some(_), Some(_)) => {
                return Err(Error::param(
                    &k("scale"),
                    self.scale.expect("given"),
                    "given with unit",
                    "give unit or scale, not both",
                ));
            }
            (Some(u), None) => {
                let (q, f) = unit(u, &k("unit"))?;
                if q != quantity {
                    let likely: Vec<&str> = UNITS
                        .iter()
                        .filter(|u| u.1 == quantity)
                        .map(|u| u.0)
                        .collect();
                    return Err(Error::param(
                        &k("unit"),
                        u,
                        &format!(
                            "is not a unit of {} (what kind = \"{}\" measures)",
                            quantity.si(),
                            kind_name(self.kind)
                        ),
                        &format!("use one of {}", likely.join(", ")),
                    ));
                }
                (f, u.clone())
            }
            (None, Some(s)) => {
                if !(s.is_finite() && s != 0.0) {
                    return Err(Error::param(
                        &k("scale"),
                        s,
                        "must be finite and non-zero",
                        "give SI units per raw unit",
                    ));
                }
                (s, format!("{} / {s}", quantity.si()))
            }
            (None, None) => (1.0, quantity.si().to_string()),
        };
        let offset = self.offset.unwrap_or(0.0);
        if !offset.is_finite() {
            return Err(Error::param(
                &k("offset"),
                offset,
                "must be finite",
                "give the raw zero",
            ));
        }
        let positive = |key: &str, v: Option<f64>| -> Result<Option<f64>> {
            match v {
                Some(x) if !(x > 0.0 && x.is_finite()) => Err(Error::param(
                    &k(key),
                    x,
                    "must be a positive noise level",
                    "give the sensor's noise in its own unit (rms), or leave it out",
                )),
                _ => Ok(v),
            }
        };
        let noise = match (
            positive("noise", self.noise)?,
            positive("noise_density", self.noise_density)?,
        ) {
            (Some(_), Some(_)) => {
                return Err(Error::param(
                    &k("noise_density"),
                    "given",
                    "with noise: give one of them",
                    "keep noise (an rms over the analysed band) or noise_density (per √Hz)",
                ));
            }
            (Some(r), None) => Some(Noise::Rms(r * scale.abs())),
            (None, Some(d)) => Some(Noise::Density(d * scale.abs())),
            (None, None) => None,
        };
        Ok(Sensor {
            name: self.name.clone(),
            kind: self.kind,
            reads,
            gravity: self.gravity,
            scale,
            offset,
            unit: unit_name,
            noise,
        })
    }
}

/// The TOML name of a kind.
pub(crate) fn kind_name(k: Kind) -> &'static str {
    match k {
        Kind::VerticalAcc => "vertical_acc",
        Kind::Seat => "seat",
        Kind::LongitudinalAcc => "longitudinal_acc",
        Kind::PitchRate => "pitch_rate",
        Kind::Pitch => "pitch",
        Kind::Deflection => "deflection",
        Kind::WheelLoad => "wheel_load",
        Kind::Channel => "channel",
    }
}

/// Checks a list of entries, refusing repeated names.
pub fn resolve_all(specs: &[SensorSpec], seat_x: f64) -> Result<Vec<Sensor>> {
    let mut out: Vec<Sensor> = Vec::with_capacity(specs.len());
    for (i, s) in specs.iter().enumerate() {
        let sensor = s.resolve(&format!("sensors[{i}]"), seat_x)?;
        if out.iter().any(|o| o.name == sensor.name) {
            return Err(Error::param(
                &format!("sensors[{i}].name"),
                &sensor.name,
                "is used by an earlier sensor",
                "give every sensor its own name",
            ));
        }
        out.push(sensor);
    }
    Ok(out)
}

impl Sensor {
    /// A sensor reading dictionary channel `name` in SI (the ideal layout).
    pub fn dictionary(name: &'static str) -> Sensor {
        Sensor {
            name: name.to_string(),
            kind: Kind::Channel,
            reads: Reads::Channel(name),
            gravity: false,
            scale: 1.0,
            offset: 0.0,
            unit: channels::unit(name).to_string(),
            noise: None,
        }
    }

    /// The dictionary channel it reads, or `body_acc` for an accelerometer on the hull:
    /// the family that sets its physical group in the diagnosis's weights.
    pub fn family(&self) -> &'static str {
        match self.reads {
            Reads::Channel(c) => c,
            _ => "body_acc",
        }
    }

    /// The station it sits at (1–5), or 0 for the hull.
    pub fn station(&self) -> usize {
        match self.reads {
            Reads::Channel(c) => c
                .rsplit('_')
                .next()
                .and_then(|d| d.parse().ok())
                .filter(|s| (1..=STATIONS).contains(s))
                .unwrap_or(0),
            _ => 0,
        }
    }

    /// Reading in SI from one sample.
    #[inline]
    pub(crate) fn si_of(&self, s: &Sample) -> f64 {
        match self.reads {
            Reads::Vertical { x } => {
                s.body[2] + x * s.pitch[2] + if self.gravity { G } else { 0.0 }
            }
            Reads::Longitudinal => s.travel[2] + if self.gravity { G * s.pitch[0] } else { 0.0 },
            Reads::Channel(c) => s.values()[channels::index(c).expect("dictionary")],
        }
    }

    /// Reading in its own unit from one sample.
    #[inline]
    pub fn raw_of(&self, s: &Sample) -> f64 {
        self.si_of(s) / self.scale + self.offset
    }

    /// A raw measured value in SI.
    #[inline]
    pub fn to_si(&self, raw: f64) -> f64 {
        self.scale * (raw - self.offset)
    }

    /// The dictionary channels [`Sensor::si_over`] reads.
    pub fn columns(&self) -> &[&'static str] {
        match &self.reads {
            Reads::Vertical { .. } => &["body_acc", "pitch_acc"],
            Reads::Longitudinal => &["t", "pitch"],
            Reads::Channel(c) => std::slice::from_ref(c),
        }
    }

    /// The SI reading over a collected run `ch` driven with `travel` (time from `ch`'s
    /// `t`).
    pub fn si_over(&self, ch: &Channels, travel: &Travel) -> Vec<f64> {
        let get = |n: &str| ch.get(n).expect("dictionary");
        match self.reads {
            Reads::Vertical { x } => {
                let g = if self.gravity { G } else { 0.0 };
                get("body_acc")
                    .iter()
                    .zip(get("pitch_acc"))
                    .map(|(a, p)| a + x * p + g)
                    .collect()
            }
            Reads::Longitudinal => get("t")
                .iter()
                .zip(get("pitch"))
                .map(|(&t, th)| travel.at(t).2 + if self.gravity { G * th } else { 0.0 })
                .collect(),
            Reads::Channel(c) => get(c).to_vec(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(kind: Kind) -> SensorSpec {
        SensorSpec::new("s", kind)
    }

    #[test]
    fn a_hull_accelerometer_reads_the_rigid_body_at_its_point() {
        let mut s = Sample::default();
        s.body[2] = 1.0;
        s.pitch = [0.01, 0.0, 2.0];
        s.travel = [0.0, 10.0, 0.5];
        let mut sp = spec(Kind::VerticalAcc);
        sp.x = Some(-1.5);
        sp.gravity = true;
        sp.unit = Some("g".into());
        let v = sp.resolve("sensors[0]", 0.5).unwrap();
        assert!((v.si_of(&s) - (1.0 - 3.0 + G)).abs() < 1e-12);
        assert!((v.raw_of(&s) - (1.0 - 3.0 + G) / G).abs() < 1e-12);
        assert!((v.to_si(v.raw_of(&s)) - v.si_of(&s)).abs() < 1e-12);
        let mut lo = spec(Kind::LongitudinalAcc);
        lo.gravity = true;
        let l = lo.resolve("sensors[1]", 0.5).unwrap();
        assert!((l.si_of(&s) - (0.5 + G * 0.01)).abs() < 1e-12);
        let mut pot = spec(Kind::Deflection);
        pot.station = Some(3);
        pot.unit = Some("mm".into());
        pot.offset = Some(2.0);
        s.defl[2] = 0.004;
        let p = pot.resolve("sensors[2]", 0.5).unwrap();
        assert!((p.raw_of(&s) - 6.0).abs() < 1e-12);
        assert_eq!(p.station(), 3);
    }

    #[test]
    fn bad_sensors_are_refused_by_key() {
        let e = |s: SensorSpec| s.resolve("sensors[4]", 0.5).unwrap_err().to_string();
        let mut s = spec(Kind::VerticalAcc);
        assert!(e(s.clone()).contains("sensors[4].x"));
        s.x = Some(0.0);
        s.unit = Some("mm".into());
        let m = e(s.clone());
        assert!(
            m.contains("sensors[4].unit") && m.contains("m/s^2, m/s², g"),
            "{m}"
        );
        s.unit = Some("furlong".into());
        assert!(e(s.clone()).contains("not a unit frw knows"));
        let mut d = spec(Kind::Deflection);
        d.station = Some(7);
        assert!(e(d.clone()).contains("sensors[4].station"));
        d.station = Some(1);
        d.gravity = true;
        assert!(e(d).contains("sensors[4].gravity"));
        let mut c = spec(Kind::Channel);
        c.channel = Some("wheel_acc1".into());
        assert!(e(c).contains("did you mean `wheel_acc_1`"));
        let mut n = spec(Kind::PitchRate);
        n.name = "seat z".into();
        assert!(e(n).contains("sensors[4].name"));
    }
}
