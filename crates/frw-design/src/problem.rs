//! The design description: the variables and their bounds, the mission the vehicle
//! drives, the objectives and the constraints (a `frw design` file's tables, checked).

use frw_core::road::RoadClass;
use frw_core::scenario::{LawKind, Scenario};
use frw_core::travel::Speed;
use frw_core::vehicle::PerStation;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// A design variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Variable {
    /// The road wheel's linear coefficient k1 (N/m) of F = k1·δ + k2·δ·|δ|.
    K1,
    /// The road wheel's quadratic coefficient k2 (N/m²); 0 is the linear wheel K = k1.
    K2,
    /// The suspension stiffness k_s (N/m), every station.
    SuspensionStiffness,
    /// The suspension damping c_s (N·s/m), every station.
    SuspensionDamping,
}

impl Variable {
    /// Every variable, in the order a design vector holds them.
    pub const ALL: [Variable; 4] = [
        Variable::K1,
        Variable::K2,
        Variable::SuspensionStiffness,
        Variable::SuspensionDamping,
    ];

    /// The variable's name (its key in `[variables]` and in reports).
    pub fn name(self) -> &'static str {
        match self {
            Variable::K1 => "k1",
            Variable::K2 => "k2",
            Variable::SuspensionStiffness => "suspension_stiffness",
            Variable::SuspensionDamping => "suspension_damping",
        }
    }

    /// The scenario key it sets.
    pub fn key(self) -> &'static str {
        match self {
            Variable::K1 => "wheel.k1",
            Variable::K2 => "wheel.k2",
            Variable::SuspensionStiffness => "vehicle.suspension_stiffness",
            Variable::SuspensionDamping => "vehicle.suspension_damping",
        }
    }

    /// Its unit.
    pub fn unit(self) -> &'static str {
        match self {
            Variable::K1 | Variable::SuspensionStiffness => "N/m",
            Variable::K2 => "N/m²",
            Variable::SuspensionDamping => "N·s/m",
        }
    }

    /// Its value in scenario `sc` (a linear wheel's K is k1 with k2 = 0).
    pub fn of(self, sc: &Scenario) -> Result<f64> {
        let law = sc.wheel.law()?;
        Ok(match (self, law) {
            (Variable::K1, frw_core::wheel::WheelLaw::Linear { k }) => k,
            (Variable::K2, frw_core::wheel::WheelLaw::Linear { .. }) => 0.0,
            (Variable::K1, frw_core::wheel::WheelLaw::Quadratic { k1, .. }) => k1,
            (Variable::K2, frw_core::wheel::WheelLaw::Quadratic { k2, .. }) => k2,
            (Variable::SuspensionStiffness, _) => sc.vehicle.suspension_stiffness.0[0],
            (Variable::SuspensionDamping, _) => sc.vehicle.suspension_damping.0[0],
        })
    }

    /// Sets the variable to `value` in `sc` (the wheel becomes the quadratic law, which
    /// is the linear one at k2 = 0).
    pub fn set(self, sc: &mut Scenario, value: f64) -> Result<()> {
        if matches!(self, Variable::K1 | Variable::K2) && sc.wheel.law == LawKind::Linear {
            let k = sc.wheel.law()?;
            sc.wheel.law = LawKind::Quadratic;
            sc.wheel.k1 = Some(match k {
                frw_core::wheel::WheelLaw::Linear { k } => k,
                frw_core::wheel::WheelLaw::Quadratic { k1, .. } => k1,
            });
            sc.wheel.k2 = Some(0.0);
            sc.wheel.k = None;
        }
        match self {
            Variable::K1 => sc.wheel.k1 = Some(value),
            Variable::K2 => sc.wheel.k2 = Some(value),
            Variable::SuspensionStiffness => {
                sc.vehicle.suspension_stiffness = PerStation([value; 5]);
            }
            Variable::SuspensionDamping => sc.vehicle.suspension_damping = PerStation([value; 5]),
        }
        Ok(())
    }
}

