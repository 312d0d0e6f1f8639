//! The sim-to-real gap: where it lies, which unmodelled effect causes it, and how far it
//! shrinks once that effect is added — judged on a held-out run the fit never saw.
//!
//! [`diagnose`] runs in stages, each a function over one private context:
//!
//! 1. **Prepare.** The analysed band is fixed (up to 50 Hz, or what the logged rate
//!    allows), each run is brought to about four times its top (an anti-alias low-pass
//!    and integer decimation, so the cost depends on a run's duration and band, not on
//!    how fast it was logged), and the scored windows are cut.
//! 2. **Judge the gap.** The nominal model is simulated on each run's road and speed; each
//!    channel's polarity and coarse delay are found (over ±0.5 s); the gap is located
//!    by channel, band, window and state ([`gap`]), with each channel's noise floor.
//! 3. **Fit candidates.** Every candidate of [`candidates::Effect`] that applies is
//!    fitted on the fit run by simulation error together with the recalibration of the
//!    base parameters ([`fit()`]); recalibration alone is the null hypothesis. The cost
//!    weighs each physical group of channels equally ([`compare::weights`]).
//! 4. **Select.** Candidates are ranked by their **held-out** cost with a parsimony
//!    penalty, `score = cost_holdout·(1 + PENALTY·k)` for k effect parameters (an AIC
//!    factor exp(2k/N_eff) with N_eff = 200 independent samples, deliberately
//!    conservative). A candidate is claimed only if its score is at least
//!    [`Options::threshold`] (10 %) below the null's; the chosen effect is kept and the
//!    others that helped on their own (or that apply only on top of it) are re-ranked on
//!    top of it until the held-out gain stops. The verdict is then decided **per
//!    channel** ([`verdict`]).
//! 5. **Confidence and weights.** The share of bootstrap resamples of held-out segments
//!    in which the same winner stays best and claimed, and each hypothesis's share of the
//!    resamples that select it.
//! 6. **Report.** The held-out gap before (nominal) and after (chosen model), per channel
//!    and band, the fitted parameters with their intervals ([`fit`]'s sandwich
//!    covariance, widened by their spread between runs) and bound flags, their drift
//!    when refitted on the held-out run, each hypothesis's weight, and the corrected
//!    scenario.
//! 7. **Conclusions with a band.** The corrected model's ride- and shock-limited speeds,
//!    and their band over draws of its values ([`limits`]).
//!
//! (Over 600 lines on purpose: the six stages above share one private context, in the
//! order they run; split across files, their context types would have to be crate-wide.)

mod assemble;
pub mod candidates;
mod case;
pub mod compare;
pub mod course;
pub mod fit;
pub mod gap;
pub mod inputs;
pub mod intervals;
pub mod limits;
pub mod logger;
pub mod measured;
mod options;
pub mod quality;
pub mod report;
pub mod residual;
pub mod road_estimate;
pub mod texture;
pub mod trend;
pub mod verdict;

use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha20Rng;
use rayon::prelude::*;

use crate::diagnose::candidates::{Effect, Structure};
use crate::diagnose::compare::{
    Case, Comparison, FINE_DELAY, Held, MAX_DELAY, Prior, compare, compare_shifted,
};
use crate::diagnose::fit::{Descent, Fitted, MAX_ITERATIONS, fit, starts};
use crate::diagnose::gap::{Bands, Gap, locate};
use crate::diagnose::measured::{MeasuredRun, RoadInput};
pub use crate::diagnose::options::{Options, RoadSource};
pub use crate::diagnose::report::*;
use crate::diagnose::road_estimate::EstimatedRoad;
use crate::error::{Error, Result};
use frw_core::channels::Channels;
use frw_core::scenario::Scenario;
use frw_core::vehicle::{OperatingPoint, STATIONS};

/// Parsimony penalty per effect parameter (see the module docs).
pub const PENALTY: f64 = 0.01;
/// Least relative held-out gain that keeps a further effect while the effects chosen so
/// far leave a channel above its noise floor (the claim threshold holds otherwise).
pub const MORE_THRESHOLD: f64 = 0.03;
/// Most Levenberg–Marquardt iterations of a combination: it starts from the fitted
/// structure it grows, so only the added effect's parameters start afar.
pub const COMBINE_ITERATIONS: usize = 6;
/// Iterations every combination of a round takes before the round is screened: each is
/// judged on the held-out runs there, and only the [`SCREEN_KEEP`] best, and those still
/// descending ([`SCREEN_DESCENDING`]), go on to [`COMBINE_ITERATIONS`], continued exactly
/// as if they had never stopped. The rest keep the fit they have (their rows say how
/// many iterations it took): they crawl, and a crawl does not overtake the best. An
/// effect whose parameters start far from their values (a rebound asymmetry) is still
/// descending there and goes on: on a stop + friction + asymmetry truth, screening by
/// the score alone cut the very combination that won.
pub const SCREEN_ITERATIONS: usize = 2;
/// Combinations of a round that go on after screening whatever their last gain.
pub const SCREEN_KEEP: usize = 2;
/// Relative cost gain of its last screening iteration at which a combination outside
/// the [`SCREEN_KEEP`] best goes on: it is descending, not crawling.
pub const SCREEN_DESCENDING: f64 = 0.05;
/// The analysis rate over the highest band centre.
pub const RATE_OVER_BAND: f64 = 4.0;
/// Highest band centre when none is given (Hz).
pub const DEFAULT_F_HIGH: f64 = 50.0;
/// Rounds of estimated roads and recalibration in turn before the candidates are fitted
/// ([`refine_roads`]).
pub const ROAD_ROUNDS: usize = 2;

/// One fitted structure, judged on the held-out runs.
struct Judged {
    st: Structure,
    fitted: Fitted,
    scenario: Scenario,
    /// The fitted model's simulation of the first held-out run, and its comparison.
    holdout_sim: Channels,
    holdout: Comparison,
    /// Its comparison on every held-out run (the first is `holdout`'s run).
    holdouts: Vec<Comparison>,
    /// Mean held-out cost over the runs.
    holdout_cost: f64,
    score: f64,
}

impl Judged {
    fn extra_params(&self) -> usize {
        self.st.params.len() - self.st.n_recal
    }

    fn penalty(&self) -> f64 {
        1.0 + PENALTY * self.extra_params() as f64
    }

    /// Whether any of its effect parameters (not the recalibration) ended at a bound.
    fn effect_at_bound(&self) -> bool {
        self.fitted.at_bound[self.st.n_recal..].iter().any(|&b| b)
    }
}

