//! The diagnosis's report: every row type of [`Diagnosis`], serialisable as it is, and
//! the last stage, which assembles it.
//!
//! (Over 600 lines on purpose: every row type of `frw diagnose --json` in one file, the
//! report's schema read in one place.)

use serde::Serialize;

use super::{Context, Fits, NominalGap, gain, rows, verdict};
use crate::diagnose::Options;
use crate::diagnose::compare::{Case, Comparison, GAIN_RANGE};
use crate::diagnose::fit::{MAX_ITERATIONS, fit};
use crate::diagnose::gap::{Gap, locate};
use crate::diagnose::quality::Finding;
use crate::diagnose::residual::{self, ResidualCheck};
use crate::diagnose::texture;
use crate::diagnose::trend::{self, RunDependence};
pub use crate::diagnose::verdict::{SensorFault, Unfit, VerdictKind};
use crate::error::Result;
use crate::scenario::Scenario;
use crate::spectra::welch;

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
    /// Gain (negative: polarity flipped).
    pub gain: f64,
    /// Offset on the fit run (channel unit).
    pub offset: f64,
    /// Drift beyond the model's on the fit run (channel unit per s), taken out.
    pub drift: f64,
    /// Whether the gain's magnitude ended at a bound of its range.
    pub gain_at_bound: bool,
    /// Whether the fine delay ended at the edge of its search.
    pub delay_at_bound: bool,
}

/// One run's costs under the nominal, the null (recalibrated) and the chosen model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunRow {
    /// Run label.
    pub run: String,
    /// `fit` or `holdout`.
    pub role: String,
    /// Scored times `[start, end]` (s).
    pub window: [f64; 2],
    /// Nominal model's cost.
    pub nominal_cost: f64,
    /// Recalibration's cost.
    pub null_cost: f64,
    /// Chosen model's cost.
    pub chosen_cost: f64,
    /// 1 − chosen·penalty / null: the chosen structure's gain on this run.
    pub gain: f64,
    /// Held-out runs: whether this run alone gives the same answer (the chosen
    /// effects gain at least the threshold; or, when none was claimed, no candidate
    /// does).
    pub holds: Option<bool>,
}

/// The answer to "which effect".
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    /// Effect, none, sensor or unexplained.
    pub kind: VerdictKind,
    /// The effects claimed, in the order chosen.
    pub effects: Vec<String>,
    /// A library form that explains each run on its own with values that change between
    /// them ([`super::trend`]).
    pub run_dependent: Option<RunDependence>,
    /// Each claimed effect's share of the held-out gain over recalibration (they add up
    /// to one), in the order chosen.
    pub effect_shares: Vec<(String, f64)>,
    /// Bootstrap share in which the first verdict holds (0–1).
    pub confidence: f64,
    /// First effect's gain minus the runner-up's.
    pub margin: f64,
    /// The best single candidate's name and gain, claimed or not.
    pub best: String,
    /// Its gain over the null.
    pub best_gain: f64,
    /// Whether the claim is weak: confidence below 0.8, a claimed effect's parameter at
    /// a bound, or channels left unfit.
    pub low_confidence: bool,
    /// Share of the recalibrated model's excess over the noise floor that the chosen
    /// model removes (1 when nothing was in excess; see [`super::verdict`]).
    pub excess_removed: f64,
    /// Channels the final model leaves above their noise floor.
    pub unfit: Vec<Unfit>,
    /// Sensor faults found (corrected in every fit).
    pub sensor_faults: Vec<SensorFault>,
    /// Data-quality findings (masked, dropped, repaired or noted before any fit).
    pub data_quality: Vec<Finding>,
    /// Each channel's residual tests on the held-out run, with its noise floor.
    pub residual_tests: Vec<ResidualCheck>,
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
    /// Fit run label (the first, when several were fitted jointly).
    pub fit_run: String,
    /// Held-out run label (the first: the one whose gap is reported in detail).
    pub holdout_run: String,
    /// Every run scored, fit and held out.
    pub runs: Vec<RunRow>,
    /// Whether the verdict holds on every held-out run.
    pub holds_on_every_run: bool,
    /// Whether one run was split in time.
    pub split: bool,
    /// Scored times `[start, end]` (s) of the fit and held-out data.
    pub windows: [[f64; 2]; 2],
    /// Options used.
    pub options: Options,
    /// The analysed band: lowest and highest 1/3-octave centres (Hz).
    pub band: [f64; 2],
    /// Rate the measured channels were analysed at (Hz): the logged rate, or that
    /// divided by an integer after an anti-alias low-pass.
    pub analysis_rate: f64,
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
    /// The held-out run over its scored window, measured and as each model predicts it
    /// (for a log; left out of the serialised report).
    #[serde(skip)]
    pub traces: Traces,
}

