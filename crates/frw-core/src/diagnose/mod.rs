//! The sim-to-real gap: where it lies, which unmodelled effect causes it, and how far it
//! shrinks once that effect is added — judged on a held-out run the fit never saw.
//!
//! 1. **Where.** The nominal model is simulated on each measured run's road and speed,
//!    and compared channel by channel, band by band, window by window and by state
//!    ([`gap`]).
//! 2. **Which.** Every candidate of [`candidates::Effect`] that applies to the nominal
//!    model is fitted on the fit run by simulation error together with the
//!    recalibration of the base parameters ([`fit`]); recalibration alone is the null
//!    hypothesis. Candidates are ranked by their **held-out** cost with a parsimony
//!    penalty: `score = cost_holdout·(1 + PENALTY·k)` for k effect parameters (an AIC
//!    factor exp(2k/N_eff) with N_eff = 200 independent samples, a deliberately
//!    conservative count). A candidate is claimed only if its score is at least
//!    [`Options::threshold`] (10 %) below the null's; otherwise the answer is *none*
//!    (recalibration suffices) or, when the residual left still holds a road-coherent
//!    part above [`Options::unexplained`] of the measured variance, *unexplained*. The
//!    chosen effect is kept and the rest re-ranked on top of it until the held-out gain
//!    stops. Confidence is the share of bootstrap resamples of held-out segments in
//!    which the same winner stays best and claimed.
//! 3. **How far.** The held-out gap before (nominal) and after (chosen model), per
//!    channel and band, the fitted parameters with uncertainties and bound flags, their
//!    drift when refitted on the held-out run, and the corrected scenario.

pub mod candidates;
pub mod compare;
pub mod fit;
pub mod gap;
pub mod measured;

use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha20Rng;
use rayon::prelude::*;
use serde::Serialize;

use crate::diagnose::candidates::{Effect, Structure};
use crate::diagnose::compare::{Case, Comparison, Sensor, compare, estimate_delay};
use crate::diagnose::fit::{Fitted, fit};
use crate::diagnose::gap::{Bands, Gap, locate};
use crate::diagnose::measured::MeasuredRun;
use crate::error::{Error, Result};
use crate::scenario::Scenario;
use crate::spectra::welch;
use crate::vehicle::{OperatingPoint, STATIONS};

/// Parsimony penalty per effect parameter (see the module docs).
pub const PENALTY: f64 = 0.01;

/// How the diagnosis runs (every field optional when read, over [`Options::default`]).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Options {
    /// Lowest 1/3-octave band centre (Hz).
    pub f_low: f64,
    /// Highest band centre (Hz); must stay below the Nyquist frequency.
    pub f_high: f64,
    /// Seconds left out at the start of each run (the invented road ahead of the front
    /// station and the start from rest).
    pub warmup: f64,
    /// Largest RK4 step of the fit simulations (s).
    pub dt_max: f64,
    /// Least relative held-out improvement that counts (0.10 = 10 %).
    pub threshold: f64,
    /// Road-coherent residual (fraction of measured variance, mean over channels) above
    /// which a remaining gap is called unexplained.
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
}

impl Default for Options {
    fn default() -> Self {
        Options {
            f_low: 0.5,
            f_high: 50.0,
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
        }
    }
}

/// One fitted parameter in the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParamRow {
    /// Scenario key (recalibration rows are factors on it).
    pub key: String,
    /// Unit.
    pub unit: String,
    /// Fitted value.
    pub value: f64,
    /// 1-σ uncertainty.
    pub sigma: f64,
    /// Ended at a bound.
    pub at_bound: bool,
}

/// One candidate, fitted and judged.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CandidateRow {
    /// `recalibration`, an effect, or effects joined by `+`.
    pub name: String,
    /// Number of effect parameters (beyond recalibration).
    pub extra_params: usize,
    /// Cost on the fit run.
    pub fit_cost: f64,
    /// Cost on the held-out run.
    pub holdout_cost: f64,
    /// Penalised held-out score.
    pub score: f64,
    /// 1 − score/score of the structure it extends (the null, or the effects chosen
    /// before it).
    pub gain: f64,
    /// Parameters.
    pub params: Vec<ParamRow>,
    /// Simulations its fit took.
    pub simulations: usize,
}

