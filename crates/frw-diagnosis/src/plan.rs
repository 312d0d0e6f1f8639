//! The next test: when the runs leave the leading hypotheses close, or a value not
//! identified, which test the user could run would tell them apart best.
//!
//! Each candidate condition the [`Plan`] allows (a road class, a speed, optionally a
//! half-round obstacle, optionally the channels that could be added) is simulated under
//! each leading hypothesis — its fitted values, and [`Plan::draws`] draws from their
//! intervals — on one common road (the same seed for every hypothesis, so that the
//! differences come from the hypotheses and not from the road). Per channel, the
//! hypotheses' mean predictions are compared after each channel's gain and offset are
//! fitted away, as the diagnosis fits them. They are predicted on the road as the test
//! would measure it (known to 0.4 of the rate, as a logged road is), and the difference
//! is set against what blurs it: the spread of each hypothesis's own draws, the channel's
//! noise floor (its share of the channel's variance measured on the held-out run,
//! [`Evidence::channels`]), and what the road's texture beyond that resolution does to
//! the channel, which no prediction on the measured road carries (the difference between
//! the run on the whole road and on the measured one). The
//! **separation** of a candidate is the sum over channels of that ratio: 1 is a
//! difference as large as the noise, the spread and the blur together; the candidates
//! are ranked by it.
//!
//! Predictions that differ are not yet a test that settles: the test's own diagnosis must
//! also recover the hypothesis that is true from its runs, and where a hypothesis is far
//! from the nominal model (a stop engaged most of the time, on a rough road) its fit can
//! end in another basin, or take a mechanism for another. So the best-ranked conditions
//! are **rehearsed** ([`Plan::rehearse`] of them, a condition whose rehearsal failed
//! not tried again with fewer channels): under each leading hypothesis, with its fitted
//! values, the test is made as a twin ([`crate::twin::make_case`]: two runs on roads of
//! their own, sensors as a logger's, noise at the runs' measured floor) and diagnosed as
//! the measured test would be. A condition **settles** when every hypothesis's twin is
//! diagnosed as that hypothesis with a weight of at least [`SETTLED`] (they are
//! rehearsed one after another, the one with the most effects first and one whose twin
//! failed at an earlier condition before it, and the first twin not recovered ends the
//! condition's rehearsal); the first that does is recommended (moved to the top of the
//! ranking). When none of those rehearsed does, the ranking stands, and each
//! rehearsal's answers say why.

use std::sync::Arc;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::diagnose::candidates::{Effect, Structure};
use crate::diagnose::compare::shaped;
use crate::diagnose::limits::Limits;
use crate::diagnose::measured::MeasuredRun;
use crate::diagnose::report::{CandidateRow, Diagnosis, OUTSIDE, Weight};
use crate::diagnose::{Options, diagnose};
use crate::error::{Error, Result};
use crate::twin::{Hidden, RECORDABLE, TwinOptions, make_case};
use frw_core::channels::Channels;
use frw_core::road::{Obstacle, Profile, RoadClass};
use frw_core::scenario::Scenario;
use frw_core::simulate::Simulation;
use rand::SeedableRng;
use rand_chacha::ChaCha20Rng;
use rand_distr::{Distribution, StandardNormal};

/// The conditions a next test may vary (the `[plan]` of a plan file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Plan {
    /// Road classes the test may drive (ISO 8608).
    pub classes: Vec<RoadClass>,
    /// Speeds it may drive at (m/s).
    pub speeds: Vec<f64>,
    /// Heights (m) of a half-round obstacle that may be laid on the road, 20 m into the
    /// run (each is a candidate beside the plain road).
    pub obstacles: Vec<f64>,
    /// Channels that could be added to those logged (every candidate is also tried with
    /// them all added).
    pub channels: Vec<String>,
    /// Duration of the test run (s).
    pub duration: f64,
    /// Leading hypotheses compared, by weight.
    pub hypotheses: usize,
    /// Draws of each hypothesis's values from their intervals.
    pub draws: usize,
    /// Seed of the test road and of the draws.
    pub seed: u64,
    /// Best-ranked conditions rehearsed as twins and diagnosed before one is recommended
    /// (0: none, the ranking alone).
    pub rehearse: usize,
    /// Sample rate of the test's logger (Hz), for its rehearsal.
    pub rate: f64,
}

