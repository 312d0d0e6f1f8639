//! The library of candidate model extensions: what each changes in the nominal scenario,
//! and its parameters with their bounds.
//!
//! Every candidate is fitted together with the **recalibration** of the base parameters
//! (m_b, I, k_s, c_s, the wheel law's coefficients, c_w, each by a factor within
//! [0.8, 1.25]), which on its own is the null structural hypothesis: a gap that
//! recalibration closes is not evidence of a missing mechanism.

use serde::Serialize;

use crate::error::{Error, Result};
use frw_core::effects::{BumpStop, Damper, Friction, Patch, Rubber, Track};
use frw_core::scenario::{LawKind, Scenario};
use frw_core::vehicle::{Mode, PerStation};
use frw_core::wheel::{Contact, PAPER_K, PAPER_K1, PAPER_K2};

/// Bounds of the recalibration factors.
pub const RECAL_RANGE: (f64, f64) = (0.8, 1.25);

/// A structural candidate.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case", try_from = "String")]
pub enum Effect {
    /// Gravity preload: the physical operating point instead of the paper's.
    Preload,
    /// Unilateral wheel–track contact (lift-off).
    ContactLoss,
    /// Suspension bump and rebound stops.
    BumpStop,
    /// Damper rebound/compression asymmetry.
    DamperAsymmetry,
    /// Suspension Coulomb friction.
    Friction,
    /// Track-belt coupling of adjacent wheels.
    TrackCoupling,
    /// Contact-patch filtering of the road.
    ContactPatch,
    /// Stiffness-proportional rubber damping of the wheels.
    RubberDamping,
}

impl TryFrom<String> for Effect {
    type Error = Error;
    fn try_from(s: String) -> Result<Effect> {
        Effect::named(&s)
    }
}

impl Effect {
    /// Every candidate, in the order they are reported.
    pub const ALL: [Effect; 8] = [
        Effect::Preload,
        Effect::ContactLoss,
        Effect::BumpStop,
        Effect::DamperAsymmetry,
        Effect::Friction,
        Effect::TrackCoupling,
        Effect::ContactPatch,
        Effect::RubberDamping,
    ];