/// Stage 1's result: what every later stage reads.
#[derive(Clone)]
struct Context<'a> {
    nominal: &'a Scenario,
    opt: &'a Options,
    /// Data-quality findings of every run.
    quality: Vec<quality::Finding>,
    bands: Bands,
    /// Fit runs (windows); the first is the one whose gap is reported in detail.
    fits: Vec<Case>,
    /// Held-out runs; the first is the one whose gap is reported in detail.
    holds: Vec<Case>,
    split: bool,
    static_load: [f64; STATIONS],
    sims: usize,
    /// The logger's filter the model's outputs go through ([`logger`]).
    logger: Option<logger::LoggerFilter>,
    /// The roads estimated from the runs' own channels, fit runs first.
    roads: Vec<EstimatedRoad>,
    /// Each estimated road's run as measured, and the cases it is the road of.
    road_runs: Vec<RoadRun>,
}

/// An estimated road's run as measured (at the analysis rate), and the cases it is the
/// road of: `(true, i)` fit case i, `(false, i)` held-out case i.
type RoadRun = (Arc<MeasuredRun>, Vec<(bool, usize)>);

/// Stage 2's result.
struct NominalGap {
    hold_cmp: Comparison,
    /// The nominal model's cost on each fit run and each held-out run.
    fit_costs: Vec<f64>,
    hold_costs: Vec<f64>,
    gap_fit: Gap,
    gap_holdout: Gap,
    defl_rms: f64,
}

/// Stage 3's result: the null, the single candidates ranked, the combinations.
struct Fits {
    null: Judged,
    ranked: Vec<Judged>,
    /// The best combination beyond the first claimed effect, if one was kept.
    combined: Option<Judged>,
    /// Whether the best single candidate is claimed.
    claimed: bool,
    candidates: Vec<CandidateRow>,
    /// Every structure fitted, the combinations not kept too: where a second round on
    /// the same runs starts each one from ([`fit_stages`]).
    tried: Vec<CandidateRow>,
    /// Each chosen effect's share of the held-out score's fall from the null's, in the
    /// order chosen.
    shares: Vec<(String, f64)>,
}

impl Fits {
    fn chosen(&self) -> &Judged {
        match (&self.combined, self.claimed) {
            (Some(c), _) => c,
            (None, true) => &self.ranked[0],
            (None, false) => &self.null,
        }
    }
}

fn gain(score: f64, base: f64) -> f64 {
    1.0 - score / base
}

/// Diagnoses `nominal` against a fit run and a held-out run (or one run split in time
/// when `holdout` is `None`).
pub fn diagnose(
    nominal: &Scenario,
    fit_run: MeasuredRun,
    holdout: Option<MeasuredRun>,
    opt: &Options,
) -> Result<Diagnosis> {
    diagnose_runs(nominal, vec![fit_run], holdout.into_iter().collect(), opt)
}

/// Diagnoses `nominal` fitted on several runs jointly and judged on several held-out
/// runs (one fit run and none held out: it is split in time). Every run must carry the
/// same sensors. The gap is located in detail on the first fit and first held-out run;
/// every run is scored, and [`Diagnosis::runs`] says on which held-out runs the verdict
/// holds.
pub fn diagnose_runs(
    nominal: &Scenario,
    fit_runs: Vec<MeasuredRun>,
    holdouts: Vec<MeasuredRun>,
    opt: &Options,
) -> Result<Diagnosis> {
    diagnose_again(nominal, fit_runs, holdouts, opt, &[], MAX_ITERATIONS)
}

/// As [`diagnose_runs`], each structure's fit from its own starts taking at most
/// `iterations`, and started from its row in `earlier` (the candidates of a diagnosis
/// of nearly the same runs, [`Diagnosis::candidates`]) alone where it has one: the
/// continuation of that diagnosis once its runs were placed again on their course
/// ([`fit()`] with a warm start). A first pass of fewer iterations and a continued one
/// together cost about what one diagnosis does.
pub fn diagnose_again(
    nominal: &Scenario,
    fit_runs: Vec<MeasuredRun>,
    holdouts: Vec<MeasuredRun>,
    opt: &Options,
    earlier: &[CandidateRow],
    iterations: usize,
) -> Result<Diagnosis> {
    let (cx, ng, fits) = fit_stages(nominal, fit_runs, holdouts, opt, earlier, iterations)?;
    let confidence = confidence(&cx, &fits);
    assemble::assemble(cx, ng, fits, confidence)
}