/// A sensor's artefacts as fitted (with the final model).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorRow {
    /// Channel.
    pub channel: String,
    /// Delay (s).
    pub delay: f64,
    /// Gain.
    pub gain: f64,
    /// Offset on the fit run (channel unit).
    pub offset: f64,
}

/// The answer to "which effect".
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    /// `effect`, `none` or `unexplained`.
    pub kind: String,
    /// The effects claimed, in the order chosen.
    pub effects: Vec<String>,
    /// Bootstrap share in which the first verdict holds (0–1).
    pub confidence: f64,
    /// First effect's gain minus the runner-up's.
    pub margin: f64,
    /// The best single candidate's name and gain, claimed or not.
    pub best: String,
    /// Its gain over the null.
    pub best_gain: f64,
    /// Whether the claim is weak: confidence below 0.8, or a road-coherent residual left
    /// above the unexplained level.
    pub low_confidence: bool,
    /// One sentence.
    pub message: String,
}

/// Held-out gap before and after for one channel.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShrinkRow {
    /// Channel.
    pub channel: String,
    /// NRMSE with the nominal model.
    pub before: f64,
    /// NRMSE with the chosen model.
    pub after: f64,
    /// Change (%).
    pub change_percent: f64,
}

/// How far the gap shrinks on the held-out run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Shrink {
    /// Nominal model (sensor artefacts fitted).
    pub nominal_cost: f64,
    /// Recalibration only.
    pub null_cost: f64,
    /// The chosen model.
    pub chosen_cost: f64,
    /// 1 − chosen/nominal.
    pub total_fraction: f64,
    /// Per channel.
    pub channels: Vec<ShrinkRow>,
    /// Per channel and band: before and after level differences (dB), channel-major.
    pub bands: Vec<(String, f64, f64, f64)>,
}

/// Evidence for the chosen effect: the gap under each state condition and the
/// residual's road coherence by band, before (null) and after (chosen).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fingerprint {
    /// Condition name, gap lift before, after.
    pub conditions: Vec<(String, f64, f64)>,
    /// Channel, band centre, residual (fraction of variance) before, after, coherence
    /// before, after.
    pub bands: Vec<(String, f64, f64, f64, f64, f64)>,
}

/// A parameter refitted on the held-out run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Drift {
    /// Key.
    pub key: String,
    /// Fit-run value.
    pub fit: f64,
    /// Held-out value.
    pub holdout: f64,
    /// |difference| over the combined σ.
    pub z: f64,
    /// Whether z > 3.
    pub drifted: bool,
}

/// Measured and predicted PSDs of one channel on the held-out run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpectrumRow {
    /// Channel.
    pub channel: String,
    /// Frequencies (Hz), the analysed band.
    pub f: Vec<f64>,
    /// Measured PSD (unit²/Hz).
    pub measured: Vec<f64>,
    /// Nominal model's.
    pub nominal: Vec<f64>,
    /// Chosen model's.
    pub corrected: Vec<f64>,
}

/// The whole answer.
#[derive(Debug, Clone, Serialize)]
pub struct Diagnosis {
    /// Fit run label.
    pub fit_run: String,
    /// Held-out run label.
    pub holdout_run: String,
    /// Whether one run was split in time.
    pub split: bool,
    /// Scored times `[start, end]` (s) of the fit and held-out data.
    pub windows: [[f64; 2]; 2],
    /// Options used.
    pub options: Options,
    /// 1. Where the nominal model's gap lies, on the fit run.
    pub gap_fit: Gap,
    /// … and on the held-out run.
    pub gap_holdout: Gap,
    /// 2. Every candidate tried, single effects first, then combinations.
    pub candidates: Vec<CandidateRow>,
    /// The verdict.
    pub verdict: Verdict,
    /// Sensor artefacts.
    pub sensors: Vec<SensorRow>,
    /// Evidence.
    pub fingerprint: Fingerprint,
    /// 3. The shrink.
    pub shrink: Shrink,
    /// Parameters of the chosen model.
    pub params: Vec<ParamRow>,
    /// Their drift between runs.
    pub drift: Vec<Drift>,
    /// The chosen model as a scenario.
    pub corrected: Scenario,
    /// PSD overlays on the held-out run.
    pub spectra: Vec<SpectrumRow>,
    /// Simulations run in all.
    pub simulations: usize,
}

