//! Fitting a structure's parameters by simulation error: Levenberg–Marquardt on the free
//! run's residuals (not one-step prediction), bounded by working in coordinates u ∈ [0, 1]
//! per parameter, with forward-difference Jacobians whose simulations run in parallel.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use serde::Serialize;

use crate::diagnose::candidates::{Structure, at_bound};
use crate::diagnose::compare::{Case, Comparison, Group, Held, Sensor, compare};
use crate::diagnose::intervals::{
    BLOCK_SECONDS, IDENTIFIED_WIDTH, between_groups, normal_inverse, sandwich, t_quantile,
};
use crate::error::Result;
use frw_core::channels::Channels;
use frw_core::scenario::Scenario;

/// Forward-difference step in the unit coordinates.
const FD_STEP: f64 = 1e-3;
/// Most Levenberg–Marquardt iterations of a fit from its own starts.
pub const MAX_ITERATIONS: usize = 12;
/// Most iterations from a warm start. A fit from its starts gains most in its first
/// few iterations, then crawls (0.05–0.1 % an iteration) along the nearly flat valley
/// of the recalibration, masses and stiffnesses scaled together, until
/// [`MAX_ITERATIONS`]; continued on runs that have moved by millimetres it needs a few
/// more steps, not the whole crawl again.
pub const WARM_ITERATIONS: usize = 3;
/// Relative cost gain of an iteration below which the descent stops: the crawl along
/// the recalibration's flat valley gains 0.05–0.1 % an iteration, far below what tells
/// candidates apart (a 3 % gain at the least), and costs a fit's every later iteration.
pub const STALL: f64 = 1e-3;

/// A fitted structure.
#[derive(Debug, Clone, Serialize)]
pub struct Fitted {
    /// Parameter values (physical; recalibration as factors).
    pub values: Vec<f64>,
    /// Their 1-σ uncertainty (same units): the sandwich covariance of [`intervals`],
    /// mapped to physical units at the fitted value.
    pub sigma: Vec<f64>,
    /// Their [`LEVEL`](crate::diagnose::intervals::LEVEL) intervals `[low, high]` (same units), within the bounds.
    pub interval: Vec<[f64; 2]>,
    /// Whether the data fix each value: not at a bound, and its interval narrower than
    /// [`IDENTIFIED_WIDTH`] of its range in fit coordinates.
    pub identified: Vec<bool>,
    /// The values' covariance in fit coordinates (the sandwich of [`intervals`]), to draw
    /// them jointly.
    #[serde(skip)]
    pub cov: DMatrix<f64>,
    /// Whether each ended at a bound.
    pub at_bound: Vec<bool>,
    /// Cost on the fit runs (the mean of their costs, each a weighted mean NMSE).
    pub cost: f64,
    /// Cost on each fit run.
    pub costs: Vec<f64>,
    /// Sensor delays and gains fitted with it on the fit runs (pooled over them: the
    /// same sensors logged every run).
    pub sensors: Vec<Sensor>,
    /// Iterations taken.
    pub iterations: usize,
    /// Simulations run.
    pub simulations: usize,
}

struct Eval {
    cost: f64,
    costs: Vec<f64>,
    residuals: Vec<f64>,
    sensors: Vec<Sensor>,
}

/// The model at each of the unit coordinates `us` on every case: for each, the cost is
/// the mean of the cases' costs, and the residuals (each case's scaled by 1/√cases) are
/// stacked, so their sum of squares is that mean. The simulations of one case run
/// together ([`Case::simulate_many`]).
fn evaluate_many(
    st: &Structure,
    sc: &Scenario,
    cases: &[Case],
    us: &[Vec<f64>],
) -> Vec<Option<Eval>> {
    let scenarios: Vec<Scenario> = us
        .iter()
        .map(|u| st.scenario(sc, &st.values_at(u)))
        .collect();
    let sims: Vec<Vec<Result<Channels>>> =
        cases.iter().map(|c| c.simulate_many(&scenarios)).collect();
    (0..us.len())
        .into_par_iter()
        .map(|k| score(cases, sims.iter().map(|per_case| &per_case[k])))
        .collect()
}