/// Stages 1–3 ([`prepare`], [`judge_gap`], [`fit_candidates`]). A sensor's polarity
/// and coarse delay are found by the nominal model's correlation with the run. A
/// mechanism the nominal lacks can distort its prediction so far (a stop engaged most
/// of the time) that the run correlates best with it at a lag and with its sign turned
/// — the lag, often, at which a rear station meets the road a front one met — and a
/// normal sensor would be taken for a delayed or flipped one, every candidate then
/// fitted against channels shifted the wrong way. So when the nominal makes any sensor
/// delayed or flipped, the candidates are fitted a second time with every sensor
/// normal, and the two are judged as two hypotheses about the sensors: the one
/// whose chosen structure scores better on the held-out runs stands, and the
/// simulations of both are counted. The second round starts each structure from its
/// first-round fit alone ([`fit()`]'s warm start): the sensors' priors move the fitted
/// physics little, and every start was tried in the first round (on the slowest case
/// of the independent bench, a three-effect truth, the second round took as long as
/// the first, 50 s of a 120 s diagnosis). A real sensor fault survives a better model: when
/// the first round's chosen model, correlated with the first fit run, makes every
/// sensor as the nominal did ([`confirms`]), that round stands at the cost of one
/// simulation.
fn fit_stages<'a>(
    nominal: &'a Scenario,
    fit_runs: Vec<MeasuredRun>,
    holdouts: Vec<MeasuredRun>,
    opt: &'a Options,
    earlier: &[CandidateRow],
    iterations: usize,
) -> Result<(Context<'a>, NominalGap, Fits)> {
    let mut cx = prepare(nominal, fit_runs, holdouts, opt)?;
    if !cx.roads.is_empty() {
        refine_roads(&mut cx)?;
    }
    // the logger's filter, found on the first fit and held-out runs, the same for every run
    let (filter, n) = logger::detect(&cx.fits[0], &cx.holds[0], nominal)?;
    cx.sims += n;
    for c in cx.fits.iter_mut().chain(cx.holds.iter_mut()) {
        c.logger = filter.anti_alias;
    }
    cx.logger = Some(filter);
    let mut ng = judge_gap(&mut cx, None)?;
    let mut fits = fit_candidates(&mut cx, &ng, earlier, iterations)?;
    // a road estimated under the recalibrated model takes up part of a mechanism that
    // model lacks: the roads once more under the model chosen (or, where none was, under
    // the best-ranked single effect as fitted, which is the recalibrated model again when
    // the runs hold no such effect), and every structure fitted again over them, from its
    // fit over the roads before
    let under = if fits.chosen().st.effects.is_empty() {
        fits.ranked.first().map(|j| j.scenario.clone())
    } else {
        Some(fits.chosen().scenario.clone())
    };
    if let Some(under) = under.filter(|_| !cx.roads.is_empty()) {
        roads_under(&mut cx, &under)?;
        ng = judge_gap(&mut cx, None)?;
        fits = fit_candidates(&mut cx, &ng, &fits.tried, iterations)?;
    }
    if !cx.roads.is_empty() {
        let chosen = fits.chosen().scenario.clone();
        road_floors(&mut cx, &chosen)?;
    }
    if cx.fits[0].priors.iter().all(|p| *p == Prior::default()) {
        return Ok((cx, ng, fits));
    }
    let again = cx.fits[0].simulate(&fits.chosen().scenario)?;
    cx.sims += 1;
    if confirms(&cx.fits[0].priors, &cx.fits[0].priors_for(&again)) {
        return Ok((cx, ng, fits));
    }
    // the later stages change a context's priors and its count of simulations only
    let mut normal = cx.clone();
    let priors = vec![Prior::default(); cx.fits[0].priors.len()];
    let ng_normal = judge_gap(&mut normal, Some(&priors))?;
    let fits_normal = fit_candidates(&mut normal, &ng_normal, &fits.tried, iterations)?;
    if fits_normal.chosen().score < fits.chosen().score {
        Ok((normal, ng_normal, fits_normal))
    } else {
        cx.sims = normal.sims;
        Ok((cx, ng, fits))
    }
}

/// Whether the sensors' polarities and coarse delays `later` (found with a fitted
/// model) are those of `first` (found with the nominal): the same polarity, the delay
/// within the fine search's reach ([`FINE_DELAY`]).
fn confirms(first: &[Prior], later: &[Prior]) -> bool {
    first.len() == later.len()
        && first
            .iter()
            .zip(later)
            .all(|(a, b)| a.polarity == b.polarity && (a.delay - b.delay).abs() <= FINE_DELAY)
}

/// The model a first pass over runs placed roughly on their course fits, to place them
/// again: the chosen structure's scenario, each sensor's fitted delay (s), and the
/// candidates' rows to continue from ([`diagnose_again`]). Only the fits of a
/// diagnosis run, each to at most `iterations`; nothing is assembled into a report.
#[derive(Debug, Clone)]
pub struct Placing {
    /// The chosen structure's scenario (recalibration alone when nothing is claimed).
    pub model: Scenario,
    /// Each channel's fitted delay (s), in the runs' channel order.
    pub delays: Vec<f64>,
    /// Every structure fitted, to continue from.
    pub candidates: Vec<CandidateRow>,
}

/// The fits of [`diagnose_again`] alone (see [`Placing`]).
pub fn fit_for_placing(
    nominal: &Scenario,
    fit_runs: Vec<MeasuredRun>,
    holdouts: Vec<MeasuredRun>,
    opt: &Options,
    iterations: usize,
) -> Result<Placing> {
    let (_, _, fits) = fit_stages(nominal, fit_runs, holdouts, opt, &[], iterations)?;
    let chosen = fits.chosen();
    Ok(Placing {
        model: chosen.scenario.clone(),
        delays: chosen.fitted.sensors.iter().map(|s| s.delay).collect(),
        candidates: fits.candidates,
    })
}

/// The highest band centre to analyse: the option, or [`DEFAULT_F_HIGH`] lowered to the
/// highest 1/3-octave centre whose upper edge stays below 0.4·fs, where data loggers'
/// anti-alias filters begin to cut.
fn f_high(opt: &Options, fs: f64) -> f64 {
    opt.f_high.unwrap_or_else(|| {
        let mut k = (10.0 * DEFAULT_F_HIGH.log10()).round() as i32;
        while k > 0 && 10f64.powf((k as f64 + 0.5) / 10.0) >= 0.4 * fs {
            k -= 1;
        }
        frw_core::spectra::nominal_center(10f64.powf(k as f64 / 10.0))
    })
}

/// `run` at the rate the diagnosis analyses it under `opt` ([`RATE_OVER_BAND`] times
/// its highest band): to resample once a run that [`run_cost`] scores many times (it
/// takes it as it is when it is at that rate already).
pub(crate) fn at_analysis_rate(run: MeasuredRun, opt: &Options) -> MeasuredRun {
    let rate = RATE_OVER_BAND * f_high(opt, run.slowest);
    run.at_analysis_rate(rate)
}

/// The cost of `model` on `run` as the diagnosis scores it (its band and analysis
/// rate, warm-up and tail left out, each sensor's polarity and gain fitted): for
/// placing a run on its course by the model's own fit. Without `relative`, each
/// channel's delay is fitted on its own; with `relative` (s, one per channel), each is
/// held at its relative delay plus one delay common to all, the median of the channels'
/// own best delays less their relative ones ([`compare_shifted`]).
pub(crate) fn run_cost(
    model: &Scenario,
    run: MeasuredRun,
    opt: &Options,
    relative: Option<&[f64]>,
) -> Result<f64> {
    let band = Bands {
        f_low: opt.f_low,
        f_high: f_high(opt, run.slowest),
    }
    .edges();
    let run = Arc::new(at_analysis_rate(run, opt));
    let edge = MAX_DELAY + FINE_DELAY;
    let warm = (opt.warmup.max(edge) * run.fs).ceil() as usize;
    let tail = ((edge * run.fs).ceil() as usize + 2).min(run.len);
    let mut case = Case::new(
        run.clone(),
        &model.vehicle.stations,
        warm..run.len - tail,
        opt.dt_max,
        band,
    )?;
    let sim = case.simulate(model)?;
    case.set_priors(&sim);
    let held = relative.map_or(Held::Nothing, Held::Delays);
    Ok(compare_shifted(&case, &sim, held).cost())
}

