//! The logger's anti-alias filter, where the measurement description does not give it.
//!
//! A logger's filter shapes every channel the same way, and a model compared through a
//! different one leaves a residual shared by every channel near the top of the band,
//! which reads as a missing mechanism. Where no filter is described (always in the ideal
//! layout), frw detects it from the data: the nominal model is simulated once on the
//! first fit run and once on the first held-out run at the outputs' fine rate, and each
//! simulation is sampled through
//! each candidate filter ([`CANDIDATES`]: a linear-phase FIR, point samples, Butterworth
//! and Bessel low-passes of orders 2–8 with corners at 0.2–0.4 of the logged rate), each
//! compared with the run with its own sensor priors. The candidate whose worse run fits
//! best is taken where it lowers each run's cost by at least [`DETECT_GAIN`] below the
//! linear-phase FIR, the diagnosis's default, and an analog one's corner, refined on each
//! run alone, comes out the same on both ([`detect`] says why both); the report says
//! what was assumed. A filter whose corner lies
//! far above the analysed band changes nothing there but a delay, so a run logged fast
//! enough ([`SKIP_OVER_BAND`]) keeps the default without a search.

use serde::Serialize;

use crate::diagnose::case::{Case, OVERSAMPLE};
use crate::diagnose::compare::{Held, compare};
use crate::error::Result;
use frw_core::antialias::AntiAlias;
use frw_core::channels::Channels;
use frw_core::scenario::Scenario;

/// Orders of the analog candidates.
const ORDERS: [usize; 4] = [2, 4, 6, 8];

/// Corners of the analog candidates, as shares of the logged rate.
const CORNERS: [f64; 3] = [0.2, 0.27, 0.35];

/// Least share of the linear-phase FIR's cost a detected filter must save.
pub const DETECT_GAIN: f64 = 0.05;

/// Steps of the corner's refinement either way, each a factor [`REFINE_RATIO`].
const REFINE_STEPS: i32 = 4;

/// Factor between refined corners.
const REFINE_RATIO: f64 = 1.07;

/// Largest factor between the corners refined on the two runs for one logger filter: a
/// road low-pass's would differ as the runs' speeds do (1.3–1.8 in a ride test).
pub const CORNER_AGREEMENT: f64 = 1.1;

/// A run whose lowest analog corner lies this many times above the analysed band's top
/// keeps the default filter: in the band such a filter is a delay.
pub const SKIP_OVER_BAND: f64 = 4.0;

/// How the diagnosis took the logger's filter.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoggerFilter {
    /// The filter the model's outputs went through.
    pub anti_alias: AntiAlias,
    /// `described`, `detected`, or `assumed` (the default, no search).
    pub source: &'static str,
    /// In words.
    pub description: String,
    /// The comparison's cost through it over the cost through the linear-phase FIR (1
    /// when described or assumed).
    pub cost_ratio: f64,
}

/// Every candidate filter for a run logged at `fs` (Hz), the linear-phase FIR first.
pub fn candidates(fs: f64, point: bool) -> Vec<AntiAlias> {
    let mut out = vec![AntiAlias::LinearPhase];
    if point {
        out.push(AntiAlias::None);
    }
    for order in ORDERS {
        for c in CORNERS {
            let corner = c * fs;
            out.push(AntiAlias::Butterworth { order, corner });
            out.push(AntiAlias::Bessel { order, corner });
        }
    }
    out
}