/// The cost, residuals and pooled sensors of one model's simulations of `cases`.
fn score<'a>(cases: &[Case], sims: impl Iterator<Item = &'a Result<Channels>>) -> Option<Eval> {
    let w = 1.0 / (cases.len() as f64).sqrt();
    let mut residuals = Vec::new();
    let mut costs = Vec::with_capacity(cases.len());
    let mut cmps: Vec<Comparison> = Vec::with_capacity(cases.len());
    for (case, sim) in cases.iter().zip(sims) {
        let sim = sim.as_ref().ok()?;
        let cmp = compare(case, sim, Held::Nothing);
        costs.push(cmp.cost());
        residuals.extend(cmp.scaled_residuals(case).into_iter().map(|r| r * w));
        cmps.push(cmp);
    }
    let cost = costs.iter().sum::<f64>() / costs.len() as f64;
    cost.is_finite().then(|| Eval {
        cost,
        costs,
        residuals,
        sensors: Sensor::pooled(&cmps),
    })
}

/// Fits `st` on `cases` (jointly) from nominal scenario `sc`, the sensors' delays and gains with it
/// (re-estimated at every evaluation: they are nuisance parameters, never physics).
/// `lead` are the leading parameters' starting values: the recalibration factors (the
/// null fit's), and for a combination grown from a fitted structure that structure's
/// every value (its parameters come first, in order), `iterations` the most it takes. With
/// `warm` (every parameter's value, physical) the fit starts from there alone, for at
/// most [`WARM_ITERATIONS`]: an earlier fit of the same structure on nearly the same
/// runs, whose starts were all tried then.
pub fn fit(
    st: &Structure,
    sc: &Scenario,
    cases: &[Case],
    lead: &[f64],
    warm: Option<&[f64]>,
    iterations: usize,
) -> Option<Fitted> {
    let mut d = Descent::start(st, sc, cases, starts(st, lead, warm, iterations))?;
    d.run(st, sc, cases, usize::MAX);
    Some(d.fitted(st, cases))
}

/// A [`fit()`] under way: the Levenberg–Marquardt state after each iteration, so a fit
/// can be paused, judged, and continued exactly as if it had never stopped.
pub(crate) struct Descent {
    /// Unit coordinates now.
    u: Vec<f64>,
    cur: Eval,
    lambda: f64,
    iterations: usize,
    most: usize,
    sims: usize,
    /// The Jacobian of the last iteration (0 × 0 before the first).
    jac: DMatrix<f64>,
    /// Stalled, or the damping ran away: no iteration would move it.
    stopped: bool,
    /// The relative cost gain of the last iteration (infinite before the first).
    last_gain: f64,
}

impl Descent {
    /// At the best of `starts` (unit coordinates, [`starts()`]'s), each evaluated, with at
    /// most `most` iterations to come.
    pub(crate) fn start(
        st: &Structure,
        sc: &Scenario,
        cases: &[Case],
        (starts, most): (Vec<Vec<f64>>, usize),
    ) -> Option<Self> {
        let sims = starts.len();
        let evals = evaluate_many(st, sc, cases, &starts);
        let (u, cur) = starts
            .into_iter()
            .zip(evals)
            .filter_map(|(u, e)| e.map(|e| (u, e)))
            .min_by(|a, b| a.1.cost.total_cmp(&b.1.cost))?;
        Some(Self {
            u,
            cur,
            lambda: 1e-2,
            iterations: 0,
            most,
            sims,
            jac: DMatrix::zeros(0, 0),
            stopped: false,
            last_gain: f64::INFINITY,
        })
    }

    /// Whether it has ended: stalled, the damping ran away, or every iteration taken.
    pub(crate) fn done(&self) -> bool {
        self.stopped || self.iterations >= self.most
    }

    /// The relative cost gain of its last iteration (infinite before the first, 0 when
    /// it found no better point).
    pub(crate) fn last_gain(&self) -> f64 {
        self.last_gain
    }

    /// Iterates until it has taken `upto` iterations in all, or [`Self::done`].
    pub(crate) fn run(&mut self, st: &Structure, sc: &Scenario, cases: &[Case], upto: usize) {
        while !self.done() && self.iterations < upto {
            self.iterate(st, sc, cases);
        }
    }