/// The top weight a rehearsal's diagnosis must give the hypothesis it was simulated
/// under: the weight whose calls are right nine times in ten and more
/// (`docs/benchmarks.md`, the weights' reliability).
pub const SETTLED: f64 = 0.9;

impl Default for Plan {
    fn default() -> Self {
        Plan {
            classes: vec![RoadClass::C, RoadClass::D, RoadClass::E],
            speeds: vec![5.0, 10.0, 15.0, 20.0],
            obstacles: vec![],
            channels: vec![],
            duration: 60.0,
            hypotheses: 2,
            draws: 4,
            seed: 7,
            rehearse: 2,
            rate: 200.0,
        }
    }
}

impl Plan {
    /// Checks the plan; the message names the key.
    pub fn validate(&self) -> Result<()> {
        let bad = |key: &str, want: &str| Err(Error::input(format!("plan `{key}`: {want}")));
        if self.classes.is_empty() {
            return bad(
                "classes",
                "give at least one road class, e.g. [\"C\", \"D\"]",
            );
        }
        if self.speeds.is_empty() || self.speeds.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return bad("speeds", "give positive speeds in m/s");
        }
        if self
            .obstacles
            .iter()
            .any(|h| !(h.is_finite() && *h > 0.0 && *h < 1.0))
        {
            return bad("obstacles", "give half-round heights in m, between 0 and 1");
        }
        if !(self.duration >= 24.0 && self.duration <= 600.0) {
            return bad(
                "duration",
                "give 24 to 600 s (the test's diagnosis scores 20 s between its 3 s warm-up and its tail)",
            );
        }
        if self.hypotheses < 2 {
            return bad("hypotheses", "compare at least 2");
        }
        if !(self.rate >= 50.0 && self.rate <= 5000.0) {
            return bad("rate", "give the test logger's rate, 50 to 5000 Hz");
        }
        if self.rehearse > 6 {
            return bad(
                "rehearse",
                "give 0 to 6 (each rehearsal is two diagnoses or more)",
            );
        }
        Ok(())
    }
}

/// One channel's noise floor: its share of the channel's variance no model explains.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChannelFloor {
    /// Channel (dictionary name).
    pub channel: String,
    /// Noise floor (fraction of the channel's variance).
    pub floor: f64,
}

/// What a next test is planned from: the candidates fitted, their weights, and the
/// channels logged with their noise floors. It is read from a diagnosis report as
/// `--json` writes it (Python's `Diagnosis.next_test` passes its report), or taken from
/// a [`Diagnosis`] by [`Evidence::of`].
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(from = "Reported")]
pub struct Evidence {
    /// Every candidate fitted, with its values and their intervals.
    pub candidates: Vec<CandidateRow>,
    /// Each hypothesis's weight.
    pub weights: Vec<Weight>,
    /// The channels logged, with their noise floors on the held-out run.
    pub channels: Vec<ChannelFloor>,
}

impl Evidence {
    /// The evidence of diagnosis `d`.
    pub fn of(d: &Diagnosis) -> Self {
        Evidence {
            candidates: d.candidates.clone(),
            weights: d.verdict.weights.clone(),
            channels: d
                .gap_holdout
                .channels
                .iter()
                .map(|c| ChannelFloor {
                    channel: c.channel.clone(),
                    floor: c.floor,
                })
                .collect(),
        }
    }
}

/// The parts of a diagnosis report that make its [`Evidence`] (every other key is
/// ignored).
#[derive(Deserialize)]
struct Reported {
    candidates: Vec<CandidateRow>,
    verdict: ReportedVerdict,
    gap_holdout: ReportedGap,
}

#[derive(Deserialize)]
struct ReportedVerdict {
    weights: Vec<Weight>,
}

#[derive(Deserialize)]
struct ReportedGap {
    channels: Vec<ChannelFloor>,
}

impl From<Reported> for Evidence {
    fn from(r: Reported) -> Self {
        Evidence {
            candidates: r.candidates,
            weights: r.verdict.weights,
            channels: r.gap_holdout.channels,
        }
    }
}