/// A held-out run compared with its simulation, the sensors as fitted on the fit runs:
/// with their delays shifted by one common delay when the run was placed on a course
/// ([`compare_shifted`]), as they are.
fn held_out(case: &Case, sim: &Channels, sensors: &[compare::Sensor]) -> Comparison {
    match case.run.road {
        RoadInput::Course { .. } => compare_shifted(case, sim, Held::Sensors(sensors)),
        RoadInput::Sampled { .. } | RoadInput::Unknown => {
            compare(case, sim, Held::Sensors(sensors))
        }
    }
}

/// Stage 1: the band, the analysis rate, the scored windows.
fn prepare<'a>(
    nominal: &'a Scenario,
    fit_runs: Vec<MeasuredRun>,
    holdouts: Vec<MeasuredRun>,
    opt: &'a Options,
) -> Result<Context<'a>> {
    nominal.validate()?;
    opt.validate()?;
    if fit_runs.is_empty() {
        return Err(Error::input(
            "the diagnosis needs at least one fit run".into(),
        ));
    }
    let names = |r: &MeasuredRun| r.channels.iter().map(|c| c.0.clone()).collect::<Vec<_>>();
    let first = names(&fit_runs[0]);
    if let Some(r) = fit_runs.iter().chain(&holdouts).find(|r| names(r) != first) {
        return Err(Error::MeasuredData {
            run: r.label.clone(),
            reason: format!(
                "its channels ({}) differ from {}'s ({})",
                names(r).join(", "),
                fit_runs[0].label,
                first.join(", ")
            ),
            hint: "give every run the same sensors".into(),
        });
    }
    // the road channel's own error, and the road as its Wiener estimate, at the logged
    // rate; then data quality, before anything is resampled or fitted
    let estimated = |runs: Vec<MeasuredRun>| -> Vec<MeasuredRun> {
        runs.into_iter()
            .map(MeasuredRun::with_road_estimated)
            .collect()
    };
    let (mut fit_runs, mut holdouts) = (estimated(fit_runs), estimated(holdouts));
    let mut quality = vec![];
    let mut masks_of = |runs: &mut Vec<MeasuredRun>| -> Vec<Vec<Vec<[f64; 2]>>> {
        runs.iter_mut()
            .map(|r| {
                let (f, m) = quality::inspect(r);
                quality.extend(f);
                m
            })
            .collect()
    };
    let mut fit_masks = masks_of(&mut fit_runs);
    let mut hold_masks = masks_of(&mut holdouts);
    let n_ch = first.len();
    // the comparison widens each mask as `Case::exclude` does
    let smear = case::mask_smear(gap::lower_edge(opt.f_low));
    let dropped: Vec<bool> = (0..n_ch)
        .map(|c| {
            fit_runs
                .iter()
                .zip(&fit_masks)
                .chain(holdouts.iter().zip(&hold_masks))
                .any(|(r, m)| {
                    let span = [r.t0, r.t0 + r.duration()];
                    quality::masked_share(&m[c], span, smear) > quality::DROP_FRACTION
                })
        })
        .collect();
    if dropped.iter().all(|&d| d) {
        return Err(Error::MeasuredData {
            run: fit_runs[0].label.clone(),
            reason: "every channel is more than half clipped or stuck".into(),
            hint: "check the sensors' ranges and wiring; the data-quality notes name each channel"
                .into(),
        });
    }
    for q in &mut quality {
        if dropped[first
            .iter()
            .position(|n| *n == q.channel)
            .expect("a channel")]
            && q.action == quality::Action::Masked
        {
            q.action = quality::Action::Dropped;
        }
    }
    for (r, m) in fit_runs
        .iter_mut()
        .zip(&mut fit_masks)
        .chain(holdouts.iter_mut().zip(&mut hold_masks))
    {
        r.drop_channels(&dropped);
        let mut keep = dropped.iter().map(|d| !d);
        m.retain(|_| keep.next().expect("one per channel"));
    }
    let slowest = fit_runs
        .iter()
        .chain(&holdouts)
        .map(|r| r.slowest)
        .fold(f64::INFINITY, f64::min);
    let bands = Bands {
        f_low: opt.f_low,
        f_high: f_high(opt, slowest),
    };
    let band = bands.edges();
    let upper = band.1;
    let rate = RATE_OVER_BAND * bands.f_high;
    let check_run = |r: &MeasuredRun, start: usize, end: usize| -> Result<()> {
        if upper >= r.slowest / 2.0 {
            return Err(Error::MeasuredData {
                run: r.label.clone(),
                reason: format!(
                    "sampled at {:.1} Hz, too slow for bands up to {} Hz",
                    r.slowest, bands.f_high
                ),
                hint: format!(
                    "lower the highest band (f_high) below {:.1} Hz, or leave it unset to follow the rate",
                    gap::lower_edge(r.slowest / 2.0)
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
                hint: "give a longer run, or raise the lowest band (f_low)".into(),
            });
        }
        Ok(())
    };
    for r in fit_runs.iter().chain(&holdouts) {
        if upper >= r.slowest / 2.0 {
            check_run(r, 0, r.len)?;
        }
    }
    // delays of up to ±MAX_DELAY wrap around the record's ends: keep them out
    let edge = MAX_DELAY + FINE_DELAY;
    let warm = |r: &MeasuredRun| (opt.warmup.max(edge) * r.fs).ceil() as usize;
    let tail = |r: &MeasuredRun| ((edge * r.fs).ceil() as usize + 2).min(r.len);
    let stations = nominal.vehicle.stations;
    // the road, where it is unknown or is to be estimated, from each run's own channels
    // with the nominal model's parameters held (the held-out run's as well: no road is
    // fitted to a candidate), at the analysis rate; [`refine_roads`] estimates them again
    // with the recalibrated model
    let mut roads = Vec::new();
    let mut road_runs = Vec::new();
    let mut estimated_road = |r: MeasuredRun, cases: Vec<(bool, usize)>| -> Result<MeasuredRun> {
        let r = r.at_analysis_rate(rate);
        if matches!(r.road, RoadInput::Unknown) || opt.road == RoadSource::Estimate {
            let (road, run) = road_estimated(&r, nominal, opt, band, warm(&r)..r.len - tail(&r))?;
            roads.push(road);
            road_runs.push((Arc::new(r), cases));
            return Ok(run);
        }
        Ok(r)
    };
    let split = holdouts.is_empty() && fit_runs.len() == 1;
    let fit_runs = fit_runs
        .into_iter()
        .enumerate()
        .map(|(i, r)| {
            let cases = if split {
                vec![(true, 0), (false, 0)]
            } else {
                vec![(true, i)]
            };
            estimated_road(r, cases)
        })
        .collect::<Result<Vec<_>>>()?;
    let holdouts = holdouts
        .into_iter()
        .enumerate()
        .map(|(i, r)| estimated_road(r, vec![(false, i)]))
        .collect::<Result<Vec<_>>>()?;
    let whole = |(r, masks): (MeasuredRun, Vec<Vec<[f64; 2]>>)| -> Result<Case> {
        let r = Arc::new(r.at_analysis_rate(rate));
        let w = warm(&r)..r.len - tail(&r);
        check_run(&r, w.start, w.end)?;
        let mut case = Case::new(r, &stations, w, opt.dt_max, band)?;
        case.exclude(&masks)?;
        Ok(case)
    };
    let (fits, holds) = if split {
        let run = Arc::new(
            fit_runs
                .into_iter()
                .next()
                .expect("one run")
                .at_analysis_rate(rate),
        );
        let cut = (opt.split * run.len as f64) as usize;
        let fw = warm(&run)..cut;
        let hw = cut..run.len - tail(&run);
        check_run(&run, fw.start, fw.end)?;
        check_run(&run, hw.start, hw.end)?;
        let masks = &fit_masks[0];
        let mut f = Case::new(run.clone(), &stations, fw, opt.dt_max, band)?;
        let mut h = Case::new(run, &stations, hw, opt.dt_max, band)?;
        f.exclude(masks)?;
        h.exclude(masks)?;
        (vec![f], vec![h])
    } else if holdouts.is_empty() {
        return Err(Error::input(
            "several fit runs need at least one held-out run".into(),
        ));
    } else {
        (
            fit_runs
                .into_iter()
                .zip(fit_masks)
                .map(whole)
                .collect::<Result<Vec<_>>>()?,
            holdouts
                .into_iter()
                .zip(hold_masks)
                .map(whole)
                .collect::<Result<Vec<_>>>()?,
        )
    };
    let static_load = OperatingPoint::solve(&nominal.vehicle, &[nominal.wheel.law()?; STATIONS])
        .map(|op| op.static_load)
        .unwrap_or([nominal.vehicle.total_weight() / STATIONS as f64; STATIONS]);
    Ok(Context {
        nominal,
        opt,
        quality,
        bands,
        fits,
        holds,
        split,
        static_load,
        sims: 0,
        logger: None,
        roads,
        road_runs,
    })
}

