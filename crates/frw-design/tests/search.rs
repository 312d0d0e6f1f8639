//! The design search checked against independent truth: the damping a linear model's
//! frequency response says is best, a grid of the same budget, and reruns.

use std::sync::atomic::AtomicBool;

use frw_core::modal::{LinearModel, response_rms};
use frw_core::road::RoadClass;
use frw_core::scenario::{LawKind, Scenario};
use frw_core::vehicle::{Mode, PerStation};
use frw_design::evaluate::Evaluator;
use frw_design::pareto;
use frw_design::problem::{Condition, Constraints, Objective, Problem, Search, Variables};
use frw_design::search::{self, Outcome, Watch};

/// The paper's linear model, paper mode, no fade-in.
fn paper_linear() -> Scenario {
    let mut sc = Scenario {
        mode: Mode::Paper,
        ..Scenario::default()
    };
    sc.wheel.law = LawKind::Linear;
    sc.wheel.k = Some(frw_core::wheel::PAPER_K);
    sc.road.lead_in = 0.0;
    sc
}

fn problem(
    base: Scenario,
    variables: Variables,
    mission: Vec<Condition>,
    budget: usize,
    duration: f64,
) -> Problem {
    Problem::new(
        base,
        &variables,
        mission,
        None,
        Constraints::default(),
        Search {
            objectives: vec![Objective::BodyAcc, Objective::WheelLoad],
            budget,
            compare_budget: 0,
            particles: 16,
            seed: 7,
            duration,
            ..Search::default()
        },
    )
    .unwrap()
}

fn quiet() -> (impl Fn(usize) + Sync, AtomicBool) {
    (|_: usize| {}, AtomicBool::new(false))
}

#[test]
fn the_swarm_finds_the_damping_the_linear_frequency_response_says_is_best() {
    // RMS hull acceleration of the linear model on a class-D road (white road velocity):
    // its minimum over c_s from the analytic frequency response is the truth
    let base = paper_linear();
    let speed = 10.0;
    let bounds: [f64; 2] = [1.0e3, 8.0e4];
    let analytic = |cs: f64| {
        let mut sc = base.clone();
        sc.vehicle.suspension_damping = PerStation([cs; 5]);
        let lm = LinearModel::new(&sc.model().unwrap());
        let spec = sc.road.spec();
        let f: Vec<f64> = (1..=8000).map(|k| k as f64 * 0.01).collect();
        response_rms(&lm, speed, |n| spec.profile_psd(n), &f)
            [frw_core::channels::index("body_acc").unwrap()]
    };
    let scan: Vec<(f64, f64)> = (0..=300)
        .map(|k| {
            let cs = bounds[0] * (bounds[1] / bounds[0]).powf(k as f64 / 300.0);
            (cs, analytic(cs))
        })
        .collect();
    let (cs_best, j_best) = scan
        .iter()
        .copied()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    // the optimum is inside the bounds and the objective is not flat there
    assert!(analytic(bounds[0]) > 1.05 * j_best && analytic(bounds[1]) > 1.05 * j_best);
    let p = problem(
        base.clone(),
        Variables {
            suspension_damping: Some(bounds),
            ..Variables::default()
        },
        vec![Condition {
            class: RoadClass::D,
            speed,
            weight: 1.0,
        }],
        96,
        120.0,
    );
    let ev = Evaluator::new(&p).unwrap();
    let (tell, stop) = quiet();
    let out = search::swarms(
        &p,
        &ev,
        &[vec![1.0, 0.0]],
        96,
        None,
        &Watch {
            progress: &tell,
            stop: &stop,
        },
    )
    .unwrap();
    let best = out
        .archive
        .iter()
        .min_by(|a, b| a.objectives[0].total_cmp(&b.objectives[0]))
        .unwrap();
    let found = best.x[0];
    let j = analytic(found);
    assert!(
        j <= 1.01 * j_best,
        "found c_s = {found:.0} N·s/m ({j:.5} m/s²), the frequency response's best {cs_best:.0} ({j_best:.5})"
    );
}

/// A two-variable problem on two conditions, short runs.
fn small(budget: usize) -> Problem {
    problem(
        paper_linear(),
        Variables {
            suspension_stiffness: Some([5.0e4, 2.5e5]),
            suspension_damping: Some([3.0e3, 6.0e4]),
            ..Variables::default()
        },
        vec![
            Condition {
                class: RoadClass::C,
                speed: 15.0,
                weight: 0.6,
            },
            Condition {
                class: RoadClass::D,
                speed: 8.0,
                weight: 0.4,
            },
        ],
        budget,
        20.0,
    )
}

fn run_swarms(p: &Problem) -> Outcome {
    let ev = Evaluator::new(p).unwrap();
    let (tell, stop) = quiet();
    search::swarms(
        p,
        &ev,
        &search::trade_offs(2, 5),
        p.search.budget,
        None,
        &Watch {
            progress: &tell,
            stop: &stop,
        },
    )
    .unwrap()
}

#[test]
fn the_swarms_front_dominates_a_grid_of_the_same_budget_and_reruns_are_identical() {
    let p = small(192);
    let swarm = run_swarms(&p);
    let ev = Evaluator::new(&p).unwrap();
    let (tell, stop) = quiet();
    let grid = search::grid_search(
        &p,
        &ev,
        p.search.budget,
        64,
        &Watch {
            progress: &tell,
            stop: &stop,
        },
    );
    assert!(grid.archive.len() <= p.search.budget && swarm.archive.len() <= p.search.budget + 1);
    let pts = |o: &Outcome| -> Vec<Vec<f64>> {
        o.front
            .iter()
            .map(|&i| o.archive[i].objectives.clone())
            .collect()
    };
    let (a, b) = (pts(&swarm), pts(&grid));
    let reference: Vec<f64> = (0..2)
        .map(|j| 1.1 * a.iter().chain(&b).map(|p| p[j]).fold(0.0, f64::max))
        .collect();
    let (ha, hb) = (
        pareto::hypervolume(&a, &reference),
        pareto::hypervolume(&b, &reference),
    );
    assert!(ha > hb, "hypervolume: swarm {ha} vs grid {hb}");
    assert!(
        pareto::coverage(&a, &b) > pareto::coverage(&b, &a),
        "coverage: swarm of grid {} vs grid of swarm {}",
        pareto::coverage(&a, &b),
        pareto::coverage(&b, &a)
    );
    // the same seed gives the same archive, design for design
    let again = run_swarms(&p);
    assert_eq!(again.archive, swarm.archive);
}

#[test]
fn a_stopped_search_keeps_what_it_found_and_says_so() {
    let p = small(64);
    let ev = Evaluator::new(&p).unwrap();
    let stop = AtomicBool::new(false);
    // stop after the first generation: the archive holds the base and that generation
    let tell = |n: usize| {
        if n > 1 {
            stop.store(true, std::sync::atomic::Ordering::Relaxed);
        }
    };
    let watch = Watch {
        progress: &tell,
        stop: &stop,
    };
    let out = search::swarms(&p, &ev, &search::trade_offs(2, 3), 64, None, &watch).unwrap();
    assert!(out.interrupted);
    assert_eq!(out.archive.len(), 1 + p.search.particles);
    assert!(!out.front.is_empty());
    let grid = search::grid_search(&p, &ev, 64, 16, &watch);
    assert!(grid.interrupted && grid.archive.is_empty());
}