/// One candidate test condition, and how far apart it sets the hypotheses.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TestRow {
    /// Road class.
    pub class: RoadClass,
    /// Speed (m/s).
    pub speed: f64,
    /// Half-round obstacle height (m), if one is laid.
    pub obstacle: Option<f64>,
    /// Channels added to those logged.
    pub added: Vec<String>,
    /// Separation of the leading hypotheses (sum over channels of the squared difference
    /// of two hypotheses' predictions over its noise, spread and texture blur, the least
    /// over every pair).
    pub separation: f64,
    /// The channel that separates them most.
    pub best_channel: String,
    /// Its rehearsal, when it was rehearsed.
    pub rehearsal: Option<Rehearsal>,
}

/// A candidate test rehearsed: its twin under each leading hypothesis, diagnosed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rehearsal {
    /// Whether every hypothesis's twin was diagnosed as that hypothesis, with a weight
    /// of at least [`SETTLED`].
    pub settled: bool,
    /// What each hypothesis's twin was diagnosed as, in the order rehearsed: the
    /// hypothesis with the most effects first (ties in the order of the hypotheses), a
    /// hypothesis whose twin failed at an earlier condition before them, ending at the
    /// first twin not recovered, after which the test cannot settle.
    pub said: Vec<Rehearsed>,
}

/// One hypothesis's twin of a test, diagnosed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rehearsed {
    /// The hypothesis the twin was simulated under.
    pub hypothesis: String,
    /// The top hypothesis of its diagnosis (or why there was none).
    pub diagnosed: String,
    /// That hypothesis's weight.
    pub weight: f64,
    /// Simulations the twin's diagnosis took.
    pub simulations: usize,
}

impl Rehearsed {
    /// Whether the twin's diagnosis recovered its hypothesis: the same effects (a sensor
    /// explanation counts as none, since the twin's sensors are sound), with a weight of
    /// at least [`SETTLED`].
    fn recovered(&self) -> bool {
        self.weight >= SETTLED && effects(&self.hypothesis) == effects(&self.diagnosed)
    }
}

/// The effects hypothesis `h` names, sorted (*none* and a sensor explanation name none).
fn effects(h: &str) -> Vec<&str> {
    let mut e: Vec<&str> = h
        .split('+')
        .filter(|e| !matches!(*e, "none" | "sensor"))
        .collect();
    e.sort_unstable();
    e
}

/// The next test: the hypotheses compared and every candidate ranked.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NextTest {
    /// The hypotheses compared, leading first.
    pub hypotheses: Vec<String>,
    /// Whether the runs so far leave them close: the top weight below 0.9, or a value of
    /// the leading hypothesis not identified.
    pub needed: bool,
    /// Every candidate, best first.
    pub ranking: Vec<TestRow>,
    /// The best test as a scenario under the leading hypothesis (a ready twin).
    pub scenario: Scenario,
    /// The channels to log in it.
    pub channels: Vec<String>,
    /// Its duration (s).
    pub duration: f64,
    /// Simulations run: the ranking's and its rehearsals' diagnoses'.
    pub simulations: usize,
}

/// The hypothesis named `name` in `ev`: its structure's effects and its values.
fn hypothesis<'a>(ev: &'a Evidence, name: &str) -> Option<(Vec<Effect>, &'a CandidateRow)> {
    let row_name = if name == "none" || name == "sensor" {
        "recalibration"
    } else {
        name
    };
    let row = ev.candidates.iter().find(|c| c.name == row_name)?;
    let effects: Option<Vec<Effect>> = if row_name == "recalibration" {
        Some(vec![])
    } else {
        row_name.split('+').map(Effect::parse).collect()
    };
    Some((effects?, row))
}

