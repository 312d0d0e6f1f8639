//! Stage 6 of the diagnosis: the report assembled from the chosen fit — the verdict per
//! channel, the shrink of the held-out gap, the residual tests, the parameters' drift when
//! refitted on the held-out run, the run dependence, and the spectra of the three models.

use super::report::*;
use super::{Confidence, Context, Fits, NominalGap, gain, rows, verdict};
use crate::diagnose::compare::{Case, GAIN_RANGE, Held, compare, sensor_intervals};
use crate::diagnose::fit::{MAX_ITERATIONS, fit};
use crate::diagnose::gap::{Gap, locate};
use crate::diagnose::intervals;
use crate::diagnose::limits::{Spread, speed_bands};
use crate::diagnose::residual;
use crate::diagnose::texture;
use crate::diagnose::trend;
use crate::error::Result;
use frw_core::spectra::welch;

/// Stage 6: the verdict, the shrink, the evidence, the drift and the spectra.
pub(super) fn assemble(
    mut cx: Context,
    mut ng: NominalGap,
    fits: Fits,
    confidence: Confidence,
) -> Result<Diagnosis> {
    let Confidence {
        agree: confidence,
        weights,
    } = confidence;
    let opt = cx.opt;
    let chosen = fits.chosen();
    let null = &fits.null;
    let (fit_case, hold_case) = (&cx.fits[0], &cx.holds[0]);
    let faults = verdict::sensor_faults(hold_case, &chosen.holdout_sim, &chosen.holdout);
    // the verdict judges the chosen model with its sensors' drifting gains corrected
    let holdout = verdict::drift_corrected(hold_case, &chosen.holdout, &faults);
    let mut gap_after = locate(
        hold_case,
        &holdout,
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
        &holdout,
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
    let message = match (kind, hold_case.run.road_error) {
        (VerdictKind::None, Some(e)) => format!(
            "{message}; input-limited: the road channel's error ({:.2} mm rms, found in its spectrum) and the texture finer than it resolves predict {:.0} % of the remaining residual",
            1e3 * e.rms,
            100.0 * input_share(hold_case, &gap_after, &checks)
        ),
        _ => message,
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
        weights: weight_rows(
            weights,
            &faults,
            verdict::beyond_floor(&verdict::nmse_of(&gap_after), &checks, &hold_case.weights),
            run_dependent
                .as_ref()
                .filter(|rd| rd.holdout_nmse.len() == checks.len())
                .map(|rd| {
                    let left = verdict::beyond_floor(&rd.holdout_nmse, &checks, &hold_case.weights);
                    (rd.effect.as_str(), left)
                }),
        ),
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
                    let (a, b) = (chosen.fitted.values[i], f2.values[i]);
                    let (sa, sb) = (chosen.fitted.sigma[i], f2.sigma[i]);
                    let z = (a - b).abs() / sa.hypot(sb).max(1e-300);
                    Drift {
                        key: p.key.to_string(),
                        fit: a,
                        holdout: b,
                        z,
                        drifted: z > 3.0,
                        between: intervals::between_runs(a - b, sa, sb),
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
    // the sensors' intervals: the chosen model on the first fit run, each sensor fitted
    let spans = fit_case
        .simulate(&chosen.scenario)
        .map(|sim| sensor_intervals(fit_case, &compare(fit_case, &sim, Held::Nothing)))
        .unwrap_or_default();
    cx.sims += 1;
    let sensors = fit_case
        .run
        .channels
        .iter()
        .zip(&chosen.fitted.sensors)
        .enumerate()
        .map(|(c, ((n, _), s))| SensorRow {
            channel: n.clone(),
            delay: s.delay,
            delay_interval: spans.get(c).map_or([s.delay; 2], |x| x.0),
            gain: s.gain,
            gain_interval: spans.get(c).map_or([s.gain; 2], |x| x.1),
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
    // the vehicle's values: the fit's with the road's unmeasured texture accounted for
    let (fitted, n) = texture::corrected(&chosen.st, cx.nominal, &cx.fits, &chosen.fitted);
    cx.sims += n;
    let corrected = chosen.st.scenario(cx.nominal, &fitted.values);
    // a value that moves between runs beyond its spread is partly the run's: the
    // spread between the runs widens its interval; one whose refit on the held-out run
    // stops at a bound is not identified
    let mut params = rows(&chosen.st, &fitted);
    for ((row, d), p) in params.iter_mut().zip(&drift).zip(&chosen.st.params) {
        (row.interval, row.identified) = intervals::widened(
            p,
            row.value,
            row.interval,
            row.at_bound,
            d.between,
            Some(d.holdout),
        );
    }
    // stage 7: the limited speeds, drawn from the values' uncertainty
    let unit: Vec<f64> = chosen
        .st
        .params
        .iter()
        .zip(&fitted.values)
        .map(|(p, &v)| p.to_unit(v))
        .collect();
    let between: Vec<f64> = chosen
        .st
        .params
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let (v, t) = (fitted.values[i], drift.get(i).map_or(0.0, |d| d.between));
            0.5 * (p.to_unit(v + t) - p.to_unit(v - t)).abs()
        })
        .collect();
    let spread = Spread {
        structure: chosen.st.clone(),
        unit,
        cov: fitted.cov.clone(),
        between,
    };
    let limits = speed_bands(&corrected, &spread, cx.nominal, &opt.limits, opt.seed)?;
    let inputs = cx
        .fits
        .iter()
        .chain(&cx.holds)
        .map(|c| InputRow {
            run: c.run.label.clone(),
            road_error: c.run.road_error,
        })
        .collect();
    Ok(Diagnosis {
        inputs,
        logger: cx.logger.clone(),
        roads: cx.roads.clone(),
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
        level: intervals::LEVEL,
        params,
        drift,
        limits,
        corrected,
        spectra,
        simulations: cx.sims,
        traces,
    })
}

/// The weights' rows, heaviest first: the null named `none`, or `sensor` when sensor
/// faults were found (recalibration with them corrected), and [`OUTSIDE`] with share
/// `outside` of the whole (the chosen model's held-out residual beyond its floors,
/// [`verdict::beyond_floor`]), the hypotheses compared sharing the rest as their
/// bootstrap shares do. With `trend`, an effect named with its trend and the share
/// beyond the floors it leaves refitted on the held-out runs: that form at each run's
/// own size is a hypothesis the bootstrap does not compare (one size for both runs is
/// another), and the trend test found it gaining the claim threshold over
/// recalibration on each run on its own. It takes the null's weight (recalibration
/// alone is what that test refuted) and what it explains of `outside`, added to its
/// own; the other hypotheses keep theirs.
fn weight_rows(
    weights: Vec<(String, f64)>,
    faults: &[SensorFault],
    outside: f64,
    trend: Option<(&str, f64)>,
) -> Vec<Weight> {
    let outside = outside.clamp(0.0, 1.0);
    // what an effect named with its trend explains at each run's own size
    let (trend, left) = trend.map_or((None, outside), |(e, left)| {
        let left = left.clamp(0.0, outside);
        (Some((e, outside - left)), left)
    });
    let mut rows: Vec<Weight> = weights
        .into_iter()
        .enumerate()
        .map(|(i, (name, weight))| Weight {
            hypothesis: match (i, faults.is_empty()) {
                (0, true) => "none".into(),
                (0, false) => "sensor".into(),
                _ => name,
            },
            weight: weight * (1.0 - outside),
        })
        .chain(std::iter::once(Weight {
            hypothesis: OUTSIDE.into(),
            weight: left,
        }))
        .collect();
    if let Some((e, explained)) = trend {
        let null = rows
            .iter_mut()
            .find(|r| r.hypothesis == "none" || r.hypothesis == "sensor")
            .map_or(0.0, |r| std::mem::take(&mut r.weight));
        match rows.iter_mut().find(|r| r.hypothesis == e) {
            Some(r) => r.weight += explained + null,
            None => rows.push(Weight {
                hypothesis: e.into(),
                weight: explained + null,
            }),
        }
    }
    rows.sort_by(|a, b| b.weight.total_cmp(&a.weight));
    rows
}

/// The share of held-out `case`'s remaining residual (weighted as the cost weighs the
/// channels) that its input floors predict: what the road channel's error and the
/// texture beyond its resolution leave ([`texture::floor`]) over each channel's NMSE.
fn input_share(case: &Case, gap: &Gap, checks: &[residual::ResidualCheck]) -> f64 {
    verdict::residual_share(
        &verdict::nmse_of(gap),
        checks,
        &case.weights,
        |nmse, check| check.floor_texture.min(nmse),
    )
}