/// The first held-out run over its scored window, measured and predicted, as the cost
/// compares them: in the analysed band, at the analysis rate, each channel's sensor
/// model (delay, gain, offset) applied to the predictions, in the channel's units.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Traces {
    /// Run label.
    pub run: String,
    /// Time (s) of each sample.
    pub t: Vec<f64>,
    /// Channel names.
    pub channels: Vec<String>,
    /// Measured, one row per channel.
    pub measured: Vec<Vec<f64>>,
    /// The nominal model's prediction.
    pub nominal: Vec<Vec<f64>>,
    /// The recalibrated model's (the null hypothesis: base parameters refitted, no effect).
    pub recalibrated: Vec<Vec<f64>>,
    /// The chosen (corrected) model's.
    pub corrected: Vec<Vec<f64>>,
}

impl Traces {
    /// The traces of `case` over its window from the comparisons of the three models.
    fn of(
        case: &Case,
        nominal: &Comparison,
        recalibrated: &Comparison,
        corrected: &Comparison,
    ) -> Self {
        let w = case.window.clone();
        let cut = |rows: &[Vec<f64>]| -> Vec<Vec<f64>> {
            rows.iter().map(|r| r[w.clone()].to_vec()).collect()
        };
        Traces {
            run: case.run.label.clone(),
            t: w.clone()
                .map(|k| case.run.t0 + k as f64 / case.run.fs)
                .collect(),
            channels: case.run.channels.iter().map(|c| c.0.clone()).collect(),
            measured: cut(&case.measured),
            nominal: cut(&nominal.predicted),
            recalibrated: cut(&recalibrated.predicted),
            corrected: cut(&corrected.predicted),
        }
    }
}