/// `n` value sets of candidate `row`: its fitted values, then draws from normals of its
/// intervals' width (a 90 % interval is ±1.645 σ), kept within the intervals widened by
/// half, of the fitted value's sign, and non-negative where the interval is.
fn value_sets(row: &CandidateRow, n: usize, rng: &mut ChaCha20Rng) -> Vec<Vec<f64>> {
    let mut out = vec![row.params.iter().map(|p| p.value).collect::<Vec<f64>>()];
    for _ in 0..n {
        out.push(
            row.params
                .iter()
                .map(|p| {
                    let [lo, hi] = p.interval;
                    let s = (hi - lo) / (2.0 * 1.645);
                    let z: f64 = StandardNormal.sample(rng);
                    let v = (p.value + s * z).clamp(lo - 0.5 * (hi - lo), hi + 0.5 * (hi - lo));
                    // a value whose interval is non-negative (a time, a force, a
                    // stiffness, a value at its zero bound) stays so
                    if p.value > 0.0 {
                        v.max(0.05 * p.value)
                    } else if lo >= 0.0 {
                        v.max(0.0)
                    } else {
                        v
                    }
                })
                .collect(),
        );
    }
    out
}

/// `sc` set to a candidate test condition.
fn at_condition(
    sc: &Scenario,
    plan: &Plan,
    class: RoadClass,
    speed: f64,
    obstacle: Option<f64>,
) -> Scenario {
    let mut sc = sc.clone();
    sc.road.class = class;
    sc.road.seed = plan.seed;
    sc.road.profile = None;
    sc.road.obstacles = obstacle
        .map(|h| {
            vec![Obstacle::HalfRound {
                at: 20.0,
                height: h,
                diameter: None,
            }]
        })
        .unwrap_or_default();
    sc.run.speed = speed.into();
    sc.run.duration = plan.duration;
    sc
}

/// Channel `name` of `ch` with its mean taken out, or `None` when the model has no such
/// channel.
fn centred(ch: &Channels, name: &str) -> Option<Vec<f64>> {
    let x = ch.get(name)?;
    let m = x.iter().sum::<f64>() / x.len().max(1) as f64;
    Some(x.iter().map(|v| v - m).collect())
}

/// What the road's texture beyond the measured resolution does to channel `name`: the
/// energy (from sample `skip` on) of the difference between a run on the whole road
/// (`whole`) and the same run on the road as measured (`measured`), means taken out.
fn blur(measured: &Channels, whole: &Channels, name: &str, skip: usize) -> Option<f64> {
    let (a, b) = (centred(measured, name)?, centred(whole, name)?);
    let n = a.len().min(b.len());
    Some((skip..n).map(|k| (a[k] - b[k]).powi(2)).sum())
}

/// `road` as a test run at `speed` (m/s) logged at `fs` (Hz) would measure it: known up
/// to the wavenumber 0.4·fs/v (cycles/m), as a logged road is; the finer texture cut.
fn as_measured(road: &Profile, fs: f64, speed: f64) -> Result<Profile> {
    let n_c = 0.4 * fs / speed.max(0.1);
    let z = shaped(road.z(), 0.0, 1.0 / road.dx(), Some((0.0, n_c)));
    Ok(Profile::new(road.x_start(), road.dx(), z)?)
}

/// The separation of hypotheses' simulations `sims[h][draw]` (on the measured road) on
/// channel `name` with noise floor `floor`: for each pair, the squared difference of
/// their mean predictions (the second's gain fitted to the first's) over their draws'
/// spread, the noise, and the texture's blur (the mean of the two hypotheses'
/// [`blur`]s, `whole[h]` each one's leading draw on the whole road); the least of the
/// pairs, since a test settles the question only if it tells every leading hypothesis
/// from every other.
fn separation(
    sims: &[Vec<Channels>],
    whole: &[Channels],
    name: &str,
    floor: f64,
    skip: usize,
) -> Option<f64> {
    let mut means = vec![];
    let mut spreads = vec![];
    let blurs: Vec<f64> = sims
        .iter()
        .zip(whole)
        .map(|(h, w)| blur(&h[0], w, name, skip))
        .collect::<Option<_>>()?;
    for h in sims {
        let ys: Vec<Vec<f64>> = h.iter().map(|c| centred(c, name)).collect::<Option<_>>()?;
        let n = ys[0].len();
        let mean: Vec<f64> = (0..n)
            .map(|k| ys.iter().map(|y| y[k]).sum::<f64>() / ys.len() as f64)
            .collect();
        let spread = if ys.len() > 1 {
            (skip..n)
                .map(|k| {
                    ys.iter().map(|y| (y[k] - mean[k]).powi(2)).sum::<f64>() / (ys.len() - 1) as f64
                })
                .sum::<f64>()
        } else {
            0.0
        };
        means.push(mean);
        spreads.push(spread);
    }
    let pair = |i: usize, j: usize| {
        let (a, b) = (&means[i], &means[j]);
        let n = a.len().min(b.len());
        let (sab, sbb, saa) = (skip..n).fold((0.0, 0.0, 0.0), |(x, y, z), k| {
            (x + a[k] * b[k], y + b[k] * b[k], z + a[k] * a[k])
        });
        let g = if sbb > 0.0 { sab / sbb } else { 1.0 };
        let diff: f64 = (skip..n).map(|k| (a[k] - g * b[k]).powi(2)).sum();
        let texture = 0.5 * (blurs[i] + blurs[j]);
        diff / (floor * saa + spreads[i] + spreads[j] + texture).max(1e-300)
    };
    (0..means.len())
        .flat_map(|i| (i + 1..means.len()).map(move |j| (i, j)))
        .map(|(i, j)| pair(i, j))
        .min_by(f64::total_cmp)
}

