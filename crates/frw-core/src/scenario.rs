//! A run's full description, as read from a scenario file (TOML in the front ends).
//!
//! Every field has a documented default (Table 2 and the paper's set-up); unknown keys are
//! rejected at parse time by `deny_unknown_fields`, and non-physical values by
//! [`Scenario::validate`], which names the offending key.

use serde::{Deserialize, Serialize};

use crate::effects::Effects;
use crate::error::{Error, Result, require_positive};
use crate::road::{DEFAULT_CUTOFF, Method, Obstacle, RoadClass, RoadSpec};
use crate::travel::{Speed, Travel};
use crate::vehicle::{Mode, Model, VehicleParams};
use crate::wheel::{Contact, PAPER_K, PAPER_K1, PAPER_K2, WheelLaw};

/// Name of a wheel stiffness law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum LawKind {
    /// F = K·δ.
    Linear,
    /// F = k1·δ + k2·δ|δ|.
    #[default]
    Quadratic,
}

/// `[wheel]`: the road-wheel law and contact.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct WheelSection {
    /// `linear` or `quadratic` (default).
    pub law: LawKind,
    /// Linear stiffness K (N/m), default 1.22e6; only with `law = "linear"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k: Option<f64>,
    /// Quadratic k1 (N/m), default 2.01e5; only with `law = "quadratic"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k1: Option<f64>,
    /// Quadratic k2 (N/m²), default 3.47e7; only with `law = "quadratic"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k2: Option<f64>,
    /// `bilateral` or `unilateral`; default from the mode (paper: bilateral, physical: unilateral).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact: Option<Contact>,
}

impl WheelSection {
    /// The stiffness law, refusing coefficients that belong to the other law.
    pub fn law(&self) -> Result<WheelLaw> {
        match self.law {
            LawKind::Linear => {
                if let Some((key, v)) = [("wheel.k1", self.k1), ("wheel.k2", self.k2)]
                    .into_iter()
                    .find_map(|(k, v)| v.map(|v| (k, v)))
                {
                    return Err(Error::param(
                        key,
                        v,
                        "applies to law = \"quadratic\" only",
                        "remove it, or set wheel.law = \"quadratic\"",
                    ));
                }
                Ok(WheelLaw::Linear {
                    k: self.k.unwrap_or(PAPER_K),
                })
            }
            LawKind::Quadratic => {
                if let Some(v) = self.k {
                    return Err(Error::param(
                        "wheel.k",
                        v,
                        "applies to law = \"linear\" only",
                        "use wheel.k1 and wheel.k2, or set wheel.law = \"linear\"",
                    ));
                }
                Ok(WheelLaw::Quadratic {
                    k1: self.k1.unwrap_or(PAPER_K1),
                    k2: self.k2.unwrap_or(PAPER_K2),
                })
            }
        }
    }
}

/// `[road]`: the synthetic road, or a measured profile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RoadSection {
    /// ISO 8608 class A–H (default D, the paper's).
    pub class: RoadClass,
    /// `fwn` (filtered white noise, default) or `harmonic`.
    pub method: Method,
    /// ChaCha20 seed (default 1).
    pub seed: u64,
    /// Sample spacing (m), default 0.025.
    pub dx: f64,
    /// Lower cut-off n_c (cycles/m), default 0.011.
    pub cutoff: f64,
    /// Raised-cosine fade-in (m) ahead of the front station's start, default 10; 0 disables it.
    pub lead_in: f64,
    /// A measured profile: CSV with columns `x, z` (m), path relative to the scenario file.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub profile: Option<String>,
    /// No random roughness: a level course (the shock test course, with obstacles).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub flat: bool,
    /// Discrete obstacles added to the profile (`[[road.obstacles]]`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<Obstacle>,
}

impl Default for RoadSection {
    fn default() -> Self {
        RoadSection {
            class: RoadClass::D,
            method: Method::Fwn,
            seed: 1,
            dx: 0.025,
            cutoff: DEFAULT_CUTOFF,
            lead_in: 10.0,
            profile: None,
            flat: false,
            obstacles: vec![],
        }
    }
}

impl RoadSection {
    /// The synthetic road this section describes.
    pub fn spec(&self) -> RoadSpec {
        RoadSpec {
            gd_n0: self.class.gd_n0(),
            method: self.method,
            seed: self.seed,
            dx: self.dx,
            cutoff: self.cutoff,
        }
    }
}