/// `[variables]`: each variable searched, with its bounds `[low, high]`; those left out
/// keep the base scenario's value.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variables {
    /// k1 bounds (N/m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k1: Option<[f64; 2]>,
    /// k2 bounds (N/m²).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k2: Option<[f64; 2]>,
    /// Suspension stiffness bounds (N/m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub suspension_stiffness: Option<[f64; 2]>,
    /// Suspension damping bounds (N·s/m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub suspension_damping: Option<[f64; 2]>,
}

impl Variables {
    /// The variables searched, in [`Variable::ALL`] order, with their bounds.
    pub fn searched(&self) -> Vec<(Variable, [f64; 2])> {
        let b = [
            self.k1,
            self.k2,
            self.suspension_stiffness,
            self.suspension_damping,
        ];
        Variable::ALL
            .into_iter()
            .zip(b)
            .filter_map(|(v, b)| b.map(|b| (v, b)))
            .collect()
    }
}

/// One condition of the mission: a road class driven at a speed for a share of the
/// vehicle's time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Condition {
    /// ISO 8608 road class.
    pub class: RoadClass,
    /// Speed (m/s).
    pub speed: f64,
    /// Share of the mission (any positive number; the shares are normalised).
    pub weight: f64,
}

/// The shock test: the base vehicle (with each design's values) driven over a scenario's
/// obstacle course.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShockTest {
    /// The obstacle course's scenario (its vehicle is replaced by the base's).
    pub scenario: std::path::PathBuf,
    /// Speed over it (m/s); the course scenario's when left out.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed: Option<f64>,
}

/// What a design is judged by (each minimised).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// Absorbed power at the seat (W), averaged over the mission by its weights.
    AbsorbedPower,
    /// ISO 2631-1 weighted RMS a_w at the seat (m/s²), averaged over the mission.
    AW,
    /// RMS hull acceleration at the centre of mass (m/s²), averaged over the mission.
    BodyAcc,
    /// RMS dynamic wheel load over the five wheels (N), averaged over the mission.
    WheelLoad,
    /// Peak seat acceleration over the shock course (g).
    Shock,
    /// Largest suspension deflection |defl_i| (m), any station, any run: the rattle space
    /// a design needs.
    Travel,
}

impl Objective {
    /// Its name in files and reports.
    pub fn name(self) -> &'static str {
        match self {
            Objective::AbsorbedPower => "absorbed_power",
            Objective::AW => "a_w",
            Objective::BodyAcc => "body_acc",
            Objective::WheelLoad => "wheel_load",
            Objective::Shock => "shock",
            Objective::Travel => "travel",
        }
    }

    /// Its unit.
    pub fn unit(self) -> &'static str {
        match self {
            Objective::AbsorbedPower => "W",
            Objective::AW | Objective::BodyAcc => "m/s²",
            Objective::WheelLoad => "N",
            Objective::Shock => "g",
            Objective::Travel => "m",
        }
    }
}

/// `[constraints]`: a design outside any of them is infeasible (kept in the archive, never
/// on the front).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Constraints {
    /// Largest share of the time any wheel may be off the track, in any condition.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lift_off: Option<f64>,
    /// Largest suspension deflection |defl_i| (m), any station, any condition: the
    /// travel to the bump stop.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub travel: Option<f64>,
    /// Largest peak seat acceleration over the shock course (g).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shock: Option<f64>,
    /// The road wheel's static deflection under its static load (m), `[low, high]`, at the
    /// most deflected station (physical mode only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub static_deflection: Option<[f64; 2]>,
    /// The suspension's static deflection W_i/k_s (m), `[low, high]`, at the most
    /// deflected station (physical mode only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sag: Option<[f64; 2]>,
}

/// `[design]`: the base vehicle, the objectives and the search's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Search {
    /// The base vehicle's scenario file (relative to the design file).
    pub scenario: std::path::PathBuf,
    /// Two or three objectives, each minimised.
    pub objectives: Vec<Objective>,
    /// Designs evaluated by the search (the front's budget).
    pub budget: usize,
    /// Designs evaluated by each of the four searches that compare the quadratic law with
    /// the best linear wheel (physical and paper mode); 0 skips the comparison.
    pub compare_budget: usize,
    /// Particles of each swarm.
    pub particles: usize,
    /// Seed of the swarms and of the mission's roads.
    pub seed: u64,
    /// Duration of each mission run (s).
    pub duration: f64,
}

