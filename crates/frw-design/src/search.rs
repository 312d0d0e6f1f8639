//! The search: argmin's particle swarm (Zambrano-Bigiarini et al.'s SPSO 2011) over the
//! design vector, by decomposition.
//!
//! A front of two or three objectives is found as the designs that are best for a set
//! of trade-offs: one swarm per weight vector w minimises the augmented Chebyshev
//! scalarisation `max_j w_j·f_j/f_j⁰ + 0.001·Σ_j w_j·f_j/f_j⁰` (f⁰ the base design's
//! objectives), an infeasible design costing more than any feasible one. Every design any
//! swarm evaluates is archived with all its figures, and the front is the archive's
//! feasible non-dominated set. A swarm's generation is one [`Evaluator::evaluate`] call
//! (argmin's `bulk_cost`), so its particles run in lockstep on the mission's roads.
//!
//! The grid search of the same budget ([`grid`]) is the baseline the front is judged
//! against.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use argmin::core::{CostFunction, Executor, SyncAlias};
use argmin::solver::particleswarm::ParticleSwarm;
use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::evaluate::{Evaluator, Figures};
use crate::pareto;
use crate::problem::Problem;

/// One design evaluated.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluated {
    /// Its values of the problem's variables.
    pub x: Vec<f64>,
    /// Its objectives (the problem's order), NaN when the run failed.
    pub objectives: Vec<f64>,
    /// Its figures, when its runs succeeded.
    pub figures: Option<Figures>,
    /// Its constraint violation (0 when feasible; infinite when its runs failed).
    pub violation: f64,
    /// Why its runs failed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

impl Evaluated {
    /// Whether it meets every constraint.
    pub fn feasible(&self) -> bool {
        self.violation == 0.0
    }
}

/// Evaluates `designs` and archives them: each with its objectives and violation.
pub fn evaluate(problem: &Problem, evaluator: &Evaluator, designs: &[Vec<f64>]) -> Vec<Evaluated> {
    evaluator
        .evaluate(designs)
        .into_iter()
        .zip(designs)
        .map(|(r, x)| match r {
            Ok(f) => Evaluated {
                x: x.clone(),
                objectives: problem
                    .objectives()
                    .iter()
                    .map(|&o| f.objective(o))
                    .collect(),
                violation: f.violation(problem),
                figures: Some(f),
                error: None,
            },
            Err(e) => Evaluated {
                x: x.clone(),
                objectives: vec![f64::NAN; problem.objectives().len()],
                figures: None,
                violation: f64::INFINITY,
                error: Some(e.to_string()),
            },
        })
        .collect()
}

/// Indices of `archive`'s feasible non-dominated designs.
pub fn front_of(archive: &[Evaluated]) -> Vec<usize> {
    let feasible: Vec<usize> = (0..archive.len())
        .filter(|&i| archive[i].feasible())
        .collect();
    let points: Vec<Vec<f64>> = feasible
        .iter()
        .map(|&i| archive[i].objectives.clone())
        .collect();
    pareto::front(&points)
        .into_iter()
        .map(|k| feasible[k])
        .collect()
}

/// What the swarms are told between generations, and may be told to stop by.
pub struct Watch<'a> {
    /// Called after every generation with the designs evaluated so far.
    pub progress: &'a (dyn Fn(usize) + Sync),
    /// Set to stop the search after the generation running (the archive is kept).
    pub stop: &'a AtomicBool,
}

impl std::fmt::Debug for Watch<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Watch").finish_non_exhaustive()
    }
}

/// One swarm's problem: a scalarisation of the objectives over the unit cube of the
/// variables.
struct Scalarised<'a> {
    problem: &'a Problem,
    evaluator: &'a Evaluator<'a>,
    /// The trade-off: one weight per objective.
    weights: Vec<f64>,
    /// The objectives' scales (the base design's values).
    scale: Vec<f64>,
    /// An extra constraint: objective `.0` at most `.1`.
    cap: Option<(usize, f64)>,
    archive: &'a Mutex<Vec<Evaluated>>,
    watch: &'a Watch<'a>,
}

impl Scalarised<'_> {
    /// The design vector of unit-cube point `u`.
    fn design(&self, u: &[f64]) -> Vec<f64> {
        self.problem
            .variables
            .iter()
            .zip(u)
            .map(|((_, [lo, hi]), &t)| lo + t.clamp(0.0, 1.0) * (hi - lo))
            .collect()
    }

    fn cost_of(&self, e: &Evaluated) -> f64 {
        if e.figures.is_none() {
            return 1e6;
        }
        let capped = self.cap.map_or(0.0, |(j, limit)| {
            ((e.objectives[j] - limit) / limit).max(0.0)
        });
        let violation = e.violation + capped;
        if violation > 0.0 {
            return 1e3 * (1.0 + violation);
        }
        let terms: Vec<f64> = e
            .objectives
            .iter()
            .zip(&self.weights)
            .zip(&self.scale)
            .map(|((f, w), s)| w * f / s)
            .collect();
        terms.iter().fold(f64::NEG_INFINITY, |m, &t| m.max(t)) + 1e-3 * terms.iter().sum::<f64>()
    }
}

