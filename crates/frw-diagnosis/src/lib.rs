//! # frw-diagnosis
//!
//! The sim-to-real gap of frw's ride model: given a measured run and the model of the same
//! run, where the gap lies (channel, 1/3-octave band, time window), which unmodelled effect
//! causes it, and how far it shrinks once that effect is added — judged on a held-out run
//! the fit never saw. It holds four parts, on top of the model in `frw-core`:
//!
//! - [`diagnose`]: the diagnosis itself — the gap map, the recalibration, the candidates
//!   (the physical effects of [`frw_core::effects`] and the sensor explanations), the
//!   residual tests against a measured noise floor, the data-quality checks and the verdict;
//! - [`measurement`]: a ride test's logger files, sensors and course profile turned into
//!   the measured runs the diagnosis compares (alignment, resampling, the speed source);
//! - [`twin`]: `frw twin`, measured-like runs from a hidden truth, to check the diagnosis
//!   blind.
//! - [`plan`]: the next test — which test would tell the leading hypotheses of a
//!   diagnosis apart, each candidate ranked by simulation and the best rehearsed as a
//!   twin and diagnosed before it is recommended.
//!
//! Pure computation, like `frw-core`: files are read and written by `frw-io`.
//!
//! ```
//! use frw_diagnosis::{Effect, Hidden, MeasuredRun, Options, TwinOptions, VerdictKind, diagnose, make_case};
//! use frw_core::scenario::Scenario;
//!
//! // a measured-like pair of runs whose truth has nothing unmodelled in it
//! let nominal = Scenario::default();
//! let twin = TwinOptions { duration: 24.0, ..TwinOptions::default() };
//! let (_answer, [fit, holdout]) = make_case(&nominal, Hidden::None, 7, &twin).unwrap();
//! let fit = MeasuredRun::new("fit.csv", &fit.names, &fit.columns, None).unwrap();
//! let holdout = MeasuredRun::new("holdout.csv", &holdout.names, &holdout.columns, None).unwrap();
//! let only = Options { only: vec![Effect::named("bump_stop").unwrap()], ..Options::default() };
//! let d = diagnose(&nominal, fit, Some(holdout), &only).unwrap();
//! assert_eq!(d.verdict.kind, VerdictKind::None); // recalibration alone explains the run
//! ```

#![warn(missing_docs)]

pub mod diagnose;
pub mod error;
pub mod measurement;
pub mod plan;
pub mod twin;

pub use diagnose::candidates::Effect;
pub use diagnose::measured::MeasuredRun;
pub use diagnose::{Diagnosis, Options, VerdictKind, diagnose, diagnose_runs};
pub use error::{Error, Result};
pub use measurement::{MeasurementDiagnosis, MeasurementSpec, diagnose_measurement};
pub use twin::{Answer, Hidden, TwinOptions, make_case};