    /// Its name in reports, on the command line and in `frw twin` answer files.
    pub fn name(self) -> &'static str {
        match self {
            Effect::Preload => "preload",
            Effect::ContactLoss => "contact_loss",
            Effect::BumpStop => "bump_stop",
            Effect::DamperAsymmetry => "damper_asymmetry",
            Effect::Friction => "friction",
            Effect::TrackCoupling => "track_coupling",
            Effect::ContactPatch => "contact_patch",
            Effect::RubberDamping => "rubber_damping",
        }
    }

    /// The candidate named `s`.
    pub fn parse(s: &str) -> Option<Effect> {
        Effect::ALL.into_iter().find(|e| e.name() == s)
    }

    /// The candidate named `s`, or an error with the nearest name and the list: what
    /// `--only` and the options' `only` are read by.
    pub fn named(s: &str) -> Result<Effect> {
        Effect::parse(s).ok_or_else(|| {
            let all: Vec<&str> = Effect::ALL.iter().map(|e| e.name()).collect();
            let near = frw_core::channels::nearest(s, all.iter().copied()).unwrap_or("bump_stop");
            Error::param(
                "only",
                s,
                "is not a candidate effect",
                &format!(
                    "did you mean `{near}`? The candidates are {}",
                    all.join(", ")
                ),
            )
        })
    }

    /// Whether the candidate adds something to `sc` together with `others` (already
    /// chosen): preload needs a paper-mode model, contact loss bilateral contact on a
    /// preloaded one, and no mechanism is added twice.
    pub fn applies(self, sc: &Scenario, others: &[Effect]) -> bool {
        if others.contains(&self) {
            return false;
        }
        let e = &sc.effects;
        match self {
            Effect::Preload => sc.mode == Mode::Paper,
            Effect::ContactLoss => {
                sc.contact() == Contact::Bilateral
                    && (sc.mode == Mode::Physical || others.contains(&Effect::Preload))
            }
            Effect::BumpStop => e.bump_stop.is_none(),
            Effect::DamperAsymmetry => e.damper.is_none(),
            Effect::Friction => e.friction.is_none(),
            Effect::TrackCoupling => e.track.is_none(),
            Effect::ContactPatch => e.patch.is_none(),
            Effect::RubberDamping => e.rubber.is_none(),
        }
    }

    /// The candidate's own parameters; `defl_rms` (m) is the nominal model's RMS
    /// suspension deflection on the fit run, which scales the stops' travel.
    pub fn params(self, defl_rms: f64) -> Vec<Param> {
        let p = |key, unit, lo, hi, starts: Vec<f64>, log| Param {
            key,
            unit,
            lo,
            hi,
            starts,
            log,
        };
        let s = defl_rms.max(1e-3);
        match self {
            Effect::Preload | Effect::ContactLoss => vec![],
            Effect::BumpStop => vec![
                p(
                    "effects.bump_stop.compression",
                    "m",
                    0.2 * s,
                    6.0 * s,
                    vec![1.0 * s, 2.0 * s],
                    false,
                ),
                p(
                    "effects.bump_stop.rebound",
                    "m",
                    0.2 * s,
                    6.0 * s,
                    vec![1.5 * s, 3.0 * s],
                    false,
                ),
                p(
                    "effects.bump_stop.stiffness",
                    "N/m",
                    2e4,
                    5e6,
                    vec![5e5],
                    true,
                ),
            ],
            Effect::DamperAsymmetry => vec![p(
                "effects.damper.rebound_ratio",
                "",
                0.3,
                5.0,
                vec![0.6, 1.7],
                true,
            )],
            Effect::Friction => vec![p(
                "effects.friction.force",
                "N",
                0.0,
                3000.0,
                vec![150.0, 700.0],
                false,
            )],
            Effect::TrackCoupling => vec![p(
                "effects.track.stiffness",
                "N/m",
                0.0,
                1e6,
                vec![3e4, 2e5],
                false,
            )],
            Effect::ContactPatch => vec![p(
                "effects.patch.length",
                "m",
                0.0,
                0.8,
                vec![0.08, 0.3],
                false,
            )],
            Effect::RubberDamping => vec![p(
                "effects.rubber.loss_time",
                "s",
                0.0,
                5e-3,
                vec![1e-4, 1e-3],
                false,
            )],
        }
    }

    /// Switches the candidate on in `sc` with its parameter values `v`.
    pub fn apply(self, sc: &mut Scenario, v: &[f64]) {
        let e = &mut sc.effects;
        match self {
            Effect::Preload => {
                sc.mode = Mode::Physical;
                sc.wheel.contact = Some(Contact::Bilateral);
            }
            Effect::ContactLoss => sc.wheel.contact = Some(Contact::Unilateral),
            Effect::BumpStop => {
                e.bump_stop = Some(BumpStop {
                    compression: v[0],
                    rebound: v[1],
                    stiffness: v[2],
                })
            }
            Effect::DamperAsymmetry => {
                e.damper = Some(Damper {
                    rebound_ratio: v[0],
                })
            }
            Effect::Friction => {
                e.friction = Some(Friction {
                    force: v[0],
                    velocity_scale: 0.02,
                })
            }
            Effect::TrackCoupling => e.track = Some(Track { stiffness: v[0] }),
            Effect::ContactPatch => e.patch = Some(Patch { length: v[0] }),
            Effect::RubberDamping => e.rubber = Some(Rubber { loss_time: v[0] }),
        }
    }
}

/// A fit coordinate this close to 0 or 1 counts as at its bound.
const AT_BOUND: f64 = 0.005;

/// Whether fit coordinate `u` (in [0, 1]) is at a bound ([`AT_BOUND`]).
pub(crate) fn at_bound(u: f64) -> bool {
    !(AT_BOUND..=1.0 - AT_BOUND).contains(&u)
}

/// One fitted parameter.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Param {
    /// Scenario key it sets (recalibration: the factor on that key's nominal value).
    pub key: &'static str,
    /// Unit of the value.
    pub unit: &'static str,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Starting values tried (the best is refined).
    pub starts: Vec<f64>,
    /// Whether it is fitted on a log scale.
    pub log: bool,
}

impl Param {
    /// Whether value `v` sits at one of the bounds ([`at_bound`]): there the bound, not
    /// the data, holds it.
    pub(crate) fn at_bound(&self, v: f64) -> bool {
        at_bound(self.to_unit(v))
    }

    /// Value → fit coordinate in [0, 1].
    pub(crate) fn to_unit(&self, v: f64) -> f64 {
        let u = if self.log {
            (v.ln() - self.lo.ln()) / (self.hi.ln() - self.lo.ln())
        } else {
            (v - self.lo) / (self.hi - self.lo)
        };
        u.clamp(0.0, 1.0)
    }

    /// Fit coordinate → value.
    pub fn from_unit(&self, u: f64) -> f64 {
        if u <= 0.0 {
            return self.lo;
        }
        if u >= 1.0 {
            return self.hi;
        }
        if self.log {
            (self.lo.ln() + u * (self.hi.ln() - self.lo.ln())).exp()
        } else {
            self.lo + u * (self.hi - self.lo)
        }
    }
}