    /// One Levenberg–Marquardt iteration: the Jacobian (n simulations) and three
    /// damped steps, λ/10, λ and 10λ (three more), the best taken if it gains.
    fn iterate(&mut self, st: &Structure, sc: &Scenario, cases: &[Case]) {
        let n = st.params.len();
        self.iterations += 1;
        self.jac = jacobian(st, sc, cases, &self.u, &self.cur.residuals);
        self.sims += n;
        let a = self.jac.transpose() * &self.jac;
        let g = self.jac.transpose() * DVector::from_column_slice(&self.cur.residuals);
        let lambdas = [self.lambda / 10.0, self.lambda, self.lambda * 10.0];
        let points: Vec<Vec<f64>> = lambdas
            .iter()
            .map(|&lam| {
                let mut m = a.clone();
                for k in 0..n {
                    m[(k, k)] += lam * a[(k, k)].max(1e-12) + 1e-15;
                }
                let step = m.lu().solve(&(-&g)).unwrap_or_else(|| DVector::zeros(n));
                (0..n)
                    .map(|k| (self.u[k] + step[k]).clamp(0.0, 1.0))
                    .collect()
            })
            .collect();
        let evals = evaluate_many(st, sc, cases, &points);
        self.sims += 3;
        let best = lambdas
            .into_iter()
            .zip(points)
            .zip(evals)
            .filter_map(|((l, ut), e)| e.map(|e| (l, ut, e)))
            .min_by(|a, b| a.2.cost.total_cmp(&b.2.cost));
        match best {
            Some((lam, ut, e)) if e.cost < self.cur.cost => {
                let gain = (self.cur.cost - e.cost) / self.cur.cost;
                self.u = ut;
                self.cur = e;
                self.lambda = (lam / 3.0).max(1e-7);
                self.stopped = gain < STALL;
                self.last_gain = gain;
            }
            _ => {
                self.last_gain = 0.0;
                self.lambda *= 100.0;
                self.stopped = self.lambda > 1e4;
            }
        }
    }

    /// The fit as it stands, with its intervals (no simulation).
    pub(crate) fn fitted(&self, st: &Structure, cases: &[Case]) -> Fitted {
        let rest = Rest {
            cost: self.cur.cost,
            costs: self.cur.costs.clone(),
            sensors: self.cur.sensors.clone(),
            iterations: self.iterations,
            simulations: self.sims,
        };
        intervals(st, cases, &self.u, &self.jac, &self.cur.residuals).fitted(&self.u, rest)
    }
}

/// [`fit()`]'s starting points (unit coordinates) and the most iterations from them:
/// with `warm`, that point alone and at most [`WARM_ITERATIONS`].
pub(crate) fn starts(
    st: &Structure,
    lead: &[f64],
    warm: Option<&[f64]>,
    iterations: usize,
) -> (Vec<Vec<f64>>, usize) {
    let n = st.params.len();
    if let Some(w) = warm.filter(|w| w.len() == n) {
        let u: Vec<f64> = w
            .iter()
            .zip(&st.params)
            .map(|(&v, p)| p.to_unit(v))
            .collect();
        return (vec![u], WARM_ITERATIONS);
    }
    // starting points: the leading values given and the nominal recalibration (factors
    // of 1: the given one may already lean on the very mechanism the effect models),
    // each with every combination of the remaining parameters' starts; where the lead
    // carries earlier effects' fitted values too (a combination grown from a fitted
    // structure), from there alone
    let given: Vec<f64> = lead
        .iter()
        .zip(&st.params)
        .map(|(&v, p)| p.to_unit(v))
        .collect();
    let unit: Vec<f64> = st.params[..st.n_recal]
        .iter()
        .map(|p| p.to_unit(1.0))
        .collect();
    let mut starts: Vec<Vec<f64>> =
        if st.n_recal == st.params.len() || given == unit || given.len() > st.n_recal {
            vec![given]
        } else {
            vec![given, unit]
        };
    for p in &st.params[starts[0].len()..] {
        starts = starts
            .into_iter()
            .flat_map(|s| {
                p.starts.iter().map(move |&v| {
                    let mut s = s.clone();
                    s.push(p.to_unit(v));
                    s
                })
            })
            .collect();
    }
    (starts, iterations)
}