/// Ranks every candidate test of `plan` for the leading hypotheses of `ev` on nominal
/// model `nominal`.
pub fn next_test(nominal: &Scenario, ev: &Evidence, plan: &Plan) -> Result<NextTest> {
    plan.validate()?;
    // the hypotheses compared: a mechanism outside them has no twin to rehearse
    let mut weights = ev.weights.clone();
    weights.retain(|w| w.hypothesis != OUTSIDE);
    weights.sort_by(|a, b| b.weight.total_cmp(&a.weight));
    // the leading hypotheses by weight, then by held-out score among those never selected
    let mut names: Vec<String> = weights
        .iter()
        .filter(|w| w.weight > 0.0)
        .map(|w| w.hypothesis.clone())
        .collect();
    let mut by_score: Vec<&CandidateRow> = ev.candidates.iter().collect();
    by_score.sort_by(|a, b| a.score.total_cmp(&b.score));
    for c in by_score {
        let name = if c.name == "recalibration" {
            weights
                .iter()
                .find(|w| w.hypothesis == "none" || w.hypothesis == "sensor")
                .map_or("none".to_string(), |w| w.hypothesis.clone())
        } else {
            c.name.clone()
        };
        if !names.contains(&name) {
            names.push(name);
        }
    }
    names.truncate(plan.hypotheses);
    let hyps: Vec<(Vec<Effect>, &CandidateRow)> = names
        .iter()
        .map(|n| {
            hypothesis(ev, n).ok_or_else(|| {
                Error::input(format!(
                    "the diagnosis has no fitted candidate for hypothesis `{n}`"
                ))
            })
        })
        .collect::<Result<_>>()?;
    if hyps.len() < 2 {
        return Err(Error::input(
            "a next test needs two hypotheses to tell apart; the diagnosis fitted fewer".into(),
        ));
    }
    let lead = hyps[0].1;
    let needed =
        weights.first().is_none_or(|w| w.weight < 0.9) || lead.params.iter().any(|p| !p.identified);
    let mut rng = ChaCha20Rng::seed_from_u64(plan.seed);
    let models: Vec<Vec<Scenario>> = hyps
        .iter()
        .map(|(effects, row)| {
            let st = Structure::new(nominal, effects, 1.0);
            value_sets(row, plan.draws, &mut rng)
                .into_iter()
                .map(|v| st.scenario(nominal, &v))
                .collect()
        })
        .collect();
    let logged: Vec<(String, f64)> = ev
        .channels
        .iter()
        .map(|c| (c.channel.clone(), c.floor))
        .collect();
    let typical = {
        let mut f: Vec<f64> = logged.iter().map(|c| c.1).collect();
        f.sort_by(f64::total_cmp);
        f.get(f.len() / 2).copied().unwrap_or(0.01)
    };
    let mut conditions = vec![];
    for &class in &plan.classes {
        for &speed in &plan.speeds {
            for obstacle in std::iter::once(None).chain(plan.obstacles.iter().map(|&h| Some(h))) {
                conditions.push((class, speed, obstacle));
            }
        }
    }
    let sims = conditions.len() * (models.len() + models.iter().map(Vec::len).sum::<usize>());
    let warm = 3.0;
    let rows: Vec<Vec<TestRow>> = conditions
        .par_iter()
        .map(|&(class, speed, obstacle)| -> Result<Vec<TestRow>> {
            // every hypothesis drives the same road: its leading draw over the whole of
            // it, and every draw over it as the test would measure it
            let whole: Vec<Simulation> = models
                .iter()
                .map(|ms| {
                    Simulation::new(&at_condition(&ms[0], plan, class, speed, obstacle), None)
                })
                .collect::<frw_core::Result<_>>()?;
            let measured = Arc::new(as_measured(&whole[0].road, whole[0].output_rate(), speed)?);
            let whole: Vec<Channels> = whole
                .par_iter()
                .map(Simulation::run_collect)
                .collect::<frw_core::Result<_>>()?;
            let runs: Vec<Vec<Channels>> = models
                .iter()
                .map(|ms| {
                    ms.par_iter()
                        .map(|m| {
                            let sc = at_condition(m, plan, class, speed, obstacle);
                            Ok(Simulation::on_road(&sc, measured.clone())?.run_collect()?)
                        })
                        .collect::<Result<Vec<_>>>()
                })
                .collect::<Result<_>>()?;
            let skip = (warm * runs[0][0].get("t").map_or(0.0, |t| 1.0 / (t[1] - t[0]))) as usize;
            let score = |chs: &[(String, f64)]| -> (f64, String) {
                let mut best = (0.0, String::new());
                let mut total = 0.0;
                for (name, floor) in chs {
                    if let Some(s) = separation(&runs, &whole, name, *floor, skip) {
                        total += s;
                        if s > best.0 {
                            best = (s, name.clone());
                        }
                    }
                }
                (total, best.1)
            };
            let mut out = vec![];
            let (s, best) = score(&logged);
            out.push(TestRow {
                class,
                speed,
                obstacle,
                added: vec![],
                separation: s,
                best_channel: best,
                rehearsal: None,
            });
            if !plan.channels.is_empty() {
                let mut all = logged.clone();
                all.extend(plan.channels.iter().map(|c| (c.clone(), typical)));
                let (s, best) = score(&all);
                out.push(TestRow {
                    class,
                    speed,
                    obstacle,
                    added: plan.channels.clone(),
                    separation: s,
                    best_channel: best,
                    rehearsal: None,
                });
            }
            Ok(out)
        })
        .collect::<Result<_>>()?;
    let mut ranking: Vec<TestRow> = rows.into_iter().flatten().collect();
    ranking.sort_by(|a, b| b.separation.total_cmp(&a.separation));
    // the twins' noise: the runs' typical floor (a fraction of variance) as a relative RMS
    let noise = typical.max(0.0).sqrt().min(0.5);
    // the channels a test logs: those logged so far, and those it adds
    let logs = |r: &TestRow| -> Vec<String> {
        logged
            .iter()
            .map(|c| c.0.clone())
            .chain(r.added.iter().cloned())
            .collect()
    };
    let mut failed: Vec<(RoadClass, f64, Option<f64>)> = vec![];
    let mut rehearsed = 0;
    // the hypothesis with the most effects has the most to recover: rehearsed first;
    // one whose twin was not recovered at a condition is likeliest to fail at the next
    let mut order: Vec<usize> = (0..names.len()).collect();
    order.sort_by_key(|&h| std::cmp::Reverse(effects(&names[h]).len()));
    for i in 0..ranking.len() {
        let r = &ranking[i];
        let condition = (r.class, r.speed, r.obstacle);
        if rehearsed == plan.rehearse {
            break;
        }
        if failed.contains(&condition) {
            continue;
        }
        rehearsed += 1;
        let rehearsal = rehearse(nominal, &models, &names, &order, r, plan, &logs(r), noise);
        let settled = rehearsal.settled;
        if !settled {
            // the twin not recovered is the last rehearsed: it leads from now on
            order[..rehearsal.said.len()].rotate_right(1);
        }
        ranking[i].rehearsal = Some(rehearsal);
        if settled {
            let row = ranking.remove(i);
            ranking.insert(0, row);
            break;
        }
        failed.push(condition);
    }
    let best = &ranking[0];
    let lead_scenario = at_condition(&models[0][0], plan, best.class, best.speed, best.obstacle);
    Ok(NextTest {
        channels: logs(best),
        hypotheses: names,
        needed,
        scenario: lead_scenario,
        duration: plan.duration,
        simulations: sims
            + ranking
                .iter()
                .filter_map(|r| r.rehearsal.as_ref())
                .flat_map(|h| &h.said)
                .map(|s| s.simulations)
                .sum::<usize>(),
        ranking,
    })
}