/// Stage 6: the verdict, the shrink, the evidence, the drift and the spectra.
pub(super) fn assemble(
    mut cx: Context,
    mut ng: NominalGap,
    fits: Fits,
    confidence: f64,
) -> Result<Diagnosis> {
    let opt = cx.opt;
    let chosen = fits.chosen();
    let null = &fits.null;
    let (fit_case, hold_case) = (&cx.fits[0], &cx.holds[0]);
    let mut gap_after = locate(
        hold_case,
        &chosen.holdout,
        &chosen.holdout_sim,
        &cx.static_load,
        cx.bands,
    )?;
    let mut gap_null = locate(
        hold_case,
        &null.holdout,
        &null.holdout_sim,
        &cx.static_load,
        cx.bands,
    )?;
    // the noise floor belongs to the measurement: the least of what each model's
    // prediction leaves incoherent
    verdict::share_floor(&mut [&mut ng.gap_holdout, &mut gap_null, &mut gap_after]);
    let faults = verdict::sensor_faults(hold_case, &chosen.holdout_sim, &chosen.holdout);
    // the residual tests: the chosen model's held-out residual, with its fit-run
    // residual for the lines' scaling with speed
    let fit_cmp = fit_case
        .simulate(&chosen.scenario)
        .ok()
        .map(|sim| super::held_out(fit_case, &sim, &chosen.fitted.sensors));
    cx.sims += 1;
    let incoherent: Vec<f64> = gap_after.channels.iter().map(|c| c.floor).collect();
    let described = residual::described_floors(hold_case);
    let checks = residual::check(
        hold_case,
        &chosen.holdout,
        &chosen.holdout_sim,
        fit_cmp.as_ref().map(|c| (fit_case, c)),
        &incoherent,
        &described,
        &texture::floor(hold_case, &chosen.scenario, &chosen.holdout_sim),
    );
    cx.sims += texture::REALISATIONS;
    let unfit = verdict::unfit(&gap_after, &checks, opt.unexplained);
    let effects: Vec<String> = chosen
        .st
        .effects
        .iter()
        .map(|e| e.name().to_string())
        .collect();
    let best = fits.ranked.first();
    let best_gain = best.map_or(0.0, |b| gain(b.score, null.score));
    let margin = match (fits.ranked.first(), fits.ranked.get(1)) {
        (Some(a), Some(b)) => gain(a.score, null.score) - gain(b.score, null.score),
        (Some(a), None) => gain(a.score, null.score),
        _ => 0.0,
    };
    let at_bound = fits.claimed && chosen.effect_at_bound();
    let null_excess = verdict::excess(&gap_null, &hold_case.weights);
    let removed = if null_excess > 0.0 {
        1.0 - verdict::excess(&gap_after, &hold_case.weights) / null_excess
    } else {
        1.0
    };
    let (kind, message) = verdict::decide(
        fits.claimed
            .then(|| (effects.as_slice(), gain(chosen.score, null.score), removed)),
        &unfit,
        &faults,
        &cx.quality,
        opt.threshold,
        at_bound,
    );
    let message = if fits.claimed && fits.shares.len() > 1 {
        let parts: Vec<String> = fits
            .shares
            .iter()
            .map(|(n, f)| format!("{n} {:.0} %", 100.0 * f))
            .collect();
        format!(
            "{message}; of the gain over recalibration: {}",
            parts.join(", ")
        )
    } else {
        message
    };
    // a library form that explains each run on its own, with values that change
    // between them, instead of "unexplained" (not where a line shows what no library
    // form makes), or beside a named effect that leaves channels unfit (a line there
    // may be the misfit's own: a friction of the wrong size left a 1 Hz peak at the
    // hull's bounce)
    let lines = checks.iter().any(|c| !c.lines.is_empty());
    let run_dependent = if !cx.split
        && ((kind == VerdictKind::Unexplained && !lines)
            || (kind == VerdictKind::Effect && !unfit.is_empty()))
    {
        let (rd, sims) = trend::run_dependence(
            cx.nominal,
            &cx.fits,
            &cx.holds,
            &fits.ranked,
            null,
            cx.bands.f_high - cx.bands.f_low,
            opt.threshold,
        );
        cx.sims += sims;
        rd
    } else {
        None
    };
    // unexplained becomes the form with its trend; an effect already named keeps its
    // effects, the trend said beside them when it is one of theirs
    let (kind, message, effects) = match &run_dependent {
        Some(rd) if kind == VerdictKind::Unexplained => (
            VerdictKind::Effect,
            rd.message.clone(),
            vec![rd.effect.clone()],
        ),
        Some(rd) if effects.contains(&rd.effect) => {
            (kind, format!("{message}; {}", rd.message), effects)
        }
        _ => (kind, message, effects),
    };
    let run_dependent = run_dependent.filter(|rd| effects.contains(&rd.effect));
    let verdict = Verdict {
        kind,
        run_dependent: run_dependent.clone(),
        effects: effects.clone(),
        effect_shares: if fits.claimed {
            fits.shares.clone()
        } else {
            vec![]
        },
        confidence,
        margin,
        best: best.map_or("-".into(), |b| b.st.name()),
        best_gain,
        low_confidence: confidence < 0.8
            || at_bound
            || !unfit.is_empty()
            || run_dependent.is_some(),
        excess_removed: removed,
        unfit,
        sensor_faults: faults,
        data_quality: cx.quality.clone(),
        residual_tests: checks,
        message,
    };

    // drift: the chosen structure refitted on the held-out run
    let n_recal = chosen.st.n_recal;
    let drift = if cx.split {
        vec![]
    } else {
        let f2 = fit(
            &chosen.st,
            cx.nominal,
            &cx.holds,
            &chosen.fitted.values[..n_recal],
            cx.bands.f_high - cx.bands.f_low,
            None,
            MAX_ITERATIONS,
        );
        cx.sims += f2.as_ref().map_or(0, |f| f.simulations);
        f2.map_or_else(Vec::new, |f2| {
            chosen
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
                .collect()
        })
    };

    let nominal_cost = ng.hold_costs.iter().sum::<f64>() / ng.hold_costs.len() as f64;
    let shrink = Shrink {
        nominal_cost,
        null_cost: null.holdout_cost,
        chosen_cost: chosen.holdout_cost,
        total_fraction: 1.0 - chosen.holdout_cost / nominal_cost,
        channels: ng
            .gap_holdout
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
        bands: ng
            .gap_holdout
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
    let fs = hold_case.run.fs;
    let nperseg = cx.bands.nperseg(fs).min(hold_case.window.len());
    let (lo, hi) = (0.9 * cx.bands.f_low, 1.12 * cx.bands.f_high);
    let spectra = hold_case
        .run
        .channels
        .iter()
        .enumerate()
        .map(|(c, (name, _))| {
            let w = hold_case.window.clone();
            let pm = welch(&hold_case.measured[c][w.clone()], fs, nperseg)?;
            let pn = welch(&ng.hold_cmp.predicted[c][w.clone()], fs, nperseg)?;
            let pc = welch(&chosen.holdout.predicted[c][w], fs, nperseg)?;
            let keep: Vec<usize> = (0..pm.f.len())
                .filter(|&k| pm.f[k] >= lo && pm.f[k] <= hi)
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
    let traces = Traces::of(hold_case, &ng.hold_cmp, &null.holdout, &chosen.holdout);
    let sensors = fit_case
        .run
        .channels
        .iter()
        .zip(&chosen.fitted.sensors)
        .map(|((n, _), s)| SensorRow {
            channel: n.clone(),
            delay: s.delay,
            gain: s.gain,
            offset: s.offset,
            drift: s.drift,
            gain_at_bound: [GAIN_RANGE.0, GAIN_RANGE.1]
                .iter()
                .any(|b| (s.gain.abs() / b - 1.0).abs() < 1e-9),
            delay_at_bound: s.delay_at_bound,
        })
        .collect();
    let t_of = |c: &Case, k: usize| c.run.t0 + k as f64 / c.run.fs;
    let window = |c: &Case| [t_of(c, c.window.start), t_of(c, c.window.end)];
    let pen = chosen.penalty();
    let mut runs: Vec<RunRow> = cx
        .fits
        .iter()
        .enumerate()
        .map(|(i, c)| RunRow {
            run: c.run.label.clone(),
            role: "fit".into(),
            window: window(c),
            nominal_cost: ng.fit_costs[i],
            null_cost: null.fitted.costs[i],
            chosen_cost: chosen.fitted.costs[i],
            gain: gain(chosen.fitted.costs[i] * pen, null.fitted.costs[i]),
            holds: None,
        })
        .collect();
    for (i, c) in cx.holds.iter().enumerate() {
        let n = null.holdouts[i].cost();
        let g = gain(chosen.holdouts[i].cost() * pen, n);
        let holds = if fits.claimed {
            g >= opt.threshold
        } else {
            fits.ranked
                .iter()
                .all(|j| gain(j.holdouts[i].cost() * j.penalty(), n) < opt.threshold)
        };
        runs.push(RunRow {
            run: c.run.label.clone(),
            role: "holdout".into(),
            window: window(c),
            nominal_cost: ng.hold_costs[i],
            null_cost: n,
            chosen_cost: chosen.holdouts[i].cost(),
            gain: g,
            holds: Some(holds),
        });
    }
    let holds_on_every_run = runs.iter().all(|r| r.holds != Some(false));
    Ok(Diagnosis {
        fit_run: fit_case.run.label.clone(),
        holdout_run: hold_case.run.label.clone(),
        runs,
        holds_on_every_run,
        split: cx.split,
        windows: [
            [
                t_of(fit_case, fit_case.window.start),
                t_of(fit_case, fit_case.window.end),
            ],
            [
                t_of(hold_case, hold_case.window.start),
                t_of(hold_case, hold_case.window.end),
            ],
        ],
        options: opt.clone(),
        band: [cx.bands.f_low, cx.bands.f_high],
        analysis_rate: fit_case.run.fs,
        gap_fit: ng.gap_fit,
        gap_holdout: ng.gap_holdout,
        candidates: fits.candidates.clone(),
        verdict,
        sensors,
        fingerprint,
        shrink,
        params: rows(&chosen.st, &chosen.fitted),
        drift,
        corrected: chosen.scenario.clone(),
        spectra,
        simulations: cx.sims,
        traces,
    })
}