/// The Jacobian (residuals × parameters) at unit coordinates `u` of the stacked
/// residuals `at_u` ([`evaluate_many`]'s there), by forward differences of [`FD_STEP`]
/// (backward at the upper bound); n simulations per case.
fn jacobian(
    st: &Structure,
    sc: &Scenario,
    cases: &[Case],
    u: &[f64],
    at_u: &[f64],
) -> DMatrix<f64> {
    let n = u.len();
    let steps: Vec<f64> = u
        .iter()
        .map(|&uj| {
            if uj + FD_STEP > 1.0 {
                -FD_STEP
            } else {
                FD_STEP
            }
        })
        .collect();
    let probes: Vec<Vec<f64>> = (0..n)
        .map(|j| {
            let mut uj = u.to_vec();
            uj[j] += steps[j];
            uj
        })
        .collect();
    let cols: Vec<Vec<f64>> = evaluate_many(st, sc, cases, &probes)
        .into_iter()
        .zip(&steps)
        .map(|(e, &h)| match e {
            Some(e) => e
                .residuals
                .iter()
                .zip(at_u)
                .map(|(a, b)| (a - b) / h)
                .collect(),
            None => vec![0.0; at_u.len()],
        })
        .collect();
    DMatrix::from_fn(at_u.len(), n, |i, j| cols[j][i])
}

/// `f` (a fit of `st` from `sc` on `cases`) moved by what residual differences `deltas`
/// (each stacked as [`evaluate_many`] stacks residuals: the prediction of a model that
/// has a response the fitted one lacks, less the fitted one's) explain: the
/// Gauss–Newton shift `(JᵀJ)⁻¹Jᵀ·Δ` averaged over the differences, the intervals taken
/// again. The differences are draws of a random response of which the runs hold one
/// unknown draw, so the covariance gains the spread of one draw about the mean shift
/// and that mean's own standard error, `s²·(1 + 1/r)` over r draws; and `systematic`,
/// a pair of differences at the ends of an assumption's range with the share of the
/// shift between them that is one σ, adds that σ. With the simulations it took (one
/// Jacobian); `None` when a simulation fails or JᵀJ is singular.
pub(crate) fn shifted(
    st: &Structure,
    sc: &Scenario,
    cases: &[Case],
    f: &Fitted,
    deltas: &[Vec<f64>],
    systematic: (&[Vec<f64>; 2], f64),
) -> Option<(Fitted, usize)> {
    let n = st.params.len();
    let u: Vec<f64> = st
        .params
        .iter()
        .zip(&f.values)
        .map(|(p, &v)| p.to_unit(v))
        .collect();
    let cur = evaluate_many(st, sc, cases, std::slice::from_ref(&u))
        .pop()
        .flatten()?;
    let sized = |d: &Vec<f64>| d.len() == cur.residuals.len();
    if deltas.is_empty() || !deltas.iter().chain(systematic.0).all(sized) {
        return None;
    }
    let jac = jacobian(st, sc, cases, &u, &cur.residuals);
    let ai = normal_inverse(&jac)?;
    let shift = |d: &Vec<f64>| &ai * (jac.transpose() * DVector::from_column_slice(d));
    let shifts: Vec<DVector<f64>> = deltas.iter().map(shift).collect();
    let r = shifts.len() as f64;
    let mean = shifts.iter().fold(DVector::zeros(n), |acc, s| acc + s) / r;
    let mut cov = f.cov.clone();
    if shifts.len() > 1 {
        for s in &shifts {
            let e = s - &mean;
            cov += &e * e.transpose() * (1.0 + 1.0 / r) / (r - 1.0);
        }
    }
    let ([a, b], sigma) = systematic;
    let e = (shift(a) - shift(b)) * sigma;
    cov += &e * e.transpose();
    let moved: Vec<f64> = (0..n).map(|k| (u[k] + mean[k]).clamp(0.0, 1.0)).collect();
    let rest = Rest {
        cost: f.cost,
        costs: f.costs.clone(),
        sensors: f.sensors.clone(),
        iterations: f.iterations,
        simulations: f.simulations,
    };
    Some((
        spans(st, &moved, cov, blocks(cases).1).fitted(&moved, rest),
        n + 1,
    ))
}

/// What [`intervals`] gives, one entry per parameter (physical units).
struct Spans {
    values: Vec<f64>,
    sigma: Vec<f64>,
    interval: Vec<[f64; 2]>,
    identified: Vec<bool>,
    /// In fit coordinates.
    cov: DMatrix<f64>,
}

/// What a [`Fitted`] holds besides its [`Spans`].
struct Rest {
    cost: f64,
    costs: Vec<f64>,
    sensors: Vec<Sensor>,
    iterations: usize,
    simulations: usize,
}