/// Test `row` rehearsed: under each hypothesis `names[h]` (its value sets `models[h]`,
/// the fitted ones first), a twin of the test logging `channels` (those a twin can
/// record) with relative sensor noise `noise`, diagnosed against `nominal`
/// ([`diagnose_twin`]), one hypothesis after another in `order` until one is not
/// recovered ([`Rehearsal::said`]). Each diagnosis spreads its own candidates over the
/// cores.
#[allow(clippy::too_many_arguments)]
fn rehearse(
    nominal: &Scenario,
    models: &[Vec<Scenario>],
    names: &[String],
    order: &[usize],
    row: &TestRow,
    plan: &Plan,
    channels: &[String],
    noise: f64,
) -> Rehearsal {
    let channels: Vec<String> = channels
        .iter()
        .filter(|c| RECORDABLE.contains(&c.as_str()))
        .cloned()
        .collect();
    // the first twin not recovered ends the rehearsal (the condition cannot settle)
    let mut said: Vec<Rehearsed> = Vec::with_capacity(order.len());
    for &h in order {
        let (ms, name) = (&models[h], &names[h]);
        let truth = at_condition(&ms[0], plan, row.class, row.speed, row.obstacle);
        let opt = TwinOptions {
            duration: plan.duration,
            rate: plan.rate,
            class: row.class,
            fit_speed: (row.speed, row.speed),
            holdout_speed: (1.1 * row.speed, 1.1 * row.speed),
            noise,
            param_error: 0.0,
            channels: channels.clone(),
            test: None,
        };
        let (diagnosed, weight, simulations) = diagnose_twin(nominal, &truth, plan.seed, &opt)
            .unwrap_or_else(|e| (format!("(no diagnosis: {e})"), 0.0, 0));
        said.push(Rehearsed {
            hypothesis: name.clone(),
            diagnosed,
            weight,
            simulations,
        });
        if !said[said.len() - 1].recovered() {
            break;
        }
    }
    Rehearsal {
        settled: said.len() == names.len() && said.iter().all(Rehearsed::recovered),
        said,
    }
}

