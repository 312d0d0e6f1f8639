//! The 7-DOF half-vehicle model: parameters (Table 2), operating point and equations of motion.
//!
//! Conventions (`docs/model.md`): z up positive (m), pitch θ nose-up positive (rad), stations
//! 1..5 front to rear with `l_i` positive ahead of the hull centre of mass. The hull point
//! above station i moves by `z_b + l_i·θ`. Suspension deflection
//! `defl_i = z_wi − z_b − l_i·θ` is compression positive; its force on the hull, upward, is
//! `k_si·defl_i + c_si·d(defl_i)/dt`. Wheel compression `δ_i = δ_i0 + z_ri − z_wi`.
//! All states are deviations from static equilibrium:
//!
//! ```text
//! m_b·z̈_b  =  Σ F_si
//! I·θ̈      =  Σ l_i·F_si
//! m_w·z̈_wi = −F_si + (F_wi − W_i)
//! ```

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

use crate::effects::Effects;
use crate::error::{Error, Result, require_non_negative, require_positive};
use crate::wheel::{Contact, Wheel, WheelLaw};

/// Number of road-wheel stations.
pub const STATIONS: usize = 5;
/// Degrees of freedom: hull bounce, hull pitch, five wheel bounces.
pub const DOF: usize = 2 + STATIONS;
/// Length of the first-order state: displacements then velocities.
pub const STATE_LEN: usize = 2 * DOF;
/// The state vector `[z_b, θ, z_w1..z_w5, ż_b, θ̇, ż_w1..ż_w5]` (m, rad, m/s, rad/s).
pub type State = [f64; STATE_LEN];

/// Names of the state components, in state order (used in error messages).
pub const STATE_NAMES: [&str; STATE_LEN] = [
    "body_z",
    "pitch",
    "wheel_z_1",
    "wheel_z_2",
    "wheel_z_3",
    "wheel_z_4",
    "wheel_z_5",
    "body_vz",
    "pitch_rate",
    "wheel_vz_1",
    "wheel_vz_2",
    "wheel_vz_3",
    "wheel_vz_4",
    "wheel_vz_5",
];

/// A per-station value: one number for all five stations, or five numbers front to rear.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(into = "PerStationRepr")]
pub struct PerStation(pub [f64; STATIONS]);

#[derive(Serialize, Deserialize)]
#[serde(untagged)]
enum PerStationRepr {
    Same(f64),
    Each([f64; STATIONS]),
}

impl From<PerStation> for PerStationRepr {
    fn from(p: PerStation) -> Self {
        if p.0.iter().all(|&v| v == p.0[0]) {
            PerStationRepr::Same(p.0[0])
        } else {
            PerStationRepr::Each(p.0)
        }
    }
}

impl<'de> Deserialize<'de> for PerStation {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = PerStation;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number, or an array of 5 numbers (stations front to rear)")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> std::result::Result<PerStation, E> {
                Ok(PerStation([v; STATIONS]))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> std::result::Result<PerStation, E> {
                Ok(PerStation([v as f64; STATIONS]))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> std::result::Result<PerStation, E> {
                Ok(PerStation([v as f64; STATIONS]))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> std::result::Result<PerStation, A::Error> {
                let mut out = [0.0; STATIONS];
                for (i, slot) in out.iter_mut().enumerate() {
                    *slot = seq
                        .next_element::<f64>()?
                        .ok_or_else(|| serde::de::Error::invalid_length(i, &self))?;
                }
                if seq.next_element::<f64>()?.is_some() {
                    return Err(serde::de::Error::invalid_length(STATIONS + 1, &self));
                }
                Ok(PerStation(out))
            }
        }
        d.deserialize_any(V)
    }
}

impl PerStation {
    /// The same value at every station.
    pub const fn same(v: f64) -> Self {
        PerStation([v; STATIONS])
    }
}

/// Vehicle parameters; defaults are Table 2 of the paper (half vehicle).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleParams {
    /// Half-hull mass m_b (kg).
    pub hull_mass: f64,
    /// Hull pitch moment of inertia I (kg·m²); Table 2's "128,56" read as 12 856.
    pub pitch_inertia: f64,
    /// Road-wheel mass m_w (kg), per station.
    pub wheel_mass: PerStation,
    /// Suspension stiffness k_s (N/m), per station.
    pub suspension_stiffness: PerStation,
    /// Suspension damping c_s (N·s/m), per station.
    pub suspension_damping: PerStation,
    /// Wheel radial damping c_w (N·s/m), per station.
    pub wheel_damping: PerStation,
    /// Station positions l_i (m) from the hull centre of mass, positive ahead, front to rear.
    pub stations: [f64; STATIONS],
    /// Gravitational acceleration g (m/s²), used in physical mode.
    pub gravity: f64,
}