/// The recalibration factors of `sc`'s base parameters.
pub(crate) fn recal_params(sc: &Scenario) -> Vec<Param> {
    let f = |key| Param {
        key,
        unit: "factor",
        lo: RECAL_RANGE.0,
        hi: RECAL_RANGE.1,
        starts: vec![1.0],
        log: true,
    };
    let mut v = vec![
        f("vehicle.hull_mass"),
        f("vehicle.pitch_inertia"),
        f("vehicle.suspension_stiffness"),
        f("vehicle.suspension_damping"),
    ];
    match sc.wheel.law {
        LawKind::Linear => v.push(f("wheel.k")),
        LawKind::Quadratic => {
            v.push(f("wheel.k1"));
            v.push(f("wheel.k2"));
        }
    }
    v.push(f("vehicle.wheel_damping"));
    v
}

/// Applies recalibration factors `v` (in [`recal_params`] order) to `sc`.
pub(crate) fn apply_recal(sc: &mut Scenario, v: &[f64]) {
    let scale = |p: &mut PerStation, f: f64| p.0.iter_mut().for_each(|x| *x *= f);
    let veh = &mut sc.vehicle;
    veh.hull_mass *= v[0];
    veh.pitch_inertia *= v[1];
    scale(&mut veh.suspension_stiffness, v[2]);
    scale(&mut veh.suspension_damping, v[3]);
    let w = &mut sc.wheel;
    let rest = match w.law {
        LawKind::Linear => {
            w.k = Some(w.k.unwrap_or(PAPER_K) * v[4]);
            &v[5..]
        }
        LawKind::Quadratic => {
            w.k1 = Some(w.k1.unwrap_or(PAPER_K1) * v[4]);
            w.k2 = Some(w.k2.unwrap_or(PAPER_K2) * v[5]);
            &v[6..]
        }
    };
    scale(&mut sc.vehicle.wheel_damping, rest[0]);
}

/// A model structure: recalibration plus zero or more effects, with a parameter layout.
#[derive(Debug, Clone, PartialEq)]
pub struct Structure {
    /// Effects switched on, in the order chosen.
    pub effects: Vec<Effect>,
    /// Every parameter: recalibration first, then each effect's.
    pub params: Vec<Param>,
    /// Number of recalibration parameters.
    pub n_recal: usize,
}

impl Structure {
    /// The physical values of the parameters at unit (fit) coordinates `u`.
    pub fn values_at(&self, u: &[f64]) -> Vec<f64> {
        self.params
            .iter()
            .zip(u)
            .map(|(p, &u)| p.from_unit(u))
            .collect()
    }

    /// Recalibration of `sc` plus `effects`.
    pub fn new(sc: &Scenario, effects: &[Effect], defl_rms: f64) -> Self {
        let mut params = recal_params(sc);
        let n_recal = params.len();
        for e in effects {
            params.extend(e.params(defl_rms));
        }
        Structure {
            effects: effects.to_vec(),
            params,
            n_recal,
        }
    }

    /// Its name: `recalibration`, or the effects joined by `+`.
    pub fn name(&self) -> String {
        if self.effects.is_empty() {
            "recalibration".into()
        } else {
            self.effects
                .iter()
                .map(|e| e.name())
                .collect::<Vec<_>>()
                .join("+")
        }
    }

    /// The scenario `sc` with this structure at parameter values `v`.
    pub fn scenario(&self, sc: &Scenario, v: &[f64]) -> Scenario {
        let mut out = sc.clone();
        apply_recal(&mut out, &v[..self.n_recal]);
        let mut at = self.n_recal;
        for e in &self.effects {
            let n = e.params(1.0).len();
            e.apply(&mut out, &v[at..at + n]);
            at += n;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_coordinates_round_trip_within_bounds() {
        for p in Effect::BumpStop
            .params(0.01)
            .iter()
            .chain(&recal_params(&Scenario::default()))
        {
            for &v in &p.starts {
                assert!((p.from_unit(p.to_unit(v)) - v).abs() < 1e-9 * v.abs().max(1.0));
            }
            assert_eq!(p.from_unit(2.0), p.hi);
        }
    }

    #[test]
    fn structures_apply_their_parameters() {
        let sc = Scenario::default();
        let s = Structure::new(&sc, &[Effect::Friction], 0.01);
        let mut v: Vec<f64> = s.params.iter().map(|p| p.starts[0]).collect();
        v[0] = 1.1;
        let out = s.scenario(&sc, &v);
        assert!((out.vehicle.hull_mass - 5109.0 * 1.1).abs() < 1e-9);
        assert_eq!(out.effects.friction.unwrap().force, 150.0);
        assert_eq!(s.name(), "friction");
        let paper = Scenario {
            mode: Mode::Paper,
            ..Default::default()
        };
        assert!(Effect::Preload.applies(&paper, &[]));
        assert!(!Effect::ContactLoss.applies(&paper, &[]));
        assert!(Effect::ContactLoss.applies(&paper, &[Effect::Preload]));
        assert!(!Effect::Preload.applies(&sc, &[]));
    }
}
