//! `frw design`: the Pareto front of a design file's objectives over its mission, the
//! paper's wheels and the bundled design marked against it, the best ride for each wheel
//! load, and the paper's question (does the quadratic law ride better than the best
//! linear wheel?) in physical and paper mode.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use frw_core::vehicle::Mode;
use frw_core::wheel::{PAPER_K, PAPER_K1, PAPER_K2};
use frw_design::evaluate::{Evaluator, Figures};
use frw_design::pareto;
use frw_design::problem::{Condition, Problem, Variable};
use frw_design::search::{self, Evaluated, Outcome, Watch};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// What `frw design` is asked for.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DesignRequest {
    /// The design file (TOML).
    pub design: PathBuf,
    /// Write the front (CSV) and each front design's scenario here.
    pub out: Option<PathBuf>,
    /// How the front is searched.
    pub search: Method,
    /// Also run the grid search of the same budget and compare the fronts.
    pub grid: bool,
}

/// How `frw design` searches the front.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// argmin's particle swarm by decomposition ([`search::swarms`]).
    #[default]
    Swarm,
    /// A grid of the same budget ([`search::grid`]): the baseline.
    Grid,
}

/// A variable searched.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VariableRow {
    /// Its name.
    pub name: String,
    /// The scenario key it sets.
    pub key: String,
    /// Its unit.
    pub unit: String,
    /// Its bounds.
    pub bounds: [f64; 2],
}

/// One design, as the report shows it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignRow {
    /// Its values, by variable name.
    pub values: BTreeMap<String, f64>,
    /// Its objectives, by name.
    pub objectives: BTreeMap<String, f64>,
    /// Everything its runs gave.
    pub figures: Option<Figures>,
    /// Whether it meets every constraint.
    pub feasible: bool,
}

/// A reference design marked on the front.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mark {
    /// What it is.
    pub label: String,
    /// How it does.
    pub design: DesignRow,
}

/// A row of the table "best first objective for the second at most X".
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BestRow {
    /// The second objective's limit.
    pub at_most: f64,
    /// The front design with the lowest first objective within it.
    pub design: DesignRow,
}

/// The paper's question in one mode: the best quadratic wheel against the best linear
/// one, each with the suspension searched too, for the first objective with the second
/// no worse than the bundled design's.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LawComparison {
    /// `physical` or `paper`.
    pub mode: String,
    /// The second objective's cap (the bundled design's value in this mode).
    pub cap: f64,
    /// The best quadratic design found.
    pub quadratic: Option<DesignRow>,
    /// The best linear design found (k2 = 0).
    pub linear: Option<DesignRow>,
    /// How much lower the quadratic law's first objective is (%, positive: it rides
    /// better).
    pub gain_percent: Option<f64>,
    /// Designs evaluated for the comparison.
    pub evaluations: usize,
}

/// The swarm's front against the grid of the same budget.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GridComparison {
    /// Designs the grid evaluated.
    pub evaluations: usize,
    /// Its front's size.
    pub front: usize,
    /// The hypervolume of the swarm's front and the grid's, to a common reference (the
    /// worst feasible value of each objective over both archives, ×1.1), objectives
    /// scaled by the bundled design's.
    pub hypervolume: [f64; 2],
    /// The share of the grid's front that the swarm's front dominates or equals, and the
    /// other way round.
    pub coverage: [f64; 2],
}

/// What `frw design` reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignReport {
    /// The design file.
    pub design: PathBuf,
    /// The base vehicle's scenario.
    pub scenario: PathBuf,
    /// The mode the front is searched in.
    pub mode: String,
    /// How the front was searched.
    pub search: Method,
    /// The variables searched.
    pub variables: Vec<VariableRow>,
    /// The objectives, `[name, unit]`.
    pub objectives: Vec<[String; 2]>,
    /// The mission.
    pub mission: Vec<Condition>,
    /// Designs the front's search evaluated.
    pub evaluations: usize,
    /// Whether the search was stopped before its budget (the front is the one so far).
    pub interrupted: bool,
    /// The feasible non-dominated designs, by the first objective.
    pub front: Vec<DesignRow>,
    /// The bundled design and the paper's two wheels, on the same mission.
    pub marks: Vec<Mark>,
    /// Best first objective for each limit on the second.
    pub best: Vec<BestRow>,
    /// Quadratic against linear, physical and paper mode.
    pub laws: Vec<LawComparison>,
    /// The grid baseline, when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub grid: Option<GridComparison>,
    /// Files written.
    pub outputs: Vec<PathBuf>,
    /// Wall time (s).
    pub seconds: f64,
}