impl Default for VehicleParams {
    fn default() -> Self {
        VehicleParams {
            hull_mass: 5109.0,
            pitch_inertia: 12_856.0,
            wheel_mass: PerStation::same(113.5),
            suspension_stiffness: PerStation::same(104_000.0),
            suspension_damping: PerStation::same(22_520.0),
            wheel_damping: PerStation::same(300.0),
            stations: [1.35, 0.69, 0.02, -0.66, -1.32],
            gravity: 9.81,
        }
    }
}

impl VehicleParams {
    /// Rejects non-physical values, naming the scenario key (`vehicle.*`).
    pub fn validate(&self) -> Result<()> {
        require_positive("vehicle.hull_mass", self.hull_mass)?;
        require_positive("vehicle.pitch_inertia", self.pitch_inertia)?;
        require_positive("vehicle.gravity", self.gravity)?;
        for i in 0..STATIONS {
            require_positive(
                &format!("vehicle.wheel_mass[{}]", i + 1),
                self.wheel_mass.0[i],
            )?;
            require_positive(
                &format!("vehicle.suspension_stiffness[{}]", i + 1),
                self.suspension_stiffness.0[i],
            )?;
            require_non_negative(
                &format!("vehicle.suspension_damping[{}]", i + 1),
                self.suspension_damping.0[i],
            )?;
            require_non_negative(
                &format!("vehicle.wheel_damping[{}]", i + 1),
                self.wheel_damping.0[i],
            )?;
            if !self.stations[i].is_finite() {
                return Err(Error::param(
                    "vehicle.stations",
                    self.stations[i],
                    "must be finite",
                    "give positions in m",
                ));
            }
        }
        if self.stations.windows(2).any(|w| w[0] <= w[1]) {
            return Err(Error::param(
                "vehicle.stations",
                format!("{:?}", self.stations),
                "stations must be strictly decreasing (front to rear, positive ahead of the centre of mass)",
                "list them front first, e.g. [1.35, 0.69, 0.02, -0.66, -1.32]",
            ));
        }
        Ok(())
    }

    /// Total weight carried by the road (N): hull plus wheels.
    pub fn total_weight(&self) -> f64 {
        (self.hull_mass + self.wheel_mass.0.iter().sum::<f64>()) * self.gravity
    }
}

/// The operating mode (`docs/model.md`, "Two operating modes").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// No gravity, δ_0 = 0, W = 0, bilateral contact: the paper's set-up.
    Paper,
    /// Gravity on; static equilibrium solved; unilateral contact by default.
    #[default]
    Physical,
}

impl Mode {
    /// The contact model a mode uses unless the scenario says otherwise.
    pub(crate) fn default_contact(self) -> Contact {
        match self {
            Mode::Paper => Contact::Bilateral,
            Mode::Physical => Contact::Unilateral,
        }
    }
}

/// The static operating point about which the run's deviations are measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OperatingPoint {
    /// Static hull heave (m) from the unloaded reference (springs free, wheels just touching).
    pub body_z0: f64,
    /// Static pitch (rad).
    pub pitch0: f64,
    /// Static wheel heights (m) from the unloaded reference.
    pub wheel_z0: [f64; STATIONS],
    /// Static contact loads W_i (N).
    pub static_load: [f64; STATIONS],
    /// Static wheel compressions δ_i0 (m).
    pub delta0: [f64; STATIONS],
    /// Newton iterations used (0 in paper mode).
    pub iterations: usize,
}

impl OperatingPoint {
    /// The paper's operating point: everything zero.
    pub fn zero() -> Self {
        OperatingPoint {
            body_z0: 0.0,
            pitch0: 0.0,
            wheel_z0: [0.0; STATIONS],
            static_load: [0.0; STATIONS],
            delta0: [0.0; STATIONS],
            iterations: 0,
        }
    }