/// The road of `run` (at the analysis rate) estimated from its channels under `model`,
/// with the run's measured road, if it has one, set against it over samples `window`;
/// and the run over the estimate.
fn road_estimated(
    run: &MeasuredRun,
    model: &Scenario,
    opt: &Options,
    band: (f64, f64),
    window: std::ops::Range<usize>,
) -> Result<(EstimatedRoad, MeasuredRun)> {
    let estimate = road_estimate::estimate(run, model, opt.dt_max, band)?;
    let against_measured = (!matches!(run.road, RoadInput::Unknown)).then(|| {
        road_estimate::compare_roads(&run.road_front(), &estimate.front, run.fs, band, window)
    });
    let over = estimate.applied(run);
    Ok((
        EstimatedRoad {
            estimate,
            against_measured,
        },
        over,
    ))
}

/// The estimated roads again, [`ROAD_ROUNDS`] times, each under the model recalibrated
/// on the fit runs over the roads before it: the road and the base parameters fitted in
/// turn (the errors-in-variables fit), the held-out runs' roads estimated with the
/// parameters held as the fit runs left them.
fn refine_roads(cx: &mut Context) -> Result<()> {
    let nominal = cx.nominal;
    let n_recal = candidates::recal_params(nominal).len();
    for _ in 0..ROAD_ROUNDS {
        let st = Structure::new(nominal, &[], 0.01);
        let fitted = fit(
            &st,
            nominal,
            &cx.fits,
            &vec![1.0; n_recal],
            None,
            MAX_ITERATIONS,
        )
        .ok_or_else(|| diverged("recalibration"))?;
        cx.sims += fitted.simulations;
        roads_under(cx, &st.scenario(nominal, &fitted.values))?;
    }
    Ok(())
}

/// What each estimated road leaves on its held-out cases when the model is right: the
/// channels `model` makes on the estimated road, their road estimated again from them
/// alone under `model`, and each channel's difference between `model` on the one road and
/// on the other (NMSE units over the case's window and band): the estimate's own floor,
/// which the residual tests add to the texture's ([`texture::floor`]).
fn road_floors(cx: &mut Context, model: &Scenario) -> Result<()> {
    let (opt, stations) = (cx.opt, cx.nominal.vehicle.stations);
    let holds = &cx.holds;
    let floors: Vec<Option<(usize, Vec<f64>)>> = cx
        .road_runs
        .par_iter()
        .map(|(_, cases)| {
            let Some(&(_, i)) = cases.iter().find(|c| !c.0) else {
                return Ok(None);
            };
            let case = &holds[i];
            let plain = case.simulate(model)?;
            let run = &case.run;
            let synthetic = MeasuredRun {
                channels: run
                    .channels
                    .iter()
                    .zip(&run.sensors)
                    .map(|((name, _), s)| (name.clone(), s.si_over(&plain, &run.travel)))
                    .collect(),
                road: RoadInput::Unknown,
                ..(**run).clone()
            };
            let again = road_estimate::estimate(&synthetic, model, opt.dt_max, case.band)?;
            let other = case.on_road_of(Arc::new(again.applied(run)), &stations)?;
            let sim = other.simulate(model)?;
            let floor = (0..case.measured.len())
                .map(|c| {
                    let (a, _) = case.simulated(&plain, c);
                    let (b, _) = case.simulated(&sim, c);
                    let e: f64 = case.window.clone().map(|k| (a[k] - b[k]).powi(2)).sum();
                    e / case.energy[c]
                })
                .collect();
            Ok(Some((i, floor)))
        })
        .collect::<Result<_>>()?;
    for (i, floor) in floors.into_iter().flatten() {
        cx.sims += 2;
        cx.holds[i].road_floor = floor;
    }
    Ok(())
}