impl Spans {
    /// The fit at unit coordinates `u` with these spans: a value at a bound is not
    /// identified.
    fn fitted(self, u: &[f64], rest: Rest) -> Fitted {
        let at_bound: Vec<bool> = u.iter().map(|&u| at_bound(u)).collect();
        Fitted {
            identified: self
                .identified
                .iter()
                .zip(&at_bound)
                .map(|(&i, &b)| i && !b)
                .collect(),
            values: self.values,
            sigma: self.sigma,
            interval: self.interval,
            cov: self.cov,
            at_bound,
            cost: rest.cost,
            costs: rest.costs,
            sensors: rest.sensors,
            iterations: rest.iterations,
            simulations: rest.simulations,
        }
    }
}

/// Each parameter's value, 1-σ uncertainty, [`LEVEL`](crate::diagnose::intervals::LEVEL) interval and whether the data fix
/// it, at unit coordinates `u` with Jacobian `jac` (residuals × parameters, unit
/// coordinates) of `residuals` stacked as [`evaluate_many`] stacks them.
///
/// The residuals of a simulation-error fit are coloured (they lie in the analysed band,
/// and a model error leaves long, smooth traces) and correlated across channels (one
/// road drives them all), so the textbook `s²·(JᵀJ)⁻¹` understates the spread many
/// times over. The covariance is the [`sandwich`] `(JᵀJ)⁻¹ S (JᵀJ)⁻¹` with `S = Σ_b g_b g_bᵀ`,
/// `g_b` the score `Jᵀr` summed over block `b`: every channel of a case over
/// [`BLOCK_SECONDS`] of its window (the batch-means estimator of the long-run
/// covariance, which holds for any correlation shorter than a block). The interval is
/// `u ± t·σ_u` with Student's t at m − 1 degrees of freedom for m blocks, clamped to
/// [0, 1] and mapped to physical units (so a log-scaled value's interval is
/// asymmetric). A flat direction gives a σ_u beyond the range and so an unidentified
/// value.
///
/// The sandwich knows the noise only: a model error the whole window shares (a texture
/// the measured road does not resolve, a mechanism the structure lacks) sums to nothing
/// over the blocks at the optimum and biases the values unseen. The physical groups of
/// channels see such an error differently, so the spread of the values each group would
/// give alone beyond its noise ([`between_groups`]) is added to each value's variance
/// whole: the groups' errors come from one road and one model, so the joint fit's share
/// of them does not shrink with their number. On the uncertainty benchmark's
/// damper-asymmetry twins, fitted as the true structure, the hull's factors were 0.2–0.6 %
/// off with ±0.1–0.4 % intervals (the wheel damping 9–26 % off with ±6–9 %); the groups'
/// spread widened those 1.5–8×.
fn intervals(
    st: &Structure,
    cases: &[Case],
    u: &[f64],
    jac: &DMatrix<f64>,
    residuals: &[f64],
) -> Spans {
    let n = st.params.len();
    let values = st.values_at(u);
    let unknown = || {
        let interval = st.params.iter().map(|p| [p.lo, p.hi]).collect();
        Spans {
            values: values.clone(),
            sigma: vec![f64::INFINITY; n],
            interval,
            identified: vec![false; n],
            cov: DMatrix::from_diagonal_element(n, n, f64::INFINITY),
        }
    };
    if jac.nrows() != residuals.len() || jac.ncols() != n {
        return unknown();
    }
    let (block, _) = blocks(cases);
    let Some((mut cov, m)) = sandwich(jac, residuals, &block) else {
        return unknown();
    };
    for (k, t) in between_groups(jac, residuals, &block, &groups(cases))
        .iter()
        .enumerate()
    {
        cov[(k, k)] += t * t;
    }
    spans(st, u, cov, m)
}

/// Each stacked residual's physical group of channels ([`Group`]'s index, in
/// [`evaluate_many`]'s stacking), for [`between_groups`].
fn groups(cases: &[Case]) -> Vec<usize> {
    let mut group = Vec::new();
    for case in cases {
        for s in &case.run.sensors {
            let g = Group::of(s.family());
            let i = Group::ALL.iter().position(|&h| h == g).unwrap_or(0);
            group.extend(std::iter::repeat_n(i, case.window.len()));
        }
    }
    group
}