    /// Solves the static equilibrium of the nonlinear model on a flat road by Newton's method.
    ///
    /// Unknowns: `z_b, θ, z_w1..5` measured from the unloaded reference, where every spring
    /// is at free length and each wheel just touches the road (δ_i = −z_wi).
    pub fn solve(p: &VehicleParams, laws: &[WheelLaw; STATIONS]) -> Result<Self> {
        let g = p.gravity;
        let k = p.suspension_stiffness.0;
        let l = p.stations;
        let mw = p.wheel_mass.0;
        let mut u = SVector::<f64, DOF>::zeros();
        let scale = p.total_weight();
        for it in 1..=100 {
            let mut r = SVector::<f64, DOF>::zeros();
            let mut jac = SMatrix::<f64, DOF, DOF>::zeros();
            r[0] = -p.hull_mass * g;
            for i in 0..STATIONS {
                let s = u[2 + i] - u[0] - l[i] * u[1];
                let fs = k[i] * s;
                let delta = -u[2 + i];
                r[0] += fs;
                r[1] += l[i] * fs;
                r[2 + i] = laws[i].force(delta) - fs - mw[i] * g;
                // d s / d(z_b, θ, z_wi) = (−1, −l_i, 1)
                jac[(0, 0)] -= k[i];
                jac[(0, 1)] -= k[i] * l[i];
                jac[(0, 2 + i)] += k[i];
                jac[(1, 0)] -= l[i] * k[i];
                jac[(1, 1)] -= l[i] * l[i] * k[i];
                jac[(1, 2 + i)] += l[i] * k[i];
                jac[(2 + i, 0)] += k[i];
                jac[(2 + i, 1)] += k[i] * l[i];
                jac[(2 + i, 2 + i)] = -laws[i].tangent(delta) - k[i];
            }
            let step = jac.lu().solve(&(-r)).ok_or_else(|| {
                Error::StaticEquilibrium("singular Jacobian: check the stiffness values".into())
            })?;
            u += step;
            if r.amax() < 1e-10 * scale && step.amax() < 1e-14 {
                return Self::from_solution(laws, &u, it);
            }
            if !u.iter().all(|v| v.is_finite()) {
                break;
            }
        }
        Err(Error::StaticEquilibrium(
            "Newton's method did not converge in 100 iterations; check the wheel law and masses"
                .into(),
        ))
    }

    fn from_solution(
        laws: &[WheelLaw; STATIONS],
        u: &SVector<f64, DOF>,
        iterations: usize,
    ) -> Result<Self> {
        let mut op = OperatingPoint {
            body_z0: u[0],
            pitch0: u[1],
            iterations,
            ..Self::zero()
        };
        for i in 0..STATIONS {
            op.wheel_z0[i] = u[2 + i];
            op.delta0[i] = -u[2 + i];
            op.static_load[i] = laws[i].force(op.delta0[i]);
            if op.delta0[i] <= 0.0 {
                return Err(Error::StaticEquilibrium(format!(
                    "wheel {} carries no load at rest (δ0 = {:.3e} m): the vehicle tips; move the \
                     stations or the centre of mass",
                    i + 1,
                    op.delta0[i]
                )));
            }
        }
        Ok(op)
    }
}

/// Forces and geometry at one instant, for the output channels.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StationForces {
    /// Suspension deflection (m), compression positive.
    pub defl: [f64; STATIONS],
    /// Total contact force on each wheel (N), W_i plus the dynamic part.
    pub load: [f64; STATIONS],
    /// Whether each wheel touches the track.
    pub contact: [bool; STATIONS],
    /// Suspension force on the hull (N, upward), every mechanism included.
    pub suspension: [f64; STATIONS],
}

/// The compiled model: what the integrator calls.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// Parameters.
    pub params: VehicleParams,
    /// One wheel per station.
    pub wheels: [Wheel; STATIONS],
    /// The operating mode.
    pub mode: Mode,
    /// Static equilibrium (all zero in paper mode).
    pub op: OperatingPoint,
    /// Mechanisms beyond the paper's model (none by default). The static equilibrium
    /// does not depend on them: stops, friction, damping and the track coupling carry no
    /// force at rest on a flat road.
    pub effects: Effects,
}

