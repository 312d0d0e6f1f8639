//! A generation of designs over the mission: every design on each condition's road in
//! lockstep ([`frw_core::ensemble`]), on common random roads (each condition's road is
//! synthesised once and shared by every design), so that differences between designs
//! come from the designs and not from the road draw.

use std::sync::Arc;

use frw_core::ensemble::{self, WIDE};
use frw_core::metrics::Summary;
use frw_core::road::Profile;
use frw_core::simulate::Simulation;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::problem::{Objective, Problem};

/// What one design does over the mission and the shock course.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Figures {
    /// Absorbed power at the seat (W), mission-weighted mean.
    pub absorbed_power: f64,
    /// ISO 2631-1 a_w at the seat (m/s²), mission-weighted mean.
    pub a_w: f64,
    /// RMS hull acceleration at the centre of mass (m/s²), mission-weighted mean.
    pub body_acc: f64,
    /// RMS dynamic wheel load over the five wheels (N), mission-weighted mean.
    pub wheel_load: f64,
    /// Peak seat acceleration over the shock course (g), if there is one.
    pub shock: Option<f64>,
    /// Largest share of time any wheel was off the track, any condition.
    pub lift_off: f64,
    /// Largest suspension deflection |defl_i| (m), any station, any run.
    pub travel: f64,
    /// Largest static wheel deflection (m), any station (0 in paper mode).
    pub static_deflection: f64,
    /// Largest static suspension deflection, the sag W_i/k_s (m), any station (0 in
    /// paper mode).
    pub sag: f64,
}

impl Figures {
    /// The value of objective `o`.
    pub fn objective(&self, o: Objective) -> f64 {
        match o {
            Objective::AbsorbedPower => self.absorbed_power,
            Objective::AW => self.a_w,
            Objective::BodyAcc => self.body_acc,
            Objective::WheelLoad => self.wheel_load,
            Objective::Shock => self.shock.unwrap_or(f64::NAN),
            Objective::Travel => self.travel,
        }
    }

    /// How far outside the problem's constraints (0 when feasible): the sum of each
    /// violated constraint's excess over its limit, relative to the limit.
    pub fn violation(&self, p: &Problem) -> f64 {
        let c = &p.constraints;
        let over = |v: f64, limit: Option<f64>| limit.map_or(0.0, |l| ((v - l) / l).max(0.0));
        let mut v = over(self.lift_off, c.lift_off)
            + over(self.travel, c.travel)
            + over(self.shock.unwrap_or(0.0), c.shock);
        // paper mode has no static preload: the static ranges do not apply
        if p.base.mode == frw_core::vehicle::Mode::Physical {
            let range = |d: f64, r: Option<[f64; 2]>| {
                r.map_or(0.0, |[lo, hi]| {
                    ((lo - d) / hi).max(0.0) + ((d - hi) / hi).max(0.0)
                })
            };
            v += range(self.static_deflection, c.static_deflection) + range(self.sag, c.sag);
        }
        v
    }
}

/// The mission's roads, built once, and the problem they serve.
#[derive(Debug)]
pub struct Evaluator<'a> {
    problem: &'a Problem,
    /// Each condition's road (with its fade-in).
    roads: Vec<Arc<Profile>>,
    /// The shock course's road (with its obstacles).
    shock_road: Option<Arc<Profile>>,
}

impl<'a> Evaluator<'a> {
    /// Synthesises each condition's road (the same for every design).
    pub fn new(problem: &'a Problem) -> Result<Self> {
        let roads = (0..problem.mission.len())
            .into_par_iter()
            .map(|k| Ok(Simulation::new(&problem.condition(&problem.base, k), None)?.road))
            .collect::<Result<Vec<_>>>()?;
        let shock_road = match problem.shock_course(&problem.base) {
            Some(sc) => Some(Simulation::new(&sc, None)?.road),
            None => None,
        };
        Ok(Evaluator {
            problem,
            roads,
            shock_road,
        })
    }

    /// Runs per design over the mission (and the shock course): conditions × designs,
    /// [`WIDE`] designs to an ensemble, on every thread.
    pub fn evaluate(&self, designs: &[Vec<f64>]) -> Vec<Result<Figures>> {
        let p = self.problem;
        let scenarios: Vec<Result<frw_core::scenario::Scenario>> =
            designs.iter().map(|x| p.scenario(x)).collect();
        // one job per (run, group of designs): run k < mission.len() is condition k, the
        // last the shock course
        let runs = p.mission.len() + usize::from(self.shock_road.is_some());
        let groups = designs.len().div_ceil(WIDE);
        let jobs: Vec<(usize, usize)> = (0..runs)
            .flat_map(|k| (0..groups).map(move |g| (k, g)))
            .collect();
        let done: Vec<Vec<Result<Summary>>> = jobs
            .par_iter()
            .map(|&(k, g)| {
                let members = g * WIDE..((g + 1) * WIDE).min(designs.len());
                self.run_group(k, &scenarios[members])
            })
            .collect();
        // summaries[design][run]
        let mut summaries: Vec<Vec<Option<Result<Summary>>>> = (0..designs.len())
            .map(|_| (0..runs).map(|_| None).collect())
            .collect();
        for ((k, g), group) in jobs.into_iter().zip(done) {
            for (j, s) in group.into_iter().enumerate() {
                summaries[g * WIDE + j][k] = Some(s);
            }
        }
        summaries
            .into_iter()
            .zip(&scenarios)
            .map(|(runs, sc)| {
                let sc = sc.as_ref().map_err(Clone::clone)?;
                let runs: Vec<Summary> = runs
                    .into_iter()
                    .map(|s| s.expect("every run of every design"))
                    .collect::<Result<_>>()?;
                self.figures(sc, &runs)
            })
            .collect()
    }