impl Default for Search {
    fn default() -> Self {
        Search {
            scenario: "m113_frw.toml".into(),
            objectives: vec![Objective::AbsorbedPower, Objective::WheelLoad],
            budget: 2000,
            compare_budget: 300,
            particles: 16,
            seed: 1,
            duration: 60.0,
        }
    }
}

/// A design problem, checked: the base vehicle, what may change, where it drives and
/// what counts.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// The base vehicle (the bundled design the front is measured against).
    pub base: Scenario,
    /// The variables searched, with their bounds.
    pub variables: Vec<(Variable, [f64; 2])>,
    /// The mission's conditions.
    pub mission: Vec<Condition>,
    /// The shock test, if any.
    pub shock: Option<Scenario>,
    /// The constraints.
    pub constraints: Constraints,
    /// The search's settings.
    pub search: Search,
}

impl Problem {
    /// Checks the parts and builds the problem. `shock` is the shock course's scenario
    /// with the [`ShockTest`] speed applied.
    pub fn new(
        base: Scenario,
        variables: &Variables,
        mission: Vec<Condition>,
        shock: Option<Scenario>,
        constraints: Constraints,
        search: Search,
    ) -> Result<Problem> {
        let objectives = &search.objectives;
        fn bad<T>(key: &str, why: String, fix: &str) -> Result<T> {
            Err(Error::Input(format!("design: `{key}` {why}; {fix}")))
        }
        let vars = variables.searched();
        if vars.is_empty() {
            return bad(
                "variables",
                "names no variable".into(),
                "give bounds for k1, k2, suspension_stiffness or suspension_damping",
            );
        }
        for (v, [lo, hi]) in &vars {
            let min = if *v == Variable::K2 {
                0.0
            } else {
                f64::MIN_POSITIVE
            };
            if !(lo.is_finite() && hi.is_finite() && *lo >= min && hi > lo) {
                return bad(
                    &format!("variables.{}", v.name()),
                    format!("is [{lo}, {hi}] {}", v.unit()),
                    "give [low, high] with 0 < low < high (k2 may start at 0, the linear wheel)",
                );
            }
        }
        if mission.is_empty() {
            return bad(
                "mission",
                "is empty".into(),
                "add [[mission]] tables with class, speed and weight",
            );
        }
        for (i, c) in mission.iter().enumerate() {
            if !(c.speed > 0.0 && c.speed.is_finite()) {
                return bad(
                    &format!("mission[{i}].speed"),
                    format!("is {} m/s", c.speed),
                    "give a speed > 0",
                );
            }
            if !(c.weight > 0.0 && c.weight.is_finite()) {
                return bad(
                    &format!("mission[{i}].weight"),
                    format!("is {}", c.weight),
                    "give a share > 0",
                );
            }
        }
        if !(2..=3).contains(&objectives.len()) {
            return bad(
                "design.objectives",
                format!("names {} objectives", objectives.len()),
                "give two or three (a front needs two)",
            );
        }
        if (1..objectives.len()).any(|i| objectives[..i].contains(&objectives[i])) {
            return bad(
                "design.objectives",
                "names one objective twice".into(),
                "give each once",
            );
        }
        let needs_shock =
            search.objectives.contains(&Objective::Shock) || constraints.shock.is_some();
        if needs_shock && shock.is_none() {
            return bad(
                "shock",
                "is missing, but the shock is an objective or a constraint".into(),
                "add [shock] scenario = \"a course with obstacles.toml\"",
            );
        }
        if let Some(s) = &shock
            && s.road.obstacles.is_empty()
        {
            return bad(
                "shock.scenario",
                "has no [[road.obstacles]]".into(),
                "give an obstacle course (configs/shock_half_round.toml is one)",
            );
        }
        let positive = |key: &str, v: Option<f64>| match v {
            Some(x) if !(x > 0.0 && x.is_finite()) => {
                bad(key, format!("is {x}"), "give a value > 0")
            }
            _ => Ok(()),
        };
        positive("constraints.lift_off", constraints.lift_off)?;
        positive("constraints.travel", constraints.travel)?;
        positive("constraints.shock", constraints.shock)?;
        for (key, range) in [
            (
                "constraints.static_deflection",
                constraints.static_deflection,
            ),
            ("constraints.sag", constraints.sag),
        ] {
            if let Some([lo, hi]) = range
                && !(lo >= 0.0 && hi > lo && hi.is_finite())
            {
                return bad(
                    key,
                    format!("is [{lo}, {hi}] m"),
                    "give [low, high] with 0 <= low < high",
                );
            }
        }
        if search.budget < 2 * search.particles || search.particles < 4 {
            return bad(
                "design.budget",
                format!(
                    "is {} designs for swarms of {} particles",
                    search.budget, search.particles
                ),
                "give particles >= 4 and a budget of at least two generations",
            );
        }
        if !(search.duration >= 5.0 && search.duration.is_finite()) {
            return bad(
                "design.duration",
                format!("is {} s", search.duration),
                "give at least 5 s per mission run",
            );
        }
        base.validate()?;
        Ok(Problem {
            base,
            variables: vars,
            mission,
            shock,
            constraints,
            search,
        })
    }