impl Model {
    /// Builds the model, solving the static equilibrium in physical mode.
    pub fn new(params: VehicleParams, law: WheelLaw, contact: Contact, mode: Mode) -> Result<Self> {
        params.validate()?;
        law.validate("wheel")?;
        let laws = [law; STATIONS];
        let op = match mode {
            Mode::Paper => OperatingPoint::zero(),
            Mode::Physical => OperatingPoint::solve(&params, &laws)?,
        };
        let wheels = std::array::from_fn(|i| Wheel {
            law,
            damping: params.wheel_damping.0[i],
            loss_time: 0.0,
            contact,
        });
        Ok(Model {
            params,
            wheels,
            mode,
            op,
            effects: Effects::default(),
        })
    }

    /// The same model with `effects` switched on (validated).
    pub(crate) fn with_effects(mut self, effects: Effects) -> Result<Self> {
        effects.validate()?;
        let beta = effects.rubber.map_or(0.0, |r| r.loss_time);
        for w in &mut self.wheels {
            w.loss_time = beta;
        }
        self.effects = effects;
        Ok(self)
    }

    /// Tangent wheel stiffness at the operating point (N/m), per station.
    pub(crate) fn tangent_wheel_stiffness(&self) -> [f64; STATIONS] {
        std::array::from_fn(|i| self.wheels[i].law.tangent(self.op.delta0[i]))
    }

    /// Time derivative of the state, given the road elevation `zr` (m) and its rate `vr`
    /// (m/s) under each station. Returns the station forces for output.
    #[inline]
    pub fn derivatives(
        &self,
        y: &State,
        zr: &[f64; STATIONS],
        vr: &[f64; STATIONS],
        dy: &mut State,
    ) -> StationForces {
        self.eval(y, zr, vr, None, dy)
    }

    /// As [`Model::derivatives`], with the hull surface above station i displaced by
    /// `hull[0][i]` (m) moving at `hull[1][i]` (m/s) beyond its rigid-body motion: a
    /// flexible hull's deformation, which the rigid model does not have.
    pub fn derivatives_deformed(
        &self,
        y: &State,
        zr: &[f64; STATIONS],
        vr: &[f64; STATIONS],
        hull: &[[f64; STATIONS]; 2],
        dy: &mut State,
    ) -> StationForces {
        self.eval(y, zr, vr, Some(hull), dy)
    }

    #[inline(always)]
    fn eval(
        &self,
        y: &State,
        zr: &[f64; STATIONS],
        vr: &[f64; STATIONS],
        hull: Option<&[[f64; STATIONS]; 2]>,
        dy: &mut State,
    ) -> StationForces {
        // The paper's model, without effects or a deformed hull, is compiled apart
        // without their branches (6 % of a run).
        if self.effects.in_equations() || hull.is_some() {
            self.equations::<true>(y, zr, vr, hull, dy)
        } else {
            self.equations::<false>(y, zr, vr, None, dy)
        }
    }