/// Every estimated road estimated again under `model`, on all threads, and the cases
/// it is the road of moved onto it.
fn roads_under(cx: &mut Context, model: &Scenario) -> Result<()> {
    let (opt, stations) = (cx.opt, cx.nominal.vehicle.stations);
    let runs: Vec<(EstimatedRoad, Arc<MeasuredRun>)> = cx
        .road_runs
        .par_iter()
        .map(|(run, cases)| {
            let case = if cases[0].0 {
                &cx.fits[cases[0].1]
            } else {
                &cx.holds[cases[0].1]
            };
            let (road, over) = road_estimated(run, model, opt, case.band, case.window.clone())?;
            Ok((road, Arc::new(over)))
        })
        .collect::<Result<_>>()?;
    for (k, (road, over)) in runs.into_iter().enumerate() {
        for &(fit_side, i) in &cx.road_runs[k].1 {
            let slot = if fit_side {
                &mut cx.fits[i]
            } else {
                &mut cx.holds[i]
            };
            *slot = slot.on_road_of(over.clone(), &stations)?;
        }
        cx.roads[k] = road;
    }
    Ok(())
}

/// Stage 2: the nominal model on both runs, the sensors' polarity and coarse delay, and
/// where the gap lies.
fn judge_gap(cx: &mut Context, priors: Option<&[Prior]>) -> Result<NominalGap> {
    let fit_sims = cx
        .fits
        .iter()
        .map(|c| c.simulate(cx.nominal))
        .collect::<Result<Vec<_>>>()?;
    let hold_sims = cx
        .holds
        .iter()
        .map(|c| c.simulate(cx.nominal))
        .collect::<Result<Vec<_>>>()?;
    cx.sims += fit_sims.len() + hold_sims.len();
    for (case, sim) in cx.fits.iter().zip(&fit_sims) {
        compare::check_units(case, sim)?;
    }
    // polarity and delay belong to the sensor: found on the first fit run, used on all
    match priors {
        Some(p) => cx.fits[0].priors = p.to_vec(),
        None => cx.fits[0].set_priors(&fit_sims[0]),
    }
    let priors = cx.fits[0].priors.clone();
    for c in cx.fits.iter_mut().chain(cx.holds.iter_mut()) {
        c.priors = priors.clone();
    }
    let fit_cmps: Vec<Comparison> = cx
        .fits
        .iter()
        .zip(&fit_sims)
        .map(|(c, s)| compare(c, s, Held::Nothing))
        .collect();
    let sensors = compare::Sensor::pooled(&fit_cmps);
    let hold_cmps: Vec<Comparison> = cx
        .holds
        .iter()
        .zip(&hold_sims)
        .map(|(c, s)| held_out(c, s, &sensors))
        .collect();
    let gap_fit = locate(
        &cx.fits[0],
        &fit_cmps[0],
        &fit_sims[0],
        &cx.static_load,
        cx.bands,
    )?;
    let gap_holdout = locate(
        &cx.holds[0],
        &hold_cmps[0],
        &hold_sims[0],
        &cx.static_load,
        cx.bands,
    )?;
    let defl_rms = (1..=STATIONS)
        .map(|i| {
            frw_core::spectra::rms(
                &fit_sims[0].get(&format!("defl_{i}")).expect("dictionary")
                    [cx.fits[0].window.clone()],
            )
        })
        .sum::<f64>()
        / STATIONS as f64;
    let fit_costs = fit_cmps.iter().map(Comparison::cost).collect();
    let hold_costs = hold_cmps.iter().map(Comparison::cost).collect();
    Ok(NominalGap {
        hold_cmp: hold_cmps.into_iter().next().expect("one held-out run"),
        fit_costs,
        hold_costs,
        gap_fit,
        gap_holdout,
        defl_rms,
    })
}