/// Each stacked residual's block ([`evaluate_many`]'s stacking): case by case, every
/// channel's samples of one [`BLOCK_SECONDS`] time block; and the number of blocks.
fn blocks(cases: &[Case]) -> (Vec<usize>, usize) {
    let mut block = Vec::new();
    let mut first = 0;
    for case in cases {
        let w = case.window.len();
        let len = ((BLOCK_SECONDS * case.run.fs).round() as usize).clamp(1, w);
        let nb = (w / len).max(1);
        for _ in 0..case.measured.len() {
            block.extend((0..w).map(|k| first + (k / len).min(nb - 1)));
        }
        first += nb;
    }
    (block, first)
}

/// The [`Spans`] of values at unit coordinates `u` with covariance `cov` (fit
/// coordinates) estimated from `m` blocks.
fn spans(st: &Structure, u: &[f64], cov: DMatrix<f64>, m: usize) -> Spans {
    let n = st.params.len();
    let values = st.values_at(u);
    let t = t_quantile(m);
    let mut sigma = Vec::with_capacity(n);
    let mut interval = Vec::with_capacity(n);
    let mut identified = Vec::with_capacity(n);
    for (k, p) in st.params.iter().enumerate() {
        let su = cov[(k, k)].max(0.0).sqrt();
        let (lo, hi) = ((u[k] - t * su).max(0.0), (u[k] + t * su).min(1.0));
        let (a, b) = ((u[k] - 1e-6).max(0.0), (u[k] + 1e-6).min(1.0));
        let dvdu = (p.from_unit(b) - p.from_unit(a)) / (b - a);
        sigma.push(su * dvdu.abs());
        interval.push([p.from_unit(lo), p.from_unit(hi)]);
        identified.push(su.is_finite() && 2.0 * t * su < IDENTIFIED_WIDTH);
    }
    Spans {
        values,
        sigma,
        interval,
        identified,
        cov,
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::diagnose::candidates::Effect;
    use crate::diagnose::measured::MeasuredRun;
    use crate::twin::{Hidden, TwinOptions, make_case};
    use frw_core::wheel::Contact;

    /// A fit paused after two iterations, judged, and continued is the fit that never
    /// stopped, bit for bit: what screening a round of combinations relies on.
    #[test]
    fn a_paused_descent_continued_is_the_uninterrupted_one_bit_for_bit() {
        let mut nominal = Scenario::default();
        nominal.wheel.contact = Some(Contact::Bilateral);
        let opt = TwinOptions {
            duration: 20.0,
            ..TwinOptions::default()
        };
        let (_, [a, _]) =
            make_case(&nominal, Hidden::parse("bump_stop").unwrap(), 5, &opt).unwrap();
        let run = MeasuredRun::new("fit.csv", &a.names, &a.columns, None).unwrap();
        let n = run.len;
        let warm = (2.0 * run.fs) as usize;
        let stations = nominal.vehicle.stations;
        let case = Case::new(Arc::new(run), &stations, warm..n - warm, 1e-3, (0.45, 20.0));
        let cases = [case.unwrap()];
        let st = Structure::new(&nominal, &[Effect::BumpStop], 0.01);
        let lead = vec![1.0; st.n_recal];
        let whole = fit(&st, &nominal, &cases, &lead, None, 4).unwrap();
        let mut d = Descent::start(&st, &nominal, &cases, starts(&st, &lead, None, 4)).unwrap();
        d.run(&st, &nominal, &cases, 2);
        let paused = d.fitted(&st, &cases);
        assert_eq!(paused.iterations, 2);
        assert!(!d.done() && d.last_gain() > 0.0, "{}", d.last_gain());
        d.run(&st, &nominal, &cases, usize::MAX);
        let went_on = d.fitted(&st, &cases);
        assert!(went_on.iterations > 2 && went_on.cost < paused.cost);
        let bits = |f: &Fitted| -> Vec<u64> {
            f.values
                .iter()
                .chain(&f.sigma)
                .chain([&f.cost])
                .map(|v| v.to_bits())
                .collect()
        };
        assert_eq!(bits(&went_on), bits(&whole));
        assert_eq!(
            (went_on.iterations, went_on.simulations),
            (whole.iterations, whole.simulations)
        );
    }
}