    /// The equations of motion; with `EFFECTS` false, `self.effects` and `hull` are
    /// known to add nothing.
    #[inline(always)]
    pub(crate) fn equations<const EFFECTS: bool>(
        &self,
        y: &State,
        zr: &[f64; STATIONS],
        vr: &[f64; STATIONS],
        hull: Option<&[[f64; STATIONS]; 2]>,
        dy: &mut State,
    ) -> StationForces {
        let p = &self.params;
        let (zb, th, vb, om) = (y[0], y[1], y[DOF], y[DOF + 1]);
        let extra = EFFECTS;
        let track = if extra {
            self.effects.track_forces(&crate::each(|i| y[2 + i]))
        } else {
            [0.0; STATIONS]
        };
        // Station by station in passes over arrays, so that the compiler can keep the
        // stations in vector lanes (the same operations as one station at a time).
        let l = p.stations;
        let zw: [f64; STATIONS] = crate::each(|i| y[2 + i]);
        let vw: [f64; STATIONS] = crate::each(|i| y[DOF + 2 + i]);
        let mut defl: [f64; STATIONS] = crate::each(|i| zw[i] - zb - l[i] * th);
        let mut rate: [f64; STATIONS] = crate::each(|i| vw[i] - vb - l[i] * om);
        if let Some(h) = hull {
            for i in 0..STATIONS {
                defl[i] -= h[0][i];
                rate[i] -= h[1][i];
            }
        }
        let suspension: [f64; STATIONS] = crate::each(|i| {
            let c_s = p.suspension_damping.0[i];
            let fs = p.suspension_stiffness.0[i] * defl[i] + c_s * rate[i];
            if extra {
                fs + self.effects.suspension_force(defl[i], rate[i], c_s)
            } else {
                fs
            }
        });
        let contact: [(f64, bool); STATIONS] = crate::each(|i| {
            let delta = self.op.delta0[i] + zr[i] - zw[i];
            self.wheels[i].contact_force_with::<EFFECTS>(delta, vr[i] - vw[i])
        });
        let mut fb = 0.0;
        let mut mb = 0.0;
        for i in 0..STATIONS {
            let fs = suspension[i];
            fb += fs;
            mb += l[i] * fs;
            dy[2 + i] = vw[i];
            dy[DOF + 2 + i] =
                (contact[i].0 - self.op.static_load[i] - fs + track[i]) / p.wheel_mass.0[i];
        }
        let out = StationForces {
            defl,
            load: contact.map(|c| c.0),
            contact: contact.map(|c| c.1),
            suspension,
        };
        dy[0] = vb;
        dy[1] = om;
        dy[DOF] = fb / p.hull_mass;
        dy[DOF + 1] = mb / p.pitch_inertia;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn physical_operating_point_matches_the_spec() {
        let m = Model::new(
            VehicleParams::default(),
            WheelLaw::default(),
            Contact::Unilateral,
            Mode::Physical,
        )
        .unwrap();
        let total: f64 = m.op.static_load.iter().sum();
        let w = m.params.total_weight();
        assert!((total - w).abs() < 1e-6 * w, "{total} vs {w}");
        for i in 0..STATIONS {
            assert!(
                (m.op.static_load[i] - 11_137.0).abs() < 0.05 * 11_137.0,
                "{:?}",
                m.op.static_load
            );
            assert!((m.op.delta0[i] - 0.0152).abs() < 0.002, "{:?}", m.op.delta0);
        }
        let kt = m.tangent_wheel_stiffness();
        assert!((kt[2] - 1.26e6).abs() < 0.03e6, "{kt:?}");
    }

    #[test]
    fn static_equilibrium_balances_moments_for_any_mass_distribution() {
        let p = VehicleParams {
            stations: [2.0, 1.2, 0.1, -0.3, -0.6],
            hull_mass: 7000.0,
            ..Default::default()
        };
        let m = Model::new(
            p,
            WheelLaw::Linear { k: 1.22e6 },
            Contact::Unilateral,
            Mode::Physical,
        )
        .unwrap();
        let w = m.params.total_weight();
        let total: f64 = m.op.static_load.iter().sum();
        assert!((total - w).abs() < 1e-9 * w);
        // Moment of the wheel loads about the CoM equals that of the wheel weights.
        let moment: f64 = (0..5)
            .map(|i| m.params.stations[i] * (m.op.static_load[i] - m.params.wheel_mass.0[i] * 9.81))
            .sum();
        assert!(moment.abs() < 1e-6 * w, "{moment}");
        // The zero state is an equilibrium: derivatives vanish on a flat road.
        let mut dy = [0.0; STATE_LEN];
        m.derivatives(&[0.0; STATE_LEN], &[0.0; 5], &[0.0; 5], &mut dy);
        assert!(dy.iter().all(|v| v.abs() < 1e-9), "{dy:?}");
    }

    #[test]
    fn per_station_reads_number_or_array() {
        let a: PerStation = serde_json::from_str("3.5").unwrap();
        assert_eq!(a.0, [3.5; 5]);
        let b: PerStation = serde_json::from_str("[1,2,3,4,5]").unwrap();
        assert_eq!(b.0, [1.0, 2.0, 3.0, 4.0, 5.0]);
        assert!(serde_json::from_str::<PerStation>("[1,2,3]").is_err());
        assert!(serde_json::from_str::<PerStation>("[1,2,3,4,5,6]").is_err());
    }

    #[test]
    fn invalid_parameters_are_named() {
        let p = VehicleParams {
            hull_mass: -1.0,
            ..Default::default()
        };
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("vehicle.hull_mass"), "{e}");
        let p = VehicleParams {
            stations: [1.0, 2.0, 0.0, -1.0, -2.0],
            ..Default::default()
        };
        assert!(
            p.validate()
                .unwrap_err()
                .to_string()
                .contains("vehicle.stations")
        );
    }
}