    /// The objectives.
    pub fn objectives(&self) -> &[Objective] {
        &self.search.objectives
    }

    /// The same problem with the road wheel linear: k2 held at 0, k1 (K) still searched.
    pub fn linear(&self) -> Result<Problem> {
        let mut p = self.clone();
        Variable::K2.set(&mut p.base, 0.0)?;
        p.variables.retain(|(v, _)| *v != Variable::K2);
        Ok(p)
    }

    /// The same problem in `mode` (physical or paper; paper mode has no static preload,
    /// so its wheels are bilateral, as the paper's are).
    pub fn in_mode(&self, mode: frw_core::vehicle::Mode) -> Problem {
        let mut p = self.clone();
        if mode != p.base.mode {
            p.base.mode = mode;
            p.base.wheel.contact = None;
        }
        p
    }

    /// The mission's weights, normalised to sum to 1.
    pub fn shares(&self) -> Vec<f64> {
        let total: f64 = self.mission.iter().map(|c| c.weight).sum();
        self.mission.iter().map(|c| c.weight / total).collect()
    }

    /// The base scenario with the design vector `x` ([`Problem::variables`] order) set.
    pub fn scenario(&self, x: &[f64]) -> Result<Scenario> {
        let mut sc = self.base.clone();
        for ((v, _), &value) in self.variables.iter().zip(x) {
            v.set(&mut sc, value)?;
        }
        Ok(sc)
    }

    /// The base design's vector (its values of the variables searched).
    pub fn base_vector(&self) -> Result<Vec<f64>> {
        self.variables
            .iter()
            .map(|(v, _)| v.of(&self.base))
            .collect()
    }

    /// Scenario `sc` set up for mission condition `k`: its class, speed, duration and a
    /// seed shared by every design (common random roads).
    pub fn condition(&self, sc: &Scenario, k: usize) -> Scenario {
        let c = &self.mission[k];
        let mut s = sc.clone();
        s.road.class = c.class;
        s.road.seed = self.search.seed.wrapping_add(k as u64);
        s.road.flat = false;
        s.road.profile = None;
        s.road.obstacles.clear();
        s.run.speed = Speed::Constant(c.speed);
        s.run.duration = self.search.duration;
        s
    }

    /// Scenario `sc`'s vehicle on the shock course (its road, speed, duration, step and
    /// output rate, and its contact patch).
    pub fn shock_course(&self, sc: &Scenario) -> Option<Scenario> {
        self.shock.as_ref().map(|course| {
            let mut s = course.clone();
            s.mode = sc.mode;
            s.vehicle = sc.vehicle.clone();
            s.wheel = sc.wheel.clone();
            s.comfort = sc.comfort.clone();
            s
        })
    }
}