struct Judged {
    st: Structure,
    fitted: Fitted,
    scenario: Scenario,
    /// The fitted model's simulation of the held-out run, and its comparison.
    holdout_sim: crate::channels::Channels,
    holdout: Comparison,
    score: f64,
}

fn seg_costs(case: &Case, cmp: &Comparison, k: usize) -> Vec<Vec<(f64, f64)>> {
    let w = &case.window;
    let len = w.len() / k;
    case.run
        .channels
        .iter()
        .enumerate()
        .map(|(c, _)| {
            let m = &case.measured[c];
            (0..k)
                .map(|s| {
                    let r = w.start + s * len..w.start + (s + 1) * len;
                    let rss: f64 = r
                        .clone()
                        .map(|i| (m[i] - cmp.predicted[c][i]).powi(2))
                        .sum();
                    let e: f64 = r.map(|i| (m[i] - case.mean[c]).powi(2)).sum();
                    (rss, e)
                })
                .collect()
        })
        .collect()
}

fn boot_cost(seg: &[Vec<(f64, f64)>], pick: &[usize]) -> f64 {
    seg.iter()
        .map(|ch| {
            let (r, e) = pick
                .iter()
                .fold((0.0, 0.0), |(r, e), &s| (r + ch[s].0, e + ch[s].1));
            r / e
        })
        .sum::<f64>()
        / seg.len() as f64
}

fn rows(st: &Structure, f: &Fitted) -> Vec<ParamRow> {
    st.params
        .iter()
        .enumerate()
        .map(|(k, p)| ParamRow {
            key: p.key.to_string(),
            unit: p.unit.to_string(),
            value: f.values[k],
            sigma: f.sigma[k],
            at_bound: f.at_bound[k],
        })
        .collect()
}