/// The row of design `e` of `problem`.
fn row(problem: &Problem, e: &Evaluated) -> DesignRow {
    DesignRow {
        values: problem
            .variables
            .iter()
            .zip(&e.x)
            .map(|((v, _), &x)| (v.name().to_string(), x))
            .collect(),
        objectives: problem
            .objectives()
            .iter()
            .zip(&e.objectives)
            .map(|(o, &f)| (o.name().to_string(), f))
            .collect(),
        figures: e.figures.clone(),
        feasible: e.feasible(),
    }
}

/// The design of `problem`'s base with the wheel law `(k1, k2)`.
fn with_wheel(problem: &Problem, k1: f64, k2: f64) -> Result<Vec<f64>> {
    let mut sc = problem.base.clone();
    Variable::K1.set(&mut sc, k1)?;
    Variable::K2.set(&mut sc, k2)?;
    Ok(problem
        .variables
        .iter()
        .map(|(v, _)| v.of(&sc))
        .collect::<frw_design::Result<_>>()?)
}

/// Evaluates `designs` (each the design file's variables in its `[variables]` order, k1,
/// k2, suspension_stiffness, suspension_damping as given) over its mission on its common
/// random roads: one row each, as the report's. Any worker evaluating the same designs of
/// the same file gets the same rows, so generations can be spread over executors.
pub fn evaluate(design_file: &Path, designs: &[Vec<f64>]) -> Result<Vec<DesignRow>> {
    let file = frw_io::design_file::load(design_file)?;
    let problem = &file.problem;
    let d = problem.variables.len();
    if let Some((k, x)) = designs.iter().enumerate().find(|(_, x)| x.len() != d) {
        return Err(Error::Input(format!(
            "design {k} has {} values; {} takes {d} ({})",
            x.len(),
            design_file.display(),
            problem
                .variables
                .iter()
                .map(|(v, _)| v.name())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    let evaluator = Evaluator::new(problem)?;
    Ok(search::evaluate(problem, &evaluator, designs)
        .iter()
        .map(|e| row(problem, e))
        .collect())
}

/// Progress of a design run: `(stage, designs done, designs in the stage)`.
pub type Progress<'a> = &'a (dyn Fn(&str, usize, usize) + Sync);

/// Runs `frw design`: the front, the marks, the law comparison and (asked for) the grid.
/// `stop` ends each stage after its running generation, keeping what was found.
pub fn design(req: &DesignRequest, progress: Progress, stop: &AtomicBool) -> Result<DesignReport> {
    let started = std::time::Instant::now();
    let file = frw_io::design_file::load(&req.design)?;
    let problem = &file.problem;
    let evaluator = Evaluator::new(problem)?;
    let budget = problem.search.budget;
    let m = problem.objectives().len();
    let spread = if m == 2 { 7 } else { 3 };
    let weights = search::trade_offs(m, spread);
    let watch = |stage: &'static str, total: usize| move |n: usize| progress(stage, n, total);
    let tell = watch("front", budget);
    let front_watch = Watch {
        progress: &tell,
        stop,
    };
    let chunk = 8 * problem.search.particles;
    let outcome = match req.search {
        Method::Swarm => search::swarms(problem, &evaluator, &weights, budget, None, &front_watch)?,
        Method::Grid => search::grid_search(problem, &evaluator, budget, chunk, &front_watch),
    };
    let mut front: Vec<&Evaluated> = outcome.front.iter().map(|&i| &outcome.archive[i]).collect();
    front.sort_by(|a, b| a.objectives[0].total_cmp(&b.objectives[0]));
    let marks = marks(problem, &evaluator)?;
    let best = best_rows(problem, &front);
    let laws = if problem.variables.iter().any(|(v, _)| *v == Variable::K2)
        && problem.search.compare_budget > 0
    {
        [Mode::Physical, Mode::Paper]
            .into_iter()
            .map(|mode| compare_laws(problem, mode, progress, stop))
            .collect::<Result<Vec<_>>>()?
    } else {
        vec![]
    };
    let grid = if req.grid {
        let tell = watch("grid", budget);
        let g = search::grid_search(
            problem,
            &evaluator,
            budget,
            chunk,
            &Watch {
                progress: &tell,
                stop,
            },
        );
        let scale: Vec<f64> = problem
            .objectives()
            .iter()
            .map(|o| marks[0].design.objectives[o.name()].abs().max(1e-12))
            .collect();
        Some(grid_comparison(&outcome, &g, &scale))
    } else {
        None
    };
    let outputs = match &req.out {
        Some(dir) => write_outputs(dir, &file, &front)?,
        None => vec![],
    };
    Ok(DesignReport {
        design: req.design.clone(),
        scenario: file.base.path.clone(),
        mode: mode_name(problem.base.mode).into(),
        search: req.search,
        variables: problem
            .variables
            .iter()
            .map(|(v, b)| VariableRow {
                name: v.name().into(),
                key: v.key().into(),
                unit: v.unit().into(),
                bounds: *b,
            })
            .collect(),
        objectives: problem
            .objectives()
            .iter()
            .map(|o| [o.name().to_string(), o.unit().to_string()])
            .collect(),
        mission: problem.mission.clone(),
        evaluations: outcome.archive.len(),
        interrupted: outcome.interrupted,
        front: front.iter().map(|e| row(problem, e)).collect(),
        marks,
        best,
        laws,
        grid,
        outputs,
        seconds: started.elapsed().as_secs_f64(),
    })
}

fn mode_name(m: Mode) -> &'static str {
    match m {
        Mode::Physical => "physical",
        Mode::Paper => "paper",
    }
}

/// The bundled design and the paper's two wheels (on the bundled suspension).
fn marks(problem: &Problem, evaluator: &Evaluator) -> Result<Vec<Mark>> {
    let designs = vec![
        problem.base_vector()?,
        with_wheel(problem, PAPER_K, 0.0)?,
        with_wheel(problem, PAPER_K1, PAPER_K2)?,
    ];
    let labels = [
        format!(
            "bundled design ({})",
            problem.base.name.as_deref().unwrap_or("the base scenario")
        ),
        format!("paper's linear wheel (K = {PAPER_K:.3e} N/m)"),
        format!("paper's quadratic wheel (k1 = {PAPER_K1:.3e} N/m, k2 = {PAPER_K2:.3e} N/m²)"),
    ];
    Ok(search::evaluate(problem, evaluator, &designs)
        .iter()
        .zip(labels)
        .map(|(e, label)| Mark {
            label,
            design: row(problem, e),
        })
        .collect())
}

/// Best first objective on the front for five limits on the second, from its lowest to
/// its highest value on the front.
fn best_rows(problem: &Problem, front: &[&Evaluated]) -> Vec<BestRow> {
    let Some((lo, hi)) = front
        .iter()
        .map(|e| e.objectives[1])
        .fold(None, |acc: Option<(f64, f64)>, v| {
            Some(acc.map_or((v, v), |(a, b)| (a.min(v), b.max(v))))
        })
    else {
        return vec![];
    };
    let mut rows: Vec<BestRow> = (0..5)
        .map(|k| lo + (hi - lo) * k as f64 / 4.0)
        .filter_map(|limit| {
            front
                .iter()
                .filter(|e| e.objectives[1] <= limit * (1.0 + 1e-12))
                .min_by(|a, b| a.objectives[0].total_cmp(&b.objectives[0]))
                .map(|e| BestRow {
                    at_most: limit,
                    design: row(problem, e),
                })
        })
        .collect();
    rows.dedup_by(|a, b| a.design == b.design);
    rows
}

/// The paper's question in `mode`: one swarm for the first objective, the second capped
/// at the bundled design's, with the quadratic law and with k2 = 0.
fn compare_laws(
    problem: &Problem,
    mode: Mode,
    progress: Progress,
    stop: &AtomicBool,
) -> Result<LawComparison> {
    let quadratic = problem.in_mode(mode);
    let linear = quadratic.linear()?;
    let budget = problem.search.compare_budget;
    let ev_q = Evaluator::new(&quadratic)?;
    let base = search::evaluate(&quadratic, &ev_q, &[quadratic.base_vector()?]);
    let cap = base[0].objectives[1];
    let stage = format!("laws, {} mode", mode_name(mode));
    let mut first = vec![0.0; quadratic.objectives().len()];
    first[0] = 1.0;
    // one swarm on the first objective, the second capped; `offset` designs done before
    let best_of = |p: &Problem, ev: &Evaluator, offset: usize| {
        let tell = |n: usize| progress(&stage, offset + n, 2 * budget);
        search::swarms(
            p,
            ev,
            std::slice::from_ref(&first),
            budget,
            Some((1, cap)),
            &Watch {
                progress: &tell,
                stop,
            },
        )
    };
    let q = best_of(&quadratic, &ev_q, 0)?;
    let l = best_of(&linear, &Evaluator::new(&linear)?, budget)?;
    let best = |o: &Outcome| {
        o.archive
            .iter()
            .filter(|e| e.feasible() && e.objectives[1] <= cap)
            .min_by(|a, b| a.objectives[0].total_cmp(&b.objectives[0]))
            .cloned()
    };
    let (bq, bl) = (best(&q), best(&l));
    let gain_percent = match (&bq, &bl) {
        (Some(a), Some(b)) => Some(100.0 * (b.objectives[0] - a.objectives[0]) / b.objectives[0]),
        _ => None,
    };
    Ok(LawComparison {
        mode: mode_name(mode).into(),
        cap,
        quadratic: bq.as_ref().map(|e| row(&quadratic, e)),
        linear: bl.as_ref().map(|e| row(&linear, e)),
        gain_percent,
        evaluations: q.archive.len() + l.archive.len(),
    })
}

/// The swarm's front against the grid's: hypervolumes to a common reference and the
/// coverage both ways.
fn grid_comparison(swarm: &Outcome, grid: &Outcome, scale: &[f64]) -> GridComparison {
    let pts = |o: &Outcome| -> Vec<Vec<f64>> {
        o.front
            .iter()
            .map(|&i| o.archive[i].objectives.clone())
            .collect()
    };
    let (a, b) = (pts(swarm), pts(grid));
    let norm = |v: &[Vec<f64>]| -> Vec<Vec<f64>> {
        v.iter()
            .map(|p| p.iter().zip(scale).map(|(x, s)| x / s).collect())
            .collect()
    };
    let (na, nb) = (norm(&a), norm(&b));
    let m = scale.len();
    let reference: Vec<f64> = (0..m)
        .map(|j| {
            1.1 * na
                .iter()
                .chain(&nb)
                .map(|p| p[j])
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .collect();
    GridComparison {
        evaluations: grid.archive.len(),
        front: grid.front.len(),
        hypervolume: [
            pareto::hypervolume(&na, &reference),
            pareto::hypervolume(&nb, &reference),
        ],
        coverage: [pareto::coverage(&a, &b), pareto::coverage(&b, &a)],
    }
}

/// Writes `front.csv` and `front_NNN.toml` (each front design's scenario) in `dir`.
fn write_outputs(
    dir: &Path,
    file: &frw_io::design_file::DesignFile,
    front: &[&Evaluated],
) -> Result<Vec<PathBuf>> {
    let problem = &file.problem;
    std::fs::create_dir_all(dir).map_err(|e| {
        Error::Input(format!(
            "cannot create the output directory {}: {e}",
            dir.display()
        ))
    })?;
    let mut out = vec![];
    let mut csv = String::from("design");
    for (v, _) in &problem.variables {
        csv += &format!(",{}", v.name());
    }
    for o in problem.objectives() {
        csv += &format!(",{}", o.name());
    }
    csv += ",lift_off,travel,shock,static_deflection,scenario\n";
    for (k, e) in front.iter().enumerate() {
        let name = format!("front_{k:03}.toml");
        let sc = problem.scenario(&e.x)?;
        let mut text = format!(
            "# frw design: design {k} of the front of {} ({})\n",
            file.base.path.display(),
            problem
                .objectives()
                .iter()
                .zip(&e.objectives)
                .map(|(o, v)| format!("{} = {v:.6} {}", o.name(), o.unit()))
                .collect::<Vec<_>>()
                .join(", ")
        );
        text += &frw_io::scenario_file::to_toml(&sc);
        let path = dir.join(&name);
        frw_io::atomic::write_atomic(&path, |w| w.write_all(text.as_bytes()))?;
        out.push(path);
        csv += &k.to_string();
        for v in e.x.iter().chain(&e.objectives) {
            csv += &format!(",{v}");
        }
        let f = e.figures.as_ref().expect("a front design ran");
        csv += &format!(
            ",{},{},{},{},{name}\n",
            f.lift_off,
            f.travel,
            f.shock.map_or(String::new(), |s| s.to_string()),
            f.static_deflection
        );
    }
    let path = dir.join("front.csv");
    frw_io::atomic::write_atomic(&path, |w| w.write_all(csv.as_bytes()))?;
    out.insert(0, path);
    Ok(out)
}