/// Stage 3: the null, every single candidate, then combinations on top of the winner.
fn fit_candidates(
    cx: &mut Context,
    ng: &NominalGap,
    earlier: &[CandidateRow],
    iterations: usize,
) -> Result<Fits> {
    let (nominal, opt) = (cx.nominal, cx.opt);
    let (fit_cases, hold_cases) = (&cx.fits, &cx.holds);
    // a structure's fit under way, from its starts (or its earlier row's values)
    let start = |effects: &[Effect], lead: &[f64]| -> Option<(Structure, Descent)> {
        let st = Structure::new(nominal, effects, ng.defl_rms);
        let warm: Option<Vec<f64>> = earlier
            .iter()
            .find(|r| r.name == st.name())
            .filter(|r| {
                r.params.len() == st.params.len()
                    && r.params.iter().zip(&st.params).all(|(a, b)| a.key == b.key)
            })
            .map(|r| r.params.iter().map(|p| p.value).collect());
        // a combination starts from the fitted structure it grows: it needs fewer steps
        let most = if effects.len() > 1 {
            iterations.min(COMBINE_ITERATIONS)
        } else {
            iterations
        };
        let d = Descent::start(
            &st,
            nominal,
            fit_cases,
            starts(&st, lead, warm.as_deref(), most),
        )?;
        Some((st, d))
    };
    // a fit as it stands, judged on the held-out runs
    let judged = |st: Structure, fitted: Fitted| -> Option<Judged> {
        let scenario = st.scenario(nominal, &fitted.values);
        let mut holdout_sim = None;
        let mut holdouts = Vec::with_capacity(hold_cases.len());
        for case in hold_cases {
            let sim = case.simulate(&scenario).ok()?;
            holdouts.push(held_out(case, &sim, &fitted.sensors));
            holdout_sim.get_or_insert(sim);
        }
        let holdout_cost =
            holdouts.iter().map(Comparison::cost).sum::<f64>() / holdouts.len() as f64;
        let k = st.params.len() - st.n_recal;
        let score = holdout_cost * (1.0 + PENALTY * k as f64);
        Some(Judged {
            st,
            fitted,
            scenario,
            holdout_sim: holdout_sim?,
            holdout: holdouts[0].clone(),
            holdouts,
            holdout_cost,
            score,
        })
    };
    let judge = |effects: &[Effect], lead: &[f64]| -> Option<Judged> {
        let (st, mut d) = start(effects, lead)?;
        d.run(&st, nominal, fit_cases, usize::MAX);
        let fitted = d.fitted(&st, fit_cases);
        judged(st, fitted)
    };
    let spent = |js: &[Judged]| {
        js.iter()
            .map(|j| j.fitted.simulations + j.holdouts.len())
            .sum::<usize>()
    };
    let n_recal = candidates::recal_params(nominal).len();
    let null = judge(&[], &vec![1.0; n_recal]).ok_or_else(|| diverged("recalibration"))?;
    let mut sims = spent(std::slice::from_ref(&null));
    let recal0: Vec<f64> = null.fitted.values[..n_recal].to_vec();
    let wanted = |e: &Effect| opt.only.is_empty() || opt.only.contains(e);
    let mut candidates = vec![row(&null, null.score)];
    let mut ranked: Vec<Judged> = Effect::ALL
        .into_iter()
        .filter(|e| wanted(e) && e.applies(nominal, &[]))
        .collect::<Vec<_>>()
        .into_par_iter()
        .filter_map(|e| judge(&[e], &recal0))
        .collect();
    sims += spent(&ranked);
    ranked.sort_by(|a, b| a.score.total_cmp(&b.score));
    candidates.extend(ranked.iter().map(|j| row(j, null.score)));
    let claimed = ranked
        .first()
        .is_some_and(|b| gain(b.score, null.score) >= opt.threshold);

    // combinations: only effects that helped on their own, or that apply only on top
    // of those chosen (contact loss after preload), can pay for their parameters
    let helped: Vec<Effect> = ranked
        .iter()
        .filter(|j| j.score < null.score)
        .map(|j| j.st.effects[0])
        .collect();
    // a channel the chosen structure leaves above its floor (judged as the verdict
    // judges: its floors and its residual tests): while one does, every effect is tried
    // on top, those that did not help alone too (their single fits were judged against
    // the first effect's whole gap, so their order says nothing of what they add to it;
    // each combination starts from the fitted structure, so it costs a few iterations),
    // and a smaller gain keeps one
    let (static_load, bands) = (cx.static_load, cx.bands);
    let leaves_unfit = |j: &Judged| leaves_unfit(&hold_cases[0], j, ng, &static_load, bands, opt);
    let worth = |e: &Effect, chosen: &[Effect], open: bool| {
        wanted(e)
            && e.applies(nominal, chosen)
            && (open || helped.contains(e) || !e.applies(nominal, &[]))
    };
    let mut combined: Option<Judged> = None;
    let mut tried = candidates.clone();
    let mut steps = vec![];
    if claimed {
        let first = &ranked[0];
        let mut effects = first.st.effects.clone();
        let mut score = first.score;
        // each combination starts from the structure it grows: its every fitted value
        let mut values = first.fitted.values.clone();
        steps.push((
            first.st.effects[0].name().to_string(),
            null.score - first.score,
        ));
        let mut open = leaves_unfit(first);
        while effects.len() < opt.max_effects {
            // every combination of the round takes SCREEN_ITERATIONS and is judged on
            // the held-out runs there; the SCREEN_KEEP best of those not yet done, and
            // any still descending, go on
            let screen: Vec<(Judged, Descent)> = Effect::ALL
                .into_iter()
                .filter(|e| worth(e, &effects, open))
                .collect::<Vec<_>>()
                .into_par_iter()
                .filter_map(|e| {
                    let (st, mut d) = start(&[effects.as_slice(), &[e]].concat(), &values)?;
                    d.run(&st, nominal, fit_cases, SCREEN_ITERATIONS);
                    let fitted = d.fitted(&st, fit_cases);
                    Some((judged(st, fitted)?, d))
                })
                .collect();
            let mut going: Vec<usize> =
                (0..screen.len()).filter(|&i| !screen[i].1.done()).collect();
            going.sort_by(|&a, &b| screen[a].0.score.total_cmp(&screen[b].0.score));
            let best: Vec<usize> = going.iter().copied().take(SCREEN_KEEP).collect();
            going.retain(|&i| best.contains(&i) || screen[i].1.last_gain() >= SCREEN_DESCENDING);
            let screening = going.len() * hold_cases.len();
            let more: Vec<Judged> = screen
                .into_par_iter()
                .enumerate()
                .filter_map(|(i, (j, mut d))| {
                    if !going.contains(&i) {
                        return Some(j);
                    }
                    d.run(&j.st, nominal, fit_cases, usize::MAX);
                    let fitted = d.fitted(&j.st, fit_cases);
                    judged(j.st, fitted)
                })
                .collect();
            sims += spent(&more) + screening;
            tried.extend(more.iter().map(|j| row(j, score)));
            let Some(top) = more.into_iter().min_by(|a, b| a.score.total_cmp(&b.score)) else {
                break;
            };
            candidates.push(row(&top, score));
            let needed = if open { MORE_THRESHOLD } else { opt.threshold };
            if gain(top.score, score) < needed {
                break;
            }
            steps.push((
                top.st.effects.last().expect("one more").name().to_string(),
                score - top.score,
            ));
            effects = top.st.effects.clone();
            score = top.score;
            values = top.fitted.values.clone();
            open = leaves_unfit(&top);
            combined = Some(top);
        }
    }
    let total: f64 = steps.iter().map(|s| s.1).sum();
    let shares = steps
        .into_iter()
        .map(|(name, d)| (name, if total > 0.0 { d / total } else { 0.0 }))
        .collect();
    cx.sims += sims;
    Ok(Fits {
        null,
        ranked,
        combined,
        claimed,
        candidates,
        tried,
        shares,
    })
}

/// Whether structure `j` leaves a channel of held-out `case` unfit as the verdict judges
/// it: each channel's floor the least of the nominal model's incoherent part and `j`'s
/// own, and every residual test, with the texture floor.
fn leaves_unfit(
    case: &Case,
    j: &Judged,
    ng: &NominalGap,
    static_load: &[f64; STATIONS],
    bands: Bands,
    opt: &Options,
) -> bool {
    let Ok(mut own) = locate(case, &j.holdout, &j.holdout_sim, static_load, bands) else {
        return false;
    };
    for (ch, nominal) in own.channels.iter_mut().zip(&ng.gap_holdout.channels) {
        ch.floor = ch.floor.min(nominal.floor);
    }
    let incoherent: Vec<f64> = own.channels.iter().map(|c| c.floor).collect();
    let checks = residual::check(
        case,
        &j.holdout,
        &j.holdout_sim,
        None,
        &incoherent,
        &residual::described_floors(case),
        &texture::floor(case, &j.scenario, &j.holdout_sim),
    );
    !verdict::unfit(&own, &checks, opt.unexplained).is_empty()
}

