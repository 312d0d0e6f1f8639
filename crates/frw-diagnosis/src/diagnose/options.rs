//! How the diagnosis runs: [`Options`], their defaults and their one validation, which
//! both front ends show as it is.

use serde::{Deserialize, Serialize};

use crate::diagnose::candidates::Effect;
use crate::diagnose::limits::Limits;
use crate::error::{Error, Result};

/// How the diagnosis runs (every field optional when read, over [`Options::default`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Options {
    /// Lowest 1/3-octave band centre (Hz).
    pub f_low: f64,
    /// Highest band centre (Hz); must stay below the Nyquist frequency. `None`: 50 Hz,
    /// or the highest band the data's sample rate allows.
    pub f_high: Option<f64>,
    /// Seconds left out at the start of each run (the invented road ahead of the front
    /// station and the start from rest).
    pub warmup: f64,
    /// Largest RK4 step of the fit simulations (s).
    pub dt_max: f64,
    /// Least relative held-out improvement that counts (0.10 = 10 %).
    pub threshold: f64,
    /// Road-coherent residual (fraction of a channel's measured variance) above which
    /// the channel's remaining gap is called unexplained.
    pub unexplained: f64,
    /// Bootstrap resamples for the confidence.
    pub bootstrap: usize,
    /// Held-out segments the bootstrap resamples.
    pub segments: usize,
    /// Seed of the bootstrap.
    pub seed: u64,
    /// Most effects combined.
    pub max_effects: usize,
    /// Fraction of a single run used for the fit when no held-out run is given.
    pub split: f64,
    /// Try only these candidates (all that apply when empty).
    pub only: Vec<Effect>,
    /// The limited speeds reported with a band ([`Limits`]).
    pub limits: Limits,
    /// Where the road under the vehicle comes from ([`RoadSource`]).
    pub road: RoadSource,
}

/// Where the diagnosis takes the road under the vehicle from.
/// (`Estimate` orders after `Measured`: of two asked for, the estimate wins.)
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoadSource {
    /// The run's road channel or course profile; estimated from the vehicle's own
    /// channels where the run has neither.
    #[default]
    Measured,
    /// Estimated from the vehicle's own channels even where the run has a road, which is
    /// then compared with the estimate ([`crate::diagnose::road_estimate`]).
    Estimate,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            f_low: 0.5,
            f_high: None,
            warmup: 3.0,
            dt_max: 2.5e-3,
            threshold: 0.10,
            unexplained: 0.02,
            bootstrap: 500,
            segments: 10,
            seed: 1,
            max_effects: 3,
            split: 0.6,
            only: vec![],
            limits: Limits::default(),
            road: RoadSource::default(),
        }
    }
}

impl Options {
    /// Checks every field's range.
    pub fn validate(&self) -> Result<()> {
        let bad = |key: &str, v: String, want: &str| {
            Err(Error::input(format!(
                "diagnosis option `{key}` = {v}: {want}"
            )))
        };
        if !(self.f_low > 0.0 && self.f_low.is_finite()) {
            return bad("f_low", self.f_low.to_string(), "give a band centre > 0 Hz");
        }
        if let Some(h) = self.f_high
            && !(h > self.f_low && h.is_finite())
        {
            return bad(
                "f_high",
                h.to_string(),
                &format!(
                    "the highest band centre must exceed f_low = {} Hz",
                    self.f_low
                ),
            );
        }
        if !(self.threshold > 0.0 && self.threshold < 1.0) {
            return bad(
                "threshold",
                self.threshold.to_string(),
                "a fraction between 0 and 1 (0.1 = 10 %)",
            );
        }
        if !(self.unexplained > 0.0 && self.unexplained < 1.0) {
            return bad(
                "unexplained",
                self.unexplained.to_string(),
                "a fraction of the variance between 0 and 1",
            );
        }
        if !(self.warmup >= 0.0 && self.warmup.is_finite()) {
            return bad("warmup", self.warmup.to_string(), "seconds, >= 0");
        }
        if !(self.dt_max > 0.0 && self.dt_max <= 0.01) {
            return bad(
                "dt_max",
                self.dt_max.to_string(),
                "a step in s, 0 < dt_max <= 0.01",
            );
        }
        if !(self.split > 0.1 && self.split < 0.9) {
            return bad(
                "split",
                self.split.to_string(),
                "a fraction between 0.1 and 0.9",
            );
        }
        if self.segments < 2 {
            return bad("segments", self.segments.to_string(), "at least 2");
        }
        if self.max_effects == 0 {
            return bad("max_effects", "0".into(), "at least 1");
        }
        self.limits.validate()
    }
}