    /// Run `k` of each of `members` (a scenario that does not validate is its error):
    /// in one ensemble when they can share it, else one at a time.
    fn run_group(
        &self,
        k: usize,
        members: &[Result<frw_core::scenario::Scenario>],
    ) -> Vec<Result<Summary>> {
        let p = self.problem;
        let sims: Vec<Result<Simulation>> = members
            .iter()
            .map(|sc| {
                let sc = sc.as_ref().map_err(Clone::clone)?;
                let (run, road) = if k < p.mission.len() {
                    (p.condition(sc, k), &self.roads[k])
                } else {
                    let course = p.shock_course(sc).expect("a shock course");
                    (course, self.shock_road.as_ref().expect("its road"))
                };
                Ok(Simulation::on_road(&run, Arc::clone(road))?)
            })
            .collect();
        let ok: Vec<&Simulation> = sims.iter().filter_map(|s| s.as_ref().ok()).collect();
        let together = ok.len() > 1
            && ok.len() == sims.len()
            && ok[1..].iter().all(|s| ensemble::compatible(ok[0], s));
        if together {
            let sims: Vec<Simulation> = sims.into_iter().map(|s| s.expect("checked")).collect();
            let seats: Vec<f64> = members
                .iter()
                .map(|sc| sc.as_ref().map_or(0.5, |s| s.comfort.seat_x))
                .collect();
            return match ensemble::summarize(&sims, &seats) {
                Ok(rows) => rows.into_iter().map(|r| r.map_err(Error::from)).collect(),
                Err(e) => sims.iter().map(|_| Err(Error::from(e.clone()))).collect(),
            };
        }
        sims.into_iter()
            .zip(members)
            .map(|(s, sc)| {
                let seat = sc.as_ref().map_or(0.5, |s| s.comfort.seat_x);
                let mut ignore =
                    |_: &frw_core::channels::Sample| std::ops::ControlFlow::Continue(());
                Ok(s?.summarize(seat, &mut ignore)?)
            })
            .collect()
    }

    /// The figures of one design from its runs (the mission's, then the shock course's).
    fn figures(&self, sc: &frw_core::scenario::Scenario, runs: &[Summary]) -> Result<Figures> {
        let p = self.problem;
        let shares = p.shares();
        let stat = |s: &Summary, name: &str| {
            s.stats
                .iter()
                .find(|c| c.name == name)
                .map(|c| (c.max_abs, c.rms))
                .expect("every dictionary channel")
        };
        let mission = &runs[..p.mission.len()];
        let mean = |f: &dyn Fn(&Summary) -> f64| -> f64 {
            mission.iter().zip(&shares).map(|(s, w)| w * f(s)).sum()
        };
        let wheel_load = |s: &Summary| {
            ((1..=5)
                .map(|i| stat(s, &format!("dyn_load_{i}")).1.powi(2))
                .sum::<f64>()
                / 5.0)
                .sqrt()
        };
        let lift_off = mission
            .iter()
            .flat_map(|s| (1..=5).map(move |i| 1.0 - stat(s, &format!("contact_{i}")).1.powi(2)))
            .fold(0.0, f64::max);
        let travel = runs
            .iter()
            .flat_map(|s| (1..=5).map(move |i| stat(s, &format!("defl_{i}")).0))
            .fold(0.0, f64::max);
        let shock = runs[p.mission.len()..].first().map(|s| {
            s.shock
                .iter()
                .map(|r| r.peak_g)
                .fold(f64::NEG_INFINITY, f64::max)
        });
        let model = sc.model()?;
        let figures = Figures {
            absorbed_power: mean(&|s| s.seat.absorbed_power),
            a_w: mean(&|s| s.seat.a_w),
            body_acc: mean(&|s| stat(s, "body_acc").1),
            wheel_load: mean(&wheel_load),
            shock,
            lift_off: lift_off.max(0.0),
            travel,
            static_deflection: model.op.delta0.iter().fold(0.0, |m, d| m.max(d.abs())),
            sag: model
                .op
                .static_load
                .iter()
                .zip(&model.params.suspension_stiffness.0)
                .fold(0.0, |m, (w, k)| m.max(w / k)),
        };
        let values = [
            figures.absorbed_power,
            figures.a_w,
            figures.body_acc,
            figures.wheel_load,
            figures.travel,
        ];
        if values.iter().any(|v| !v.is_finite()) {
            return Err(Error::Input(format!(
                "a design's run diverged ({}); narrow the variables' bounds",
                p.variables
                    .iter()
                    .map(|(v, _)| format!("{} = {}", v.name(), v.of(sc).unwrap_or(f64::NAN)))
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
        Ok(figures)
    }
}