/// The top hypothesis, its weight and the simulations it took, of the diagnosis of a
/// twin whose truth is `truth` (nothing hidden beyond it), made with `opt` from `seed`:
/// the default options, no limited speed asked.
fn diagnose_twin(
    nominal: &Scenario,
    truth: &Scenario,
    seed: u64,
    opt: &TwinOptions,
) -> Result<(String, f64, usize)> {
    let (_, [a, b]) = make_case(truth, Hidden::None, seed, opt)?;
    let fit = MeasuredRun::new("rehearsal's fit run", &a.names, &a.columns, None)?;
    let hold = MeasuredRun::new("rehearsal's held-out run", &b.names, &b.columns, None)?;
    // the rehearsal asks which hypothesis the test's twin is taken for, not how fast
    // the vehicle may drive: no limited speeds, whose band alone is 135 simulations
    let opt = Options {
        limits: Limits {
            absorbed_power: None,
            a_w: vec![],
            shock: None,
            ..Limits::default()
        },
        ..Options::default()
    };
    let d = diagnose(nominal, fit, Some(hold), &opt)?;
    let top = d
        .verdict
        .weights
        .iter()
        .max_by(|a, b| a.weight.total_cmp(&b.weight))
        .ok_or_else(|| Error::input("the rehearsal's diagnosis weighed no hypothesis".into()))?;
    Ok((top.hypothesis.clone(), top.weight, d.simulations))
}

#[cfg(test)]
mod tests;