/// Diagnoses `nominal` against a fit run and a held-out run (or one run split in time
/// when `holdout` is `None`).
pub fn diagnose(
    nominal: &Scenario,
    fit_run: MeasuredRun,
    holdout: Option<MeasuredRun>,
    opt: &Options,
) -> Result<Diagnosis> {
    nominal.validate()?;
    let stations = nominal.vehicle.stations;
    let bands = Bands {
        f_low: opt.f_low,
        f_high: opt.f_high,
    };
    let check_run = |r: &MeasuredRun, start: usize, end: usize| -> Result<()> {
        let upper = opt.f_high * 10f64.powf(0.05);
        if upper >= r.fs / 2.0 {
            return Err(Error::MeasuredData {
                run: r.label.clone(),
                reason: format!(
                    "sampled at {:.1} Hz, too slow for bands up to {} Hz",
                    r.fs, opt.f_high
                ),
                hint: format!(
                    "lower --f-high below {:.1} Hz",
                    r.fs / 2.0 / 10f64.powf(0.05)
                ),
            });
        }
        let need = 2.0 * 5.0 / opt.f_low;
        let have = (end.saturating_sub(start)) as f64 / r.fs;
        if have < need {
            return Err(Error::MeasuredData {
                run: r.label.clone(),
                reason: format!(
                    "{have:.1} s left to score after the {} s warm-up; the {} Hz band needs {need:.0} s",
                    opt.warmup, opt.f_low
                ),
                hint: "give a longer run, or raise the lowest band (--f-low, f_low)".into(),
            });
        }
        Ok(())
    };
    let band = (opt.f_low * 10f64.powf(-0.05), opt.f_high * 10f64.powf(0.05));
    let warm = |r: &MeasuredRun| (opt.warmup * r.fs).ceil() as usize;
    let tail = |r: &MeasuredRun| ((compare::MAX_DELAY * r.fs).ceil() as usize + 2).min(r.len);
    let fit_run = Arc::new(fit_run);
    let (fit_case, hold_case, split) = match holdout {
        Some(h) => {
            let h = Arc::new(h);
            let (fw, hw) = (
                warm(&fit_run)..fit_run.len - tail(&fit_run),
                warm(&h)..h.len - tail(&h),
            );
            check_run(&fit_run, fw.start, fw.end)?;
            check_run(&h, hw.start, hw.end)?;
            (
                Case::new(fit_run.clone(), &stations, fw, opt.dt_max, band)?,
                Case::new(h, &stations, hw, opt.dt_max, band)?,
                false,
            )
        }
        None => {
            let cut = (opt.split * fit_run.len as f64) as usize;
            let fw = warm(&fit_run)..cut;
            let hw = cut..fit_run.len - tail(&fit_run);
            check_run(&fit_run, fw.start, fw.end)?;
            check_run(&fit_run, hw.start, hw.end)?;
            (
                Case::new(fit_run.clone(), &stations, fw, opt.dt_max, band)?,
                Case::new(fit_run.clone(), &stations, hw, opt.dt_max, band)?,
                true,
            )
        }
    };
    let mut sims = 0usize;

    // 1. the nominal model
    let nom_fit = fit_case.simulate(nominal)?;
    let nom_hold = hold_case.simulate(nominal)?;
    sims += 2;
    check_units(&fit_case, &nom_fit)?;
    let delays = estimate_delays(&fit_case, &nom_fit);
    let nom_cmp_fit = compare(&fit_case, &nom_fit, None, Some(&delays));
    let nom_cmp_hold = compare(&hold_case, &nom_hold, Some(&nom_cmp_fit.sensors), None);
    let static_load = OperatingPoint::solve(&nominal.vehicle, &[nominal.wheel.law()?; STATIONS])
        .map(|op| op.static_load)
        .unwrap_or([nominal.vehicle.total_weight() / STATIONS as f64; STATIONS]);
    let gap_fit = locate(&fit_case, &nom_cmp_fit, &nom_fit, &static_load, bands)?;
    let gap_holdout = locate(&hold_case, &nom_cmp_hold, &nom_hold, &static_load, bands)?;
    let defl_rms = ["defl_1", "defl_2", "defl_3", "defl_4", "defl_5"]
        .iter()
        .map(|n| crate::spectra::rms(&nom_fit.get(n).expect("dictionary")[fit_case.window.clone()]))
        .sum::<f64>()
        / 5.0;
    let bandwidth = opt.f_high - opt.f_low;

    // 2. the null, then every candidate
    let judge = |effects: &[Effect], recal: &[f64]| -> Option<Judged> {
        let st = Structure::new(nominal, effects, defl_rms);
        let fitted = fit(&st, nominal, &fit_case, recal, bandwidth)?;
        let scenario = st.scenario(nominal, &fitted.values);
        let holdout_sim = hold_case.simulate(&scenario).ok()?;
        let holdout = compare(&hold_case, &holdout_sim, Some(&fitted.sensors), None);
        let k = st.params.len() - st.n_recal;
        let score = holdout.cost() * (1.0 + PENALTY * k as f64);
        Some(Judged {
            st,
            fitted,
            scenario,
            holdout_sim,
            holdout,
            score,
        })
    };
    let n_recal = candidates::recal_params(nominal).len();
    let ones = vec![1.0; n_recal];
    let null = judge(&[], &ones).ok_or_else(|| diverged("recalibration"))?;
    sims += null.fitted.simulations + 1;
    let recal0: Vec<f64> = null.fitted.values[..n_recal].to_vec();
    let wanted = |e: &Effect| opt.only.is_empty() || opt.only.contains(e);

    let mut candidates = vec![row(&null, null.score, null.score)];
    let singles: Vec<Judged> = Effect::ALL
        .into_iter()
        .filter(|e| wanted(e) && e.applies(nominal, &[]))
        .collect::<Vec<_>>()
        .into_par_iter()
        .filter_map(|e| judge(&[e], &recal0))
        .collect();
    sims += singles
        .iter()
        .map(|j| j.fitted.simulations + 1)
        .sum::<usize>();
    let mut ranked: Vec<&Judged> = singles.iter().collect();
    ranked.sort_by(|a, b| a.score.total_cmp(&b.score));
    for j in &ranked {
        candidates.push(row(j, j.score, null.score));
    }
    let gain = |s: f64, base: f64| 1.0 - s / base;
    let best = ranked.first().copied();
    let claimed = best.filter(|b| gain(b.score, null.score) >= opt.threshold);

    // combinations on top of the winner
    let mut chosen_owned: Option<Judged> = None;
    if let Some(b) = claimed {
        let mut current_effects = b.st.effects.clone();
        let mut current_score = b.score;
        let mut current_values = b.fitted.values[..n_recal].to_vec();
        while current_effects.len() < opt.max_effects {
            let base_sc = nominal;
            let more: Vec<Judged> = Effect::ALL
                .into_iter()
                .filter(|e| wanted(e) && e.applies(base_sc, &current_effects))
                .collect::<Vec<_>>()
                .into_par_iter()
                .filter_map(|e| {
                    let mut effs = current_effects.clone();
                    effs.push(e);
                    judge(&effs, &current_values)
                })
                .collect();
            sims += more.iter().map(|j| j.fitted.simulations + 1).sum::<usize>();
            let Some(top) = more.into_iter().min_by(|a, b| a.score.total_cmp(&b.score)) else {
                break;
            };
            candidates.push(row(&top, top.score, current_score));
            if gain(top.score, current_score) < opt.threshold {
                break;
            }
            current_effects = top.st.effects.clone();
            current_score = top.score;
            current_values = top.fitted.values[..n_recal].to_vec();
            chosen_owned = Some(top);
        }
    }
    let chosen: &Judged = match (&chosen_owned, claimed) {
        (Some(c), _) => c,
        (None, Some(b)) => b,
        (None, None) => &null,
    };

    // confidence by bootstrap over held-out segments
    let k = opt.segments.max(2);
    let null_seg = seg_costs(&hold_case, &null.holdout, k);
    let segs: Vec<_> = ranked
        .iter()
        .map(|j| seg_costs(&hold_case, &j.holdout, k))
        .collect();
    let pens: Vec<f64> = ranked
        .iter()
        .map(|j| 1.0 + PENALTY * (j.st.params.len() - j.st.n_recal) as f64)
        .collect();
    let mut rng = ChaCha20Rng::seed_from_u64(opt.seed);
    let mut agree = 0usize;
    for _ in 0..opt.bootstrap {
        let pick: Vec<usize> = (0..k).map(|_| rng.random_range(0..k)).collect();
        let n0 = boot_cost(&null_seg, &pick);
        let scores: Vec<f64> = segs
            .iter()
            .zip(&pens)
            .map(|(s, p)| boot_cost(s, &pick) * p)
            .collect();
        let arg = scores
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .map(|(i, s)| (i, gain(*s, n0)));
        let same = match (claimed, arg) {
            (Some(_), Some((0, g))) => g >= opt.threshold,
            (None, Some((_, g))) => g < opt.threshold,
            (None, None) => true,
            _ => false,
        };
        agree += usize::from(same);
    }
    let confidence = agree as f64 / opt.bootstrap.max(1) as f64;

    // 3. how far it shrinks
    let gap_after = locate(
        &hold_case,
        &chosen.holdout,
        &chosen.holdout_sim,
        &static_load,
        bands,
    )?;
    let gap_null = locate(
        &hold_case,
        &null.holdout,
        &null.holdout_sim,
        &static_load,
        bands,
    )?;
    let residual_left = gap_after.coherent_nmse;
    let best_gain = best.map_or(0.0, |b| gain(b.score, null.score));
    let margin = match (ranked.first(), ranked.get(1)) {
        (Some(a), Some(b)) => gain(a.score, null.score) - gain(b.score, null.score),
        (Some(a), None) => gain(a.score, null.score),
        _ => 0.0,
    };
    let effects: Vec<String> = chosen
        .st
        .effects
        .iter()
        .map(|e| e.name().to_string())
        .collect();
    let (kind, message) = if claimed.is_some() {
        (
            "effect",
            format!(
                "{} closes {:.0} % of the recalibrated model's held-out gap",
                effects.join(" + "),
                100.0 * gain(chosen.score, null.score)
            ),
        )
    } else if residual_left > opt.unexplained {
        (
            "unexplained",
            format!(
                "no candidate closes {:.0} % of the held-out gap, and a road-coherent residual of {:.1} % of the measured variance remains: a mechanism outside the library",
                100.0 * opt.threshold,
                100.0 * residual_left
            ),
        )
    } else {
        (
            "none",
            format!(
                "no candidate closes {:.0} % of the held-out gap; recalibration explains it",
                100.0 * opt.threshold
            ),
        )
    };
    let verdict = Verdict {
        kind: kind.into(),
        effects: effects.clone(),
        confidence,
        margin,
        best: best.map_or("-".into(), |b| b.st.name()),
        best_gain,
        low_confidence: confidence < 0.8 || (claimed.is_some() && residual_left > opt.unexplained),
        message,
    };

    // drift: the chosen structure refitted on the held-out run
    let drift = if split {
        vec![]
    } else {
        let f2 = fit(
            &chosen.st,
            nominal,
            &hold_case,
            &chosen.fitted.values[..n_recal],
            bandwidth,
        );
        sims += f2.as_ref().map_or(0, |f| f.simulations);
        match f2 {
            Some(f2) => chosen
                .st
                .params
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    let s = chosen.fitted.sigma[i].hypot(f2.sigma[i]).max(1e-300);
                    let z = (chosen.fitted.values[i] - f2.values[i]).abs() / s;
                    Drift {
                        key: p.key.to_string(),
                        fit: chosen.fitted.values[i],
                        holdout: f2.values[i],
                        z,
                        drifted: z > 3.0,
                    }
                })
                .collect(),
            None => vec![],
        }
    };

    let shrink = Shrink {
        nominal_cost: nom_cmp_hold.cost(),
        null_cost: null.holdout.cost(),
        chosen_cost: chosen.holdout.cost(),
        total_fraction: 1.0 - chosen.holdout.cost() / nom_cmp_hold.cost(),
        channels: gap_holdout
            .channels
            .iter()
            .zip(&gap_after.channels)
            .map(|(a, b)| ShrinkRow {
                channel: a.channel.clone(),
                before: a.nrmse,
                after: b.nrmse,
                change_percent: 100.0 * (b.nrmse / a.nrmse - 1.0),
            })
            .collect(),
        bands: gap_holdout
            .bands
            .iter()
            .zip(&gap_after.bands)
            .map(|(a, b)| (a.channel.clone(), a.center, a.diff_db, b.diff_db))
            .collect(),
    };
    let fingerprint = Fingerprint {
        conditions: gap_null
            .conditions
            .iter()
            .zip(&gap_after.conditions)
            .map(|(a, b)| (a.name.clone(), a.lift, b.lift))
            .collect(),
        bands: gap_null
            .bands
            .iter()
            .zip(&gap_after.bands)
            .map(|(a, b)| {
                (
                    a.channel.clone(),
                    a.center,
                    a.residual,
                    b.residual,
                    a.coherence,
                    b.coherence,
                )
            })
            .collect(),
    };
    let nperseg = bands.nperseg(hold_case.run.fs).min(hold_case.window.len());
    let spectra = hold_case
        .run
        .channels
        .iter()
        .enumerate()
        .map(|(c, (name, _))| {
            let m = &hold_case.measured[c];
            let w = hold_case.window.clone();
            let fs = hold_case.run.fs;
            let pm = welch(&m[w.clone()], fs, nperseg)?;
            let pn = welch(&nom_cmp_hold.predicted[c][w.clone()], fs, nperseg)?;
            let pc = welch(&chosen.holdout.predicted[c][w], fs, nperseg)?;
            let keep: Vec<usize> = (0..pm.f.len())
                .filter(|&k| pm.f[k] >= 0.9 * opt.f_low && pm.f[k] <= 1.12 * opt.f_high)
                .collect();
            let sel = |v: &[f64]| keep.iter().map(|&k| v[k]).collect::<Vec<f64>>();
            Ok(SpectrumRow {
                channel: name.clone(),
                f: sel(&pm.f),
                measured: sel(&pm.p),
                nominal: sel(&pn.p),
                corrected: sel(&pc.p),
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let sensors = fit_run
        .channels
        .iter()
        .zip(&chosen.fitted.sensors)
        .map(|((n, _), s): (&(String, Vec<f64>), &Sensor)| SensorRow {
            channel: n.clone(),
            delay: s.delay,
            gain: s.gain,
            offset: s.offset,
        })
        .collect();
    let t_of = |c: &Case, k: usize| c.run.t0 + k as f64 / c.run.fs;
    Ok(Diagnosis {
        fit_run: fit_case.run.label.clone(),
        holdout_run: hold_case.run.label.clone(),
        split,
        windows: [
            [
                t_of(&fit_case, fit_case.window.start),
                t_of(&fit_case, fit_case.window.end),
            ],
            [
                t_of(&hold_case, hold_case.window.start),
                t_of(&hold_case, hold_case.window.end),
            ],
        ],
        options: opt.clone(),
        gap_fit,
        gap_holdout,
        candidates,
        verdict,
        sensors,
        fingerprint,
        shrink,
        params: rows(&chosen.st, &chosen.fitted),
        drift,
        corrected: chosen.scenario.clone(),
        spectra,
        simulations: sims,
    })
}

fn row(j: &Judged, score: f64, base: f64) -> CandidateRow {
    CandidateRow {
        name: j.st.name(),
        extra_params: j.st.params.len() - j.st.n_recal,
        fit_cost: j.fitted.cost,
        holdout_cost: j.holdout.cost(),
        score,
        gain: 1.0 - score / base,
        params: rows(&j.st, &j.fitted),
        simulations: j.fitted.simulations,
    }
}

fn estimate_delays(case: &Case, sim: &crate::channels::Channels) -> Vec<f64> {
    case.run
        .channels
        .iter()
        .zip(&case.measured)
        .map(|((n, _), m)| {
            let s = compare::shaped(
                sim.get(n).expect("dictionary"),
                0.0,
                case.run.fs,
                Some(case.band),
            );
            estimate_delay(m, &s, &case.window, case.run.fs)
        })
        .collect()
}

fn diverged(what: &str) -> Error {
    Error::InvalidInput(format!(
        "the {what} fit could not simulate the nominal model on the measured road; check the scenario and the run's speed"
    ))
}

/// Refuses a channel whose RMS in the compared band is far from the nominal model's
/// (outside ×1/8–8, beyond any model error worth fitting; a hull bending mode makes the
/// hull accelerometer read up to about 4.5× the rigid model): most likely a unit
/// error (g for m/s², mm for m, degrees for rad), which the diagnosis must not read as
/// physics.
fn check_units(case: &Case, sim: &crate::channels::Channels) -> Result<()> {
    for (c, (name, _)) in case.run.channels.iter().enumerate() {
        let full = compare::shaped(
            sim.get(name).expect("dictionary"),
            0.0,
            case.run.fs,
            Some(case.band),
        );
        let s = &full[case.window.clone()];
        let sm = s.iter().sum::<f64>() / s.len() as f64;
        let ss = (s.iter().map(|v| (v - sm).powi(2)).sum::<f64>() / s.len() as f64).sqrt();
        let ms = (case.energy[c] / case.window.len() as f64).sqrt();
        let ratio = ms / ss;
        if !(0.125..=8.0).contains(&ratio) {
            let guess = [
                (1.0 / 9.81, "in g rather than m/s² (multiply by 9.81)"),
                (1000.0, "in mm rather than m (divide by 1000)"),
                (180.0 / std::f64::consts::PI, "in degrees rather than rad"),
                (0.001, "in km or kN rather than m or N"),
            ]
            .iter()
            .min_by(|a, b| {
                (ratio / a.0)
                    .ln()
                    .abs()
                    .total_cmp(&(ratio / b.0).ln().abs())
            })
            .filter(|g| (ratio / g.0).ln().abs() < 0.7)
            .map_or("in another unit or from another channel".to_string(), |g| {
                g.1.to_string()
            });
            return Err(Error::MeasuredData {
                run: case.run.label.clone(),
                reason: format!(
                    "channel `{name}` has an RMS {ratio:.3} times the nominal model's; it looks {guess}"
                ),
                hint: "give every channel in SI units as MODEL.md's dictionary says".into(),
            });
        }
    }
    Ok(())
}