/// Each channel's (residual, variance) sums in `k` held-out segments.
fn seg_costs(case: &Case, cmp: &Comparison, k: usize) -> Vec<Vec<(f64, f64)>> {
    let w = &case.window;
    let len = w.len() / k;
    (0..case.measured.len())
        .map(|c| {
            let m = &case.measured[c];
            (0..k)
                .map(|s| {
                    let r = w.start + s * len..w.start + (s + 1) * len;
                    let r: Vec<usize> = r.filter(|&i| case.kept(c, i)).collect();
                    let rss: f64 = r
                        .iter()
                        .map(|&i| (m[i] - cmp.predicted[c][i]).powi(2))
                        .sum();
                    let e: f64 = r.iter().map(|&i| (m[i] - case.mean[c]).powi(2)).sum();
                    (rss, e)
                })
                .collect()
        })
        .collect()
}

/// The cost over segments `pick` (with repeats) from [`seg_costs`].
fn boot_cost(case: &Case, seg: &[Vec<(f64, f64)>], pick: &[usize]) -> f64 {
    let per_channel: Vec<f64> = seg
        .iter()
        .map(|ch| {
            let (r, e) = pick
                .iter()
                .fold((0.0, 0.0), |(r, e), &s| (r + ch[s].0, e + ch[s].1));
            r / e
        })
        .collect();
    case.weighted(&per_channel)
}

/// Stage 5's result: the agreement of the resamples with the first answer, and each
/// hypothesis's weight.
struct Confidence {
    /// Share of resamples in which the first answer (the winner claimed, or nothing
    /// claimed) holds.
    agree: f64,
    /// Each hypothesis's share of the resamples it wins ([`Weight`]), in the order of
    /// the candidate table: the null first, the single effects, then the combination.
    weights: Vec<(String, f64)>,
}

/// Stage 5: the bootstrap over held-out segments. In each resample the selection is
/// made again as stage 4 makes it — the best single candidate by penalised cost,
/// claimed only at the claim threshold over the null, the combination kept only at
/// [`MORE_THRESHOLD`] over its first effect — and the hypothesis it selects is counted.
/// A hypothesis's weight is its share of the resamples: held-out evidence only, and
/// the resampled unit is a segment (a tenth of a run by default, seconds long), so the
/// residuals' correlation within a segment is kept whole rather than counted as
/// independent samples.
fn confidence(cx: &Context, fits: &Fits) -> Confidence {
    let opt = cx.opt;
    let per_run = opt.segments.max(2);
    // every held-out run's segments, pooled
    let pooled = |j: &Judged| -> Vec<Vec<(f64, f64)>> {
        let mut out: Vec<Vec<(f64, f64)>> = vec![vec![]; cx.holds[0].measured.len()];
        for (case, cmp) in cx.holds.iter().zip(&j.holdouts) {
            for (o, s) in out.iter_mut().zip(seg_costs(case, cmp, per_run)) {
                o.extend(s);
            }
        }
        out
    };
    let k = per_run * cx.holds.len();
    let null_seg = pooled(&fits.null);
    let segs: Vec<_> = fits
        .ranked
        .iter()
        .map(|j| (pooled(j), j.penalty()))
        .collect();
    let combined = fits.combined.as_ref().map(|j| (pooled(j), j.penalty()));
    let mut rng = ChaCha20Rng::seed_from_u64(opt.seed);
    let mut agree = 0usize;
    // wins: the null, each single candidate, the combination
    let mut wins = vec![0usize; fits.ranked.len() + 2];
    for _ in 0..opt.bootstrap {
        let pick: Vec<usize> = (0..k).map(|_| rng.random_range(0..k)).collect();
        let n0 = boot_cost(&cx.holds[0], &null_seg, &pick);
        let scores: Vec<f64> = segs
            .iter()
            .map(|(s, p)| boot_cost(&cx.holds[0], s, &pick) * p)
            .collect();
        let best = scores
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .map(|(i, &s)| (i, gain(s, n0)));
        let same = match (fits.claimed, best) {
            (true, Some((0, g))) => g >= opt.threshold,
            (false, Some((_, g))) => g < opt.threshold,
            (false, None) => true,
            _ => false,
        };
        agree += usize::from(same);
        let won = match best {
            Some((i, g)) if g >= opt.threshold => {
                let grows = i == 0
                    && combined.as_ref().is_some_and(|(s, p)| {
                        gain(boot_cost(&cx.holds[0], s, &pick) * p, scores[0]) >= MORE_THRESHOLD
                    });
                if grows { wins.len() - 1 } else { 1 + i }
            }
            _ => 0,
        };
        wins[won] += 1;
    }
    let n = opt.bootstrap.max(1) as f64;
    let mut weights = vec![(fits.null.st.name(), wins[0] as f64 / n)];
    weights.extend(
        fits.ranked
            .iter()
            .zip(&wins[1..])
            .map(|(j, &w)| (j.st.name(), w as f64 / n)),
    );
    if let Some(c) = &fits.combined {
        weights.push((c.st.name(), wins[wins.len() - 1] as f64 / n));
    }
    Confidence {
        agree: agree as f64 / n,
        weights,
    }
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
            interval: f.interval[k],
            identified: f.identified[k],
            at_bound: f.at_bound[k],
        })
        .collect()
}

/// The candidate table's row of `j`, its gain taken over `base` (the score of the
/// structure it extends).
fn row(j: &Judged, base: f64) -> CandidateRow {
    CandidateRow {
        name: j.st.name(),
        extra_params: j.extra_params(),
        fit_cost: j.fitted.cost,
        holdout_cost: j.holdout_cost,
        score: j.score,
        gain: gain(j.score, base),
        params: rows(&j.st, &j.fitted),
        simulations: j.fitted.simulations,
    }
}

fn diverged(what: &str) -> Error {
    Error::input(format!(
        "the {what} fit could not simulate the nominal model on the measured road; check the scenario and the run's speed"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fitted_model_confirms_the_priors_only_with_the_same_polarity_and_near_delay() {
        let p = |delay, polarity| Prior { delay, polarity };
        let first = [p(0.0, 1.0), p(0.2, -1.0)];
        assert!(confirms(&first, &first));
        // within the fine search either way
        assert!(confirms(&first, &[p(0.005, 1.0), p(0.195, -1.0)]));
        // a sign the better model no longer turns, or a lag beyond the fine search
        assert!(!confirms(&first, &[p(0.0, 1.0), p(0.2, 1.0)]));
        assert!(!confirms(&first, &[p(0.0, 1.0), p(0.0, -1.0)]));
        assert!(!confirms(
            &first,
            &[p(0.0, 1.0), p(0.2 + 2.0 * FINE_DELAY, -1.0)]
        ));
        assert!(!confirms(&first, &first[..1]));
    }
}