/// The filter of the logger of fit run `fit` and held-out run `hold`: as described,
/// else detected by the nominal model `sc` (module doc), with the simulations it took.
/// A filter is detected only where one fits both runs, at one corner: a logger's filter
/// has its corner in Hz at every speed, where a low-pass of the road (a contact patch
/// averaging it) has its corner in wavenumber, in Hz proportional to the speed, which
/// differs between the runs.
pub(crate) fn detect(fit: &Case, hold: &Case, sc: &Scenario) -> Result<(LoggerFilter, usize)> {
    let fs = fit.run.logged_fs;
    if let Some(a) = fit.run.anti_alias {
        return Ok((
            LoggerFilter {
                anti_alias: a,
                source: "described",
                description: a.describe(),
                cost_ratio: 1.0,
            },
            0,
        ));
    }
    let assumed = AntiAlias::LinearPhase;
    if CORNERS[0] * fs >= SKIP_OVER_BAND * fit.band.1 {
        return Ok((
            LoggerFilter {
                anti_alias: assumed,
                source: "assumed",
                description: format!(
                    "{} (logged at {fs:.0} Hz: any filter's corner lies far above the band)",
                    assumed.describe()
                ),
                cost_ratio: 1.0,
            },
            0,
        ));
    }
    let all = candidates(fs, !fit.run.resampled);
    let fine_fit = fit.simulate_fine(sc)?;
    let fine_hold = hold.simulate_fine(sc)?;
    // each candidate's cost on a run, the sensors' priors set through it (on one copy of
    // the case per call)
    let costs = |case: &Case, fine: &Channels, cands: &[AntiAlias]| -> Vec<f64> {
        let mut c = case.clone();
        cands
            .iter()
            .map(|a| {
                let sim = case.sampled(fine, OVERSAMPLE, a);
                c.set_priors(&sim);
                compare(&c, &sim, Held::Nothing).cost()
            })
            .collect()
    };
    // over the linear-phase FIR's, the first candidate
    let over = |v: Vec<f64>, base: f64| -> Vec<f64> { v.into_iter().map(|x| x / base).collect() };
    let best = |r: &[f64]| -> usize {
        r.iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .map(|(i, _)| i)
            .expect("candidates")
    };
    let (cf, ch) = (costs(fit, &fine_fit, &all), costs(hold, &fine_hold, &all));
    let (base_fit, base_hold) = (cf[0], ch[0]);
    let (rf, rh) = (over(cf, base_fit), over(ch, base_hold));
    let (a, b) = (best(&rf), best(&rh));
    // an analog filter's corner refined on each run alone: a logger's is the same on both
    // (a best corner at the refinement's edge is no corner found: `None`)
    let refined =
        |case: &Case, fine: &Channels, x: AntiAlias, base: f64| -> Option<(AntiAlias, f64)> {
            let near: Vec<AntiAlias> = (-REFINE_STEPS..=REFINE_STEPS)
                .map(|k| x.with_corner(x.corner().unwrap_or(0.0) * REFINE_RATIO.powi(k)))
                .collect();
            let r = over(costs(case, fine, &near), base);
            let i = best(&r);
            (i > 0 && i + 1 < near.len()).then_some((near[i], r[i]))
        };
    // the candidate whose worse run fits best: one logger's filter serves both runs, and
    // two orders of one kind at one corner can share the lead run by run (an order-7
    // Butterworth at 49 Hz was best as order 6 on one run and order 8 on the other)
    let joint = (0..all.len())
        .min_by(|&i, &j| rf[i].max(rh[i]).total_cmp(&rf[j].max(rh[j])))
        .expect("candidates");
    let (found, anti_alias, ratio) = match all[joint].corner() {
        Some(_) => match (
            refined(fit, &fine_fit, all[joint], base_fit),
            refined(hold, &fine_hold, all[joint], base_hold),
        ) {
            (Some((x, ra)), Some((y, rb))) => {
                let (cx, cy) = (x.corner().expect("analog"), y.corner().expect("analog"));
                let ok =
                    (cx / cy).ln().abs() <= CORNER_AGREEMENT.ln() && ra.max(rb) < 1.0 - DETECT_GAIN;
                (ok, x.with_corner((cx * cy).sqrt()), ra.max(rb))
            }
            _ => (false, assumed, 1.0),
        },
        None => {
            let r = rf[joint].max(rh[joint]);
            (r < 1.0 - DETECT_GAIN, all[joint], r)
        }
    };
    let (anti_alias, ratio) = if found {
        (anti_alias, ratio)
    } else {
        (assumed, 1.0)
    };
    let description = if found {
        format!(
            "{}: the model through it fits both runs at least {:.0} % better than through a linear-phase FIR",
            anti_alias.describe(),
            100.0 * (1.0 - ratio)
        )
    } else {
        format!(
            "{} (no other filter fits both runs, at one corner, {:.0} % better: the fit run's best {} ({:.0} %), the held-out run's {} ({:.0} %))",
            assumed.describe(),
            100.0 * DETECT_GAIN,
            all[a].describe(),
            100.0 * (1.0 - rf[a]),
            all[b].describe(),
            100.0 * (1.0 - rh[b])
        )
    };
    Ok((
        LoggerFilter {
            anti_alias,
            source: "detected",
            description,
            cost_ratio: ratio,
        },
        2,
    ))
}