/// `[run]`: speed, duration and time stepping.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunSection {
    /// Vehicle speed: a number (m/s, default 10), a profile `{ t = [...], v = [...] }`
    /// (s, m/s, linear between knots), or `{ file = "speed.csv" }` (columns `t, v`);
    /// the road is read by travelled distance ([`crate::travel`]).
    pub speed: Speed,
    /// Simulated time (s), default 30.
    pub duration: f64,
    /// RK4 step (s), default 5e-4.
    pub dt: f64,
    /// Output sample rate (Hz), default 200; 1/dt must be a whole multiple of it.
    pub output_rate: f64,
}

impl Default for RunSection {
    fn default() -> Self {
        RunSection {
            speed: Speed::Constant(10.0),
            duration: 30.0,
            dt: 5e-4,
            output_rate: 200.0,
        }
    }
}

/// `[comfort]`: where ride comfort is evaluated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ComfortSection {
    /// Seat position along the hull (m from the centre of mass, positive ahead), default 0.5.
    pub seat_x: f64,
    /// How the absorbed-power filter is made digital: `exact` (the analogue K(f) at every
    /// sample rate, default) or `bilinear` (Project Chrono's discretisation).
    pub absorbed_power_filter: crate::comfort::PowerFilter,
}

impl Default for ComfortSection {
    fn default() -> Self {
        ComfortSection {
            seat_x: 0.5,
            absorbed_power_filter: crate::comfort::PowerFilter::Exact,
        }
    }
}

/// A complete scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// Optional name shown in reports.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// `paper` or `physical` (default).
    pub mode: Mode,
    /// Vehicle parameters.
    pub vehicle: VehicleParams,
    /// Road-wheel law and contact.
    pub wheel: WheelSection,
    /// Road.
    pub road: RoadSection,
    /// Time stepping.
    pub run: RunSection,
    /// Comfort evaluation.
    pub comfort: ComfortSection,
    /// Mechanisms beyond the paper's model, all off by default.
    #[serde(skip_serializing_if = "Effects::is_none")]
    pub effects: Effects,
    /// Virtual sensors (`[[sensors]]`): instruments where they really are, logged as
    /// channels of their own names in their own units ([`crate::sensors`]).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub sensors: Vec<crate::sensors::SensorSpec>,
}

impl Scenario {
    /// The contact model in force (explicit, or the mode's default).
    pub fn contact(&self) -> Contact {
        self.wheel.contact.unwrap_or(self.mode.default_contact())
    }

    /// Output decimation: integration steps per output sample.
    pub fn decimation(&self) -> Result<u64> {
        let ratio = 1.0 / (self.run.dt * self.run.output_rate);
        let d = ratio.round();
        if d < 1.0 || (ratio - d).abs() > 1e-6 * d {
            return Err(Error::param(
                "run.output_rate",
                self.run.output_rate,
                &format!(
                    "1/dt = {} Hz is not a whole multiple of it",
                    1.0 / self.run.dt
                ),
                "choose output_rate so that 1/(dt*output_rate) is an integer, e.g. 200 Hz with dt = 5e-4 s",
            ));
        }
        Ok(d as u64)
    }

    /// The run's travel along the course, checked to cover `run.duration`.
    pub fn travel(&self) -> Result<Travel> {
        let tr = self.run.speed.travel("run.speed")?;
        tr.covers(self.run.duration, "run.speed")?;
        Ok(tr)
    }

    /// Distance the front station travels over the run (m).
    pub fn distance(&self) -> Result<f64> {
        Ok(self.travel()?.distance(self.run.duration))
    }

    /// Number of integration steps.
    pub fn steps(&self) -> u64 {
        (self.run.duration / self.run.dt).round() as u64
    }