impl CostFunction for Scalarised<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, u: &Vec<f64>) -> std::result::Result<f64, argmin::core::Error> {
        Ok(self.bulk_cost(&[u])?[0])
    }

    fn bulk_cost<P>(&self, params: &[P]) -> std::result::Result<Vec<f64>, argmin::core::Error>
    where
        P: std::borrow::Borrow<Vec<f64>> + SyncAlias,
        f64: argmin::core::SendAlias,
        Self: SyncAlias,
    {
        if self.watch.stop.load(Ordering::Relaxed) {
            return Err(Error::Interrupted.into());
        }
        let designs: Vec<Vec<f64>> = params.iter().map(|u| self.design(u.borrow())).collect();
        let done = evaluate(self.problem, self.evaluator, &designs);
        let costs = done.iter().map(|e| self.cost_of(e)).collect();
        let n = {
            let mut a = self
                .archive
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            a.extend(done);
            a.len()
        };
        (self.watch.progress)(n);
        Ok(costs)
    }
}

/// How a swarm search went.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Outcome {
    /// Every design evaluated, in order.
    pub archive: Vec<Evaluated>,
    /// Indices of the feasible non-dominated designs.
    pub front: Vec<usize>,
    /// Whether the search was stopped before its budget.
    pub interrupted: bool,
}

/// Weight vectors for `m` objectives: an even spread over the simplex (`m` = 2: `k` + 1
/// from (1, 0) to (0, 1); `m` = 3: the lattice of step 1/`k`).
pub fn trade_offs(m: usize, k: usize) -> Vec<Vec<f64>> {
    let k = k.max(1);
    match m {
        1 => vec![vec![1.0]],
        2 => (0..=k)
            .map(|i| {
                let a = i as f64 / k as f64;
                vec![1.0 - a, a]
            })
            .collect(),
        _ => (0..=k)
            .flat_map(|i| (0..=k - i).map(move |j| (i, j)))
            .map(|(i, j)| {
                let (a, b) = (i as f64 / k as f64, j as f64 / k as f64);
                vec![a, b, 1.0 - a - b]
            })
            .collect(),
    }
}

/// Runs one swarm per weight vector of `weights` with `budget` designs in all (the
/// base design is evaluated first and scales the objectives), objective `cap.0` held
/// at most `cap.1` when given. Every design evaluated is in the outcome's archive.
pub fn swarms(
    problem: &Problem,
    evaluator: &Evaluator,
    weights: &[Vec<f64>],
    budget: usize,
    cap: Option<(usize, f64)>,
    watch: &Watch,
) -> Result<Outcome> {
    let base = evaluate(problem, evaluator, &[problem.base_vector()?]);
    let scale: Vec<f64> = match &base[0].figures {
        Some(_) => base[0]
            .objectives
            .iter()
            .map(|v| v.abs().max(1e-12))
            .collect(),
        None => {
            return Err(Error::Input(format!(
                "the base design does not run: {}",
                base[0].error.as_deref().unwrap_or("")
            )));
        }
    };
    let archive = Mutex::new(base);
    let particles = problem.search.particles;
    let per = (budget.saturating_sub(1) / weights.len()).max(particles);
    // argmin evaluates the initial swarm, then one generation per iteration
    let iterations = (per / particles).saturating_sub(1).max(1) as u64;
    let d = problem.variables.len();
    let mut interrupted = false;
    for (i, w) in weights.iter().enumerate() {
        let cost = Scalarised {
            problem,
            evaluator,
            weights: w.clone(),
            scale: scale.clone(),
            cap,
            archive: &archive,
            watch,
        };
        let rng =
            Xoshiro256PlusPlus::seed_from_u64(problem.search.seed ^ (0x9e37 * (i as u64 + 1)));
        let solver =
            ParticleSwarm::new((vec![0.0; d], vec![1.0; d]), particles).with_rng_generator(rng);
        let run = Executor::new(cost, solver)
            .configure(|s| s.max_iters(iterations))
            .run();
        if let Err(e) = run {
            if watch.stop.load(Ordering::Relaxed) {
                interrupted = true;
                break;
            }
            return Err(Error::Input(format!("the particle swarm failed: {e}")));
        }
    }
    let archive = archive
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    Ok(Outcome {
        front: front_of(&archive),
        archive,
        interrupted,
    })
}

/// The grid of at most `budget` designs over the variables' bounds: n levels a variable
/// (the first ones one more while the budget allows), end points included.
pub fn grid(problem: &Problem, budget: usize) -> Vec<Vec<f64>> {
    let d = problem.variables.len();
    let base = ((budget as f64).powf(1.0 / d as f64).floor() as usize).max(2);
    let mut levels = vec![base; d];
    for k in 0..d {
        levels[k] += 1;
        if levels.iter().product::<usize>() > budget {
            levels[k] -= 1;
            break;
        }
    }
    let total: usize = levels.iter().product();
    (0..total)
        .map(|mut i| {
            problem
                .variables
                .iter()
                .zip(&levels)
                .map(|((_, [lo, hi]), &n)| {
                    let j = i % n;
                    i /= n;
                    lo + (hi - lo) * j as f64 / (n - 1) as f64
                })
                .collect()
        })
        .collect()
}

/// Evaluates [`grid`] in generations of `chunk` designs, told to `watch` as the swarms
/// are.
pub fn grid_search(
    problem: &Problem,
    evaluator: &Evaluator,
    budget: usize,
    chunk: usize,
    watch: &Watch,
) -> Outcome {
    let mut archive = Vec::new();
    let mut interrupted = false;
    for designs in grid(problem, budget).chunks(chunk.max(1)) {
        if watch.stop.load(Ordering::Relaxed) {
            interrupted = true;
            break;
        }
        archive.extend(evaluate(problem, evaluator, designs));
        (watch.progress)(archive.len());
    }
    Outcome {
        front: front_of(&archive),
        archive,
        interrupted,
    }
}
