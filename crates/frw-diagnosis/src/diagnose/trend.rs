//! Effects that change between runs: a library form that explains each run on its own,
//! with values that differ between the runs beyond their uncertainty.
//!
//! When the verdict would leave a gap unexplained (or channels unfit), the leading
//! single candidates are fitted on the held-out runs alone as well as on the fit runs,
//! and so is the null (recalibration alone). A candidate **explains each run** when it
//! gains at least the claim threshold over the null on the fit runs and, refitted, on
//! the held-out runs. If one of its effect parameters then differs between the two fits
//! by more than [`DRIFT_Z`] combined standard deviations, the form is right and its size
//! is not one number: frw reports the trend against the runs' speeds instead of
//! *unexplained*, and names no unrelated effect. One fit run and one held-out run cannot
//! tell speed from road (they differ in both), so the report says which run would.

use serde::Serialize;

use super::{Judged, gain, held_out};
use crate::diagnose::compare::Case;
use crate::diagnose::fit::{MAX_ITERATIONS, fit};
use frw_core::scenario::Scenario;

/// Combined standard deviations beyond which a parameter differs between runs.
pub const DRIFT_Z: f64 = 3.0;
/// Leading single candidates tried.
pub const LEADING: usize = 2;

/// One parameter's value on each side.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParamTrend {
    /// Scenario key.
    pub key: String,
    /// Unit.
    pub unit: String,
    /// Fitted on the fit runs.
    pub fit: f64,
    /// Fitted on the held-out runs.
    pub holdout: f64,
    /// |difference| over the combined σ.
    pub z: f64,
}

/// A library form whose size changes between runs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunDependence {
    /// The effect.
    pub effect: String,
    /// Its parameters that differ beyond [`DRIFT_Z`].
    pub params: Vec<ParamTrend>,
    /// Mean speed of the fit runs (m/s).
    pub fit_speed: f64,
    /// Mean speed of the held-out runs (m/s).
    pub holdout_speed: f64,
    /// Its gain over recalibration on the fit runs.
    pub fit_gain: f64,
    /// Its gain over recalibration refitted on the held-out runs.
    pub holdout_gain: f64,
    /// In words, with the run that would settle speed against road.
    pub message: String,
    /// Each channel's NMSE on the first held-out run under the form refitted on the
    /// held-out runs (the residual the form leaves at that run's own size).
    #[serde(skip)]
    pub holdout_nmse: Vec<f64>,
}

fn mean_speed(cases: &[Case]) -> f64 {
    cases
        .iter()
        .map(|c| {
            let (a, b) = c.run.speed_range();
            0.5 * (a + b)
        })
        .sum::<f64>()
        / cases.len().max(1) as f64
}

/// The first of the leading candidates `ranked` that explains each run with values
/// that change between them, and the simulations the refits took.
pub(super) fn run_dependence(
    nominal: &Scenario,
    fits: &[Case],
    holds: &[Case],
    ranked: &[Judged],
    null: &Judged,
    threshold: f64,
) -> (Option<RunDependence>, usize) {
    let mut sims = 0;
    let n_recal = null.st.n_recal;
    let Some(null_h) = fit(
        &null.st,
        nominal,
        holds,
        &null.fitted.values[..n_recal],
        Some(&null.fitted.values),
        MAX_ITERATIONS,
    ) else {
        return (None, sims);
    };
    sims += null_h.simulations;
    for j in ranked.iter().take(LEADING) {
        let fit_gain = gain(j.fitted.cost * j.penalty(), null.fitted.cost);
        if fit_gain < threshold {
            continue;
        }
        let Some(f_h) = fit(
            &j.st,
            nominal,
            holds,
            &j.fitted.values[..n_recal],
            Some(&j.fitted.values),
            MAX_ITERATIONS,
        ) else {
            continue;
        };
        sims += f_h.simulations;
        let holdout_gain = gain(f_h.cost * j.penalty(), null_h.cost);
        if holdout_gain < threshold {
            continue;
        }
        let params: Vec<ParamTrend> = (n_recal..j.st.params.len())
            .filter_map(|i| {
                let s = j.fitted.sigma[i].hypot(f_h.sigma[i]).max(1e-300);
                let z = (j.fitted.values[i] - f_h.values[i]).abs() / s;
                (z > DRIFT_Z).then(|| ParamTrend {
                    key: j.st.params[i].key.to_string(),
                    unit: j.st.params[i].unit.to_string(),
                    fit: j.fitted.values[i],
                    holdout: f_h.values[i],
                    z,
                })
            })
            .collect();
        if params.is_empty() {
            continue;
        }
        let (v_fit, v_hold) = (mean_speed(fits), mean_speed(holds));
        let effect = j.st.name();
        let change = params
            .iter()
            .map(|p| {
                format!(
                    "its {} goes from {:.4} to {:.4} {}",
                    p.key, p.fit, p.holdout, p.unit
                )
            })
            .collect::<Vec<_>>()
            .join(" and ");
        let which = if (v_hold / v_fit - 1.0).abs() > 0.05 {
            format!(
                "between {v_fit:.1} and {v_hold:.1} m/s: it depends on speed, or on the road, which differs between the runs too; a run at {v_fit:.1} m/s on the held-out run's road (or at a third speed on either) would tell which"
            )
        } else {
            "between runs at about the same speed: it depends on the run (its road or load); a run at another speed would show whether speed matters".into()
        };
        let message = format!(
            "{effect} explains each run on its own ({:.0} % over recalibration on the fit run, {:.0} % refitted on the held-out run), but {change} {which}",
            100.0 * fit_gain,
            100.0 * holdout_gain
        );
        // what the form at the held-out run's own size leaves there
        let holdout_nmse = holds[0]
            .simulate(&j.st.scenario(nominal, &f_h.values))
            .map(|sim| held_out(&holds[0], &sim, &f_h.sensors).nmse)
            .unwrap_or_default();
        sims += 1;
        return (
            Some(RunDependence {
                effect,
                params,
                fit_speed: v_fit,
                holdout_speed: v_hold,
                fit_gain,
                holdout_gain,
                message,
                holdout_nmse,
            }),
            sims,
        );
    }
    (None, sims)
}
