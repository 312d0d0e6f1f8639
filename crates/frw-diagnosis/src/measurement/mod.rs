//! A measurement description: real ride-test data as it comes off the logger, turned
//! into the measured runs the diagnosis compares (`diagnose::measured::MeasuredRun`).
//!
//! The description (TOML, read by frw-io) names the runs and their files, each sensor's
//! column, unit and mounting ([`frw_core::sensors`]), where the speed comes from, the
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
//! The description's keys and their validator are in `spec`; reading the runs onto one
//! grid in `prepare`; the alignment in `align`; this file drives the diagnosis over the
//! prepared runs (place, diagnose, place again, continue).

mod align;
mod prepare;
mod spec;

use std::sync::Arc;

use serde::Serialize;

use self::align::REALIGN_SPAN;
pub use self::align::align;
pub(crate) use self::prepare::prepare;
pub use self::prepare::{
    MAX_GRID_SAMPLES, OnGrid, Prepared, RawRun, RunPrep, Series, course_profile, on_grid,
};
pub use self::spec::{
    AlignMethod, AlignSpec, AntiAliasSpec, CourseSpec, DropoutSpec, Dropouts, LoggerSpec,
    MeasurementSpec, Role, RunSpec, SpeedKind, SpeedSpec, TimeSpec,
};
use crate::diagnose::compare::{FINE_DELAY, MAX_DELAY, median};
use crate::diagnose::fit::MAX_ITERATIONS;
pub use crate::diagnose::measured::Between;
use crate::diagnose::measured::{MeasuredRun, RoadInput};
use crate::diagnose::{Diagnosis, Options, diagnose_again, diagnose_runs, fit_for_placing};
use crate::error::Result;
use frw_core::road::Profile;
use frw_core::scenario::Scenario;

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
    // the description's `road = "estimate"` as the option's
    let opt = &Options {
        road: spec.road.unwrap_or(opt.road).max(opt.road),
        ..opt.clone()
    };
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