    /// Rejects non-physical or inconsistent values, naming the key.
    pub fn validate(&self) -> Result<()> {
        self.vehicle.validate()?;
        self.wheel.law()?.validate("wheel")?;
        require_positive("run.duration", self.run.duration)?;
        self.travel()?;
        require_positive("run.dt", self.run.dt)?;
        require_positive("run.output_rate", self.run.output_rate)?;
        if self.run.dt > self.run.duration {
            return Err(Error::param(
                "run.dt",
                self.run.dt,
                "longer than run.duration",
                "use a step of about 5e-4 s",
            ));
        }
        self.decimation()?;
        self.effects.validate()?;
        if self.steps() > 2_000_000_000 {
            return Err(Error::param(
                "run.duration",
                self.run.duration,
                "needs more than 2e9 steps",
                "shorten the run or enlarge run.dt",
            ));
        }
        for (k, o) in self.road.obstacles.iter().enumerate() {
            o.validate(k)?;
        }
        if !self.road.obstacles.is_empty() && self.run.output_rate < 500.0 {
            return Err(Error::param(
                "run.output_rate",
                self.run.output_rate,
                "the shock criterion over road.obstacles low-passes at 75 and 30 Hz (bilinear, as Chrono does), which needs 500 Hz or more",
                "set run.output_rate = 1000 (and run.dt to a divisor, e.g. 0.0005)",
            ));
        }
        if self.road.profile.is_none() {
            self.road.spec().validate()?;
        }
        if !(self.road.lead_in.is_finite() && self.road.lead_in >= 0.0) {
            return Err(Error::param(
                "road.lead_in",
                self.road.lead_in,
                "must be finite and >= 0",
                "use 10 m, or 0 to disable",
            ));
        }
        if !self.comfort.seat_x.is_finite() {
            return Err(Error::param(
                "comfort.seat_x",
                self.comfort.seat_x,
                "must be finite",
                "give the seat position in m",
            ));
        }
        self.virtual_sensors()?;
        if self.mode == Mode::Paper && self.wheel.contact == Some(Contact::Unilateral) {
            return Err(Error::param(
                "wheel.contact",
                "unilateral",
                "paper mode has no static preload, so unilateral contact would leave every wheel at the lift-off limit",
                "use mode = \"physical\" for unilateral contact",
            ));
        }
        Ok(())
    }

    /// The checked `[[sensors]]` (a scenario's sensors have no `column`: that belongs to
    /// measurement descriptions).
    pub(crate) fn virtual_sensors(&self) -> Result<Vec<crate::sensors::Sensor>> {
        if let Some(i) = self.sensors.iter().position(|s| s.column.is_some()) {
            return Err(Error::param(
                &format!("sensors[{i}].column"),
                "given",
                "a scenario's sensors are simulated, not read from a file",
                "remove it (columns belong in a measurement description)",
            ));
        }
        crate::sensors::resolve_all(&self.sensors, self.comfort.seat_x)
    }

    /// The compiled model (static equilibrium solved in physical mode).
    pub fn model(&self) -> Result<Model> {
        self.validate()?;
        Model::new(
            self.vehicle.clone(),
            self.wheel.law()?,
            self.contact(),
            self.mode,
        )?
        .with_effects(self.effects)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_table_2_in_physical_mode() {
        let s = Scenario::default();
        s.validate().unwrap();
        assert_eq!(s.mode, Mode::Physical);
        assert_eq!(s.contact(), Contact::Unilateral);
        assert_eq!(s.vehicle.hull_mass, 5109.0);
        assert_eq!(s.decimation().unwrap(), 10);
        assert_eq!(
            s.wheel.law().unwrap(),
            WheelLaw::Quadratic {
                k1: 2.01e5,
                k2: 3.47e7
            }
        );
    }

    #[test]
    fn misplaced_coefficients_and_rates_are_refused() {
        let s = Scenario {
            wheel: WheelSection {
                law: LawKind::Linear,
                k1: Some(1.0),
                ..Default::default()
            },
            ..Default::default()
        };
        assert!(s.validate().unwrap_err().to_string().contains("wheel.k1"));
        let s = Scenario {
            run: RunSection {
                output_rate: 300.0,
                ..Default::default()
            },
            ..Default::default()
        };
        assert!(
            s.validate()
                .unwrap_err()
                .to_string()
                .contains("run.output_rate")
        );
        let s = Scenario {
            run: RunSection {
                speed: Speed::Constant(0.0),
                ..Default::default()
            },
            ..Default::default()
        };
        assert!(s.validate().unwrap_err().to_string().contains("run.speed"));
        let s = Scenario {
            mode: Mode::Paper,
            wheel: WheelSection {
                contact: Some(Contact::Unilateral),
                ..Default::default()
            },
            ..Default::default()
        };
        assert!(
            s.validate()
                .unwrap_err()
                .to_string()
                .contains("wheel.contact")
        );
    }

    #[test]
    fn unknown_keys_are_rejected() {
        let e = serde_json::from_str::<Scenario>(r#"{"vehicle": {"hull_mas": 1.0}}"#).unwrap_err();
        assert!(e.to_string().contains("hull_mas"), "{e}");
    }
}
