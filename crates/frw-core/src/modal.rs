//! Modal analysis and linear frequency response of the half-vehicle model.
//!
//! The model is linearised about its operating point: each wheel's tangent stiffness
//! F'(δ_i0), contact held (bilateral). Mass, stiffness and damping matrices act on
//! `q = [z_b, θ, z_w1..z_w5]` (m, rad).

use std::f64::consts::PI;

use nalgebra::{Complex, SMatrix, SVector};
use num_complex::Complex64;
use serde::Serialize;

use crate::channels::{N_CHANNELS, index};
use crate::error::{Error, Result};
use crate::vehicle::{DOF, Model, STATE_LEN, STATIONS};

type Mat = SMatrix<f64, DOF, DOF>;

/// The linearised model: M q̈ + C q̇ + K q = road forcing.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModel {
    /// Mass matrix (kg, kg·m²).
    pub m: Mat,
    /// Stiffness matrix (N/m …).
    pub k: Mat,
    /// Damping matrix (N·s/m …).
    pub c: Mat,
    /// Tangent wheel stiffness per station (N/m).
    pub wheel_stiffness: [f64; STATIONS],
    /// Wheel damping per station (N·s/m).
    pub wheel_damping: [f64; STATIONS],
    /// Station positions (m).
    pub stations: [f64; STATIONS],
}

impl LinearModel {
    /// Linearises `model` about its operating point, with the slope at rest of any
    /// mechanism in [`crate::effects`] that acts there (track coupling, rubber damping,
    /// friction).
    pub fn new(model: &Model) -> Self {
        Self::with_wheel_stiffness(model, model.tangent_wheel_stiffness())
    }

    /// `model` linearised with every wheel's stiffness `k` (N/m) when given, else at its
    /// operating point ([`LinearModel::new`]): the one check of `frw modes
    /// --wheel-stiffness` and `frw.modes(wheel_stiffness=…)`, `k` finite and > 0.
    pub fn at(model: &Model, k: Option<f64>) -> Result<Self> {
        match k {
            Some(k) if !(k.is_finite() && k > 0.0) => Err(Error::param(
                "wheel_stiffness",
                k,
                "must be finite and > 0",
                "give one wheel stiffness in N/m for every station (Table 3 uses 6.24e5)",
            )),
            Some(k) => Ok(Self::with_wheel_stiffness(model, [k; STATIONS])),
            None => Ok(Self::new(model)),
        }
    }

    /// Linearises `model` with the given wheel stiffness (N/m) per station (Table 3 uses
    /// K = 6.24e5 N/m, see `docs/model.md`).
    pub(crate) fn with_wheel_stiffness(model: &Model, kt: [f64; STATIONS]) -> Self {
        let p = &model.params;
        let mut m = Mat::zeros();
        let mut k = Mat::zeros();
        let mut c = Mat::zeros();
        m[(0, 0)] = p.hull_mass;
        m[(1, 1)] = p.pitch_inertia;
        for i in 0..STATIONS {
            m[(2 + i, 2 + i)] = p.wheel_mass.0[i];
            // defl_i = g·q with g = (−1, −l_i, +1 at wheel i)
            let mut g = SVector::<f64, DOF>::zeros();
            g[0] = -1.0;
            g[1] = -p.stations[i];
            g[2 + i] = 1.0;
            k += p.suspension_stiffness.0[i] * g * g.transpose();
            c += p.suspension_damping.0[i] * g * g.transpose();
            k[(2 + i, 2 + i)] += kt[i];
            c[(2 + i, 2 + i)] += p.wheel_damping.0[i] + model.wheels[i].loss_time * kt[i];
            // Friction's slope at rest; stops and damper asymmetry do not act at rest.
            if let Some(f) = model.effects.friction {
                c += f.force / f.velocity_scale * g * g.transpose();
            }
            if let Some(t) = model.effects.track
                && i + 1 < STATIONS
            {
                let mut d = SVector::<f64, DOF>::zeros();
                d[2 + i] = 1.0;
                d[3 + i] = -1.0;
                k += t.stiffness * d * d.transpose();
            }
        }
        LinearModel {
            m,
            k,
            c,
            wheel_stiffness: kt,
            wheel_damping: p.wheel_damping.0,
            stations: p.stations,
        }
    }

    /// The first-order state matrix A = [[0, I], [−M⁻¹K, −M⁻¹C]].
    pub(crate) fn state_matrix(&self) -> SMatrix<f64, STATE_LEN, STATE_LEN> {
        let minv = Mat::from_diagonal(&self.m.diagonal().map(|v| 1.0 / v));
        let mut a = SMatrix::<f64, STATE_LEN, STATE_LEN>::zeros();
        a.fixed_view_mut::<DOF, DOF>(0, DOF).fill_with_identity();
        a.fixed_view_mut::<DOF, DOF>(DOF, 0)
            .copy_from(&(-minv * self.k));
        a.fixed_view_mut::<DOF, DOF>(DOF, DOF)
            .copy_from(&(-minv * self.c));
        a
    }

    /// All 14 eigenvalues of the state matrix (1/s), by a real Schur decomposition with a
    /// bounded number of QR sweeps (an unbounded one can cycle on an undamped model, whose
    /// eigenvalues all lie on the imaginary axis); the undamped case falls back to ±iω
    /// from the symmetric problem.
    pub fn eigenvalues(&self) -> Vec<Complex64> {
        if let Some(schur) = self.state_matrix().try_schur(1e-13, 100_000) {
            return schur
                .complex_eigenvalues()
                .iter()
                .map(|c| Complex64::new(c.re, c.im))
                .collect();
        }
        let s = self.m.diagonal().map(|v| 1.0 / v.sqrt());
        let sm = Mat::from_diagonal(&s);
        let c = sm * self.c * sm;
        let eig = (sm * self.k * sm).symmetric_eigen();
        // Modal damping (exact when C is proportional, first order otherwise).
        eig.eigenvalues
            .iter()
            .enumerate()
            .flat_map(|(j, &l)| {
                let w = l.max(0.0).sqrt();
                let v = eig.eigenvectors.column(j);
                let zeta2w = (v.transpose() * c * v)[(0, 0)];
                let re = -0.5 * zeta2w;
                let im = (w * w - re * re).max(0.0).sqrt();
                [Complex64::new(re, im), Complex64::new(re, -im)]
            })
            .collect()
    }
}

/// Kinetic-energy share of each DOF in a mode shape.
fn energy_shares(m: &Mat, shape: &[f64; DOF]) -> [f64; DOF] {
    let e: [f64; DOF] = std::array::from_fn(|j| m[(j, j)] * shape[j] * shape[j]);
    let total: f64 = e.iter().sum();
    e.map(|v| v / total)
}

/// What a mode moves most: hull bounce, hull pitch, or the wheels (with the station that
/// moves most).
fn classify(shares: &[f64; DOF]) -> (Group, usize) {
    let wheels: f64 = shares[2..].iter().sum();
    let dominant = (0..STATIONS)
        .max_by(|&a, &b| shares[2 + a].total_cmp(&shares[2 + b]))
        .unwrap_or(0)
        + 1;
    if wheels > shares[0] && wheels > shares[1] {
        (Group::Wheel, dominant)
    } else if shares[0] >= shares[1] {
        (Group::Bounce, 0)
    } else {
        (Group::Pitch, 0)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Group {
    Bounce,
    Pitch,
    Wheel,
}

fn ordinal(k: usize) -> String {
    let suffix = match k {
        1 => "st",
        2 => "nd",
        3 => "rd",
        _ => "th",
    };
    format!("{k}{suffix}")
}

/// Labels in Table 3's style: "hull bounce", "hull pitch", "wheel 1st bounce" … in order
/// of frequency among the wheel-dominated modes.
fn labels(groups: &[Group]) -> Vec<String> {
    let mut wheel = 0;
    groups
        .iter()
        .map(|g| match g {
            Group::Bounce => "hull bounce".to_string(),
            Group::Pitch => "hull pitch".to_string(),
            Group::Wheel => {
                wheel += 1;
                format!("wheel {} bounce", ordinal(wheel))
            }
        })
        .collect()
}

/// An undamped normal mode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NormalMode {
    /// Natural frequency (Hz).
    pub freq_hz: f64,
    /// "hull bounce", "hull pitch", "wheel 1st bounce", …
    pub label: String,
    /// Station (1..5) that moves most, for wheel modes; 0 otherwise.
    pub dominant_station: usize,
    /// Kinetic-energy share of each DOF `[z_b, θ, z_w1..5]`.
    pub energy: [f64; DOF],
    /// Mass-normalised shape `[z_b, θ, z_w1..5]`.
    pub shape: [f64; DOF],
}

/// The modes of a linearised model, as `frw modes --json` and `frw.modal.modes` report
/// them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModesReport {
    /// The wheel stiffness used at each station (N/m).
    pub wheel_stiffness: [f64; STATIONS],
    /// Undamped modes, by frequency.
    pub undamped: Vec<NormalMode>,
    /// Damped modes, by frequency.
    pub damped: Vec<DampedMode>,
}

impl ModesReport {
    /// Both sets of modes of `lm`.
    pub fn of(lm: &LinearModel) -> Self {
        ModesReport {
            wheel_stiffness: lm.wheel_stiffness,
            undamped: undamped_modes(lm),
            damped: damped_modes(lm),
        }
    }
}

/// Undamped natural frequencies and shapes, lowest first: the generalised symmetric
/// eigenproblem K φ = ω² M φ solved through M^(−1/2) K M^(−1/2).
pub fn undamped_modes(lm: &LinearModel) -> Vec<NormalMode> {
    let s = lm.m.diagonal().map(|v| 1.0 / v.sqrt());
    let sm = Mat::from_diagonal(&s);
    let eig = (sm * lm.k * sm).symmetric_eigen();
    let mut order: Vec<usize> = (0..DOF).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    // (frequency Hz, shape, energy shares, group, dominant station)
    type Raw = (f64, [f64; DOF], [f64; DOF], Group, usize);
    let raw: Vec<Raw> = order
        .into_iter()
        .map(|j| {
            let shape: [f64; DOF] = std::array::from_fn(|r| s[r] * eig.eigenvectors[(r, j)]);
            let shares = energy_shares(&lm.m, &shape);
            let (g, st) = classify(&shares);
            (
                eig.eigenvalues[j].max(0.0).sqrt() / (2.0 * PI),
                shape,
                shares,
                g,
                st,
            )
        })
        .collect();
    let names = labels(&raw.iter().map(|r| r.3).collect::<Vec<_>>());
    raw.into_iter()
        .zip(names)
        .map(|((freq_hz, shape, energy, _, st), label)| NormalMode {
            freq_hz,
            label,
            dominant_station: st,
            energy,
            shape,
        })
        .collect()
}

/// A damped mode: one eigenvalue λ of the state matrix with Im λ ≥ 0.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DampedMode {
    /// Damped frequency |Im λ|/2π (Hz); 0 for an overdamped (real) mode.
    pub freq_hz: f64,
    /// Undamped-equivalent frequency |λ|/2π (Hz).
    pub natural_hz: f64,
    /// Damping ratio −Re λ/|λ|.
    pub damping_ratio: f64,
    /// The eigenvalue (1/s): `[re, im]`.
    pub eigenvalue: [f64; 2],
    /// Label from the dominant kinetic participation of its eigenvector.
    pub label: String,
    /// Station that moves most, for wheel modes; 0 otherwise.
    pub dominant_station: usize,
}

/// Damped modes (one per conjugate pair, each real eigenvalue on its own), ordered by
/// natural frequency; labels from inverse iteration on the state matrix.
pub(crate) fn damped_modes(lm: &LinearModel) -> Vec<DampedMode> {
    let a = lm.state_matrix();
    let ac: SMatrix<Complex<f64>, STATE_LEN, STATE_LEN> = a.map(|v| Complex::new(v, 0.0));
    let mut lams: Vec<Complex64> = lm
        .eigenvalues()
        .into_iter()
        .filter(|l| l.im >= -1e-9 * l.norm())
        .collect();
    lams.sort_by(|x, y| x.norm().total_cmp(&y.norm()));
    let raw: Vec<(Complex64, Group, usize)> = lams
        .into_iter()
        .map(|lam| {
            let shift = Complex::new(lam.re * (1.0 + 1e-9) + 1e-9, lam.im * (1.0 + 1e-9));
            let mut shifted = ac;
            for i in 0..STATE_LEN {
                shifted[(i, i)] -= shift;
            }
            let lu = shifted.lu();
            let mut v = SVector::<Complex<f64>, STATE_LEN>::from_element(Complex::new(1.0, 0.3));
            for _ in 0..3 {
                if let Some(next) = lu.solve(&v) {
                    let n = next.norm();
                    if n.is_finite() && n > 0.0 {
                        v = next / Complex::new(n, 0.0);
                    }
                }
            }
            let shape: [f64; DOF] = std::array::from_fn(|j| v[j].norm());
            let (g, st) = classify(&energy_shares(&lm.m, &shape));
            (lam, g, st)
        })
        .collect();
    let names = labels(&raw.iter().map(|r| r.1).collect::<Vec<_>>());
    raw.into_iter()
        .zip(names)
        .map(|((lam, _, st), label)| DampedMode {
            freq_hz: lam.im.abs() / (2.0 * PI),
            natural_hz: lam.norm() / (2.0 * PI),
            damping_ratio: -lam.re / lam.norm(),
            eigenvalue: [lam.re, lam.im],
            label,
            dominant_station: st,
        })
        .collect()
}

/// Frequency response at `f_hz` from the road elevation under station 1 to every channel
/// of the dictionary (in [`crate::channels::NAMES`] order; `t` and `contact_i` are 0,
/// `load_i` equals `dyn_load_i`), for speed `speed` (m/s): station i sees the road with
/// delay (l_1 − l_i)/v, i.e. the factor e^(−iωτ_i).
pub fn frf(lm: &LinearModel, speed: f64, f_hz: f64) -> [Complex64; N_CHANNELS] {
    let w = 2.0 * PI * f_hz;
    let iw = Complex::new(0.0, w);
    let mut d = SMatrix::<Complex<f64>, DOF, DOF>::zeros();
    for r in 0..DOF {
        for c in 0..DOF {
            d[(r, c)] = Complex::new(lm.k[(r, c)] - w * w * lm.m[(r, c)], w * lm.c[(r, c)]);
        }
    }
    let road: [Complex64; STATIONS] = std::array::from_fn(|i| {
        Complex64::from_polar(1.0, -w * (lm.stations[0] - lm.stations[i]) / speed)
    });
    let mut force = SVector::<Complex<f64>, DOF>::zeros();
    for i in 0..STATIONS {
        let kw = Complex::new(lm.wheel_stiffness[i], w * lm.wheel_damping[i]);
        force[2 + i] = kw * road[i];
    }
    let x = d.lu().solve(&force).unwrap_or_else(SVector::zeros);
    let mut h = [Complex64::new(0.0, 0.0); N_CHANNELS];
    let set = |h: &mut [Complex64; N_CHANNELS], name: &str, v: Complex64| {
        if let Some(i) = index(name) {
            h[i] = v;
        }
    };
    let acc = -w * w;
    set(&mut h, "body_z", x[0]);
    set(&mut h, "body_vz", iw * x[0]);
    set(&mut h, "body_acc", acc * x[0]);
    set(&mut h, "pitch", x[1]);
    set(&mut h, "pitch_rate", iw * x[1]);
    set(&mut h, "pitch_acc", acc * x[1]);
    for i in 0..STATIONS {
        let n = i + 1;
        let xw = x[2 + i];
        let kw = Complex::new(lm.wheel_stiffness[i], w * lm.wheel_damping[i]);
        let dl = kw * (road[i] - xw);
        set(&mut h, &format!("wheel_z_{n}"), xw);
        set(&mut h, &format!("wheel_acc_{n}"), acc * xw);
        set(
            &mut h,
            &format!("defl_{n}"),
            xw - x[0] - lm.stations[i] * x[1],
        );
        set(&mut h, &format!("load_{n}"), dl);
        set(&mut h, &format!("dyn_load_{n}"), dl);
        set(&mut h, &format!("road_{n}"), road[i]);
    }
    h
}

/// One-sided response PSDs (channel unit²/Hz) on frequencies `f` (Hz): |H(f)|²·G_r(f), where
/// the road under station 1 has temporal one-sided PSD `G_r(f) = G_d(f/v)/v` and `road_psd`
/// gives the spatial G_d(n) (m³, n in cycles/m). Returns `[channel][frequency]`.
pub fn response_psd(
    lm: &LinearModel,
    speed: f64,
    road_psd: impl Fn(f64) -> f64,
    f: &[f64],
) -> Vec<Vec<f64>> {
    let mut out = vec![vec![0.0; f.len()]; N_CHANNELS];
    for (j, &fj) in f.iter().enumerate() {
        let g = road_psd(fj / speed) / speed;
        let h = frf(lm, speed, fj);
        for c in 0..N_CHANNELS {
            out[c][j] = h[c].norm_sqr() * g;
        }
    }
    out
}

/// Analytic RMS of every channel (NAMES order) by trapezoidal integration of
/// [`response_psd`] over `f` (Hz, increasing).
pub fn response_rms(
    lm: &LinearModel,
    speed: f64,
    road_psd: impl Fn(f64) -> f64,
    f: &[f64],
) -> [f64; N_CHANNELS] {
    let psd = response_psd(lm, speed, road_psd, f);
    std::array::from_fn(|c| {
        let var: f64 = f
            .windows(2)
            .zip(psd[c].windows(2))
            .map(|(x, p)| 0.5 * (p[0] + p[1]) * (x[1] - x[0]))
            .sum();
        var.sqrt()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_wheel_stiffness_is_checked_once_for_every_front_end() {
        let model = crate::scenario::Scenario::default().model().unwrap();
        for bad in [0.0, -6.24e5, f64::NAN, f64::INFINITY] {
            let e = LinearModel::at(&model, Some(bad)).unwrap_err().to_string();
            assert!(e.contains("`wheel_stiffness`") && e.contains("N/m"), "{e}");
        }
        let given = LinearModel::at(&model, Some(6.24e5)).unwrap();
        assert_eq!(
            given,
            LinearModel::with_wheel_stiffness(&model, [6.24e5; STATIONS])
        );
        assert_eq!(
            LinearModel::at(&model, None).unwrap(),
            LinearModel::new(&model)
        );
    }
    use crate::vehicle::{Mode, VehicleParams};
    use crate::wheel::{Contact, WheelLaw};

    fn table3_model() -> LinearModel {
        let m = Model::new(
            VehicleParams::default(),
            WheelLaw::Linear { k: 6.24e5 },
            Contact::Bilateral,
            Mode::Paper,
        )
        .unwrap();
        LinearModel::new(&m)
    }

    #[test]
    fn table_3_frequencies() {
        let modes = undamped_modes(&table3_model());
        assert_eq!(modes.len(), 7);
        let bounce = modes.iter().find(|m| m.label == "hull bounce").unwrap();
        let pitch = modes.iter().find(|m| m.label == "hull pitch").unwrap();
        // The spec: 1.485 Hz (paper 1.45 within 3 %) and pitch near 0.886 Hz (paper 1.15).
        assert!((bounce.freq_hz - 1.485).abs() < 0.005, "{}", bounce.freq_hz);
        assert!((bounce.freq_hz / 1.45 - 1.0).abs() < 0.03);
        assert!((pitch.freq_hz - 0.886).abs() < 0.005, "{}", pitch.freq_hz);
        let wheels: Vec<f64> = modes
            .iter()
            .filter(|m| m.label.starts_with("wheel"))
            .map(|m| m.freq_hz)
            .collect();
        assert_eq!(wheels.len(), 5);
        for (i, f) in wheels.iter().enumerate() {
            let paper = if i == 4 { 12.76 } else { 12.75 };
            assert!((f - paper).abs() < 0.01, "wheel mode {i}: {f}");
        }
        assert_eq!(modes[2].label, "wheel 1st bounce");
        assert_eq!(modes[6].label, "wheel 5th bounce");
    }

    #[test]
    fn damped_modes_pair_up_and_undamped_limit_matches() {
        let lm = table3_model();
        let undamped = LinearModel {
            c: Mat::zeros(),
            ..lm.clone()
        };
        let d = damped_modes(&undamped);
        let u = undamped_modes(&undamped);
        assert_eq!(d.len(), 7);
        for (a, b) in d.iter().zip(&u) {
            assert!(
                (a.freq_hz - b.freq_hz).abs() < 1e-6 * b.freq_hz,
                "{} {}",
                a.freq_hz,
                b.freq_hz
            );
            assert!(a.damping_ratio.abs() < 1e-6);
            assert_eq!(a.label, b.label);
        }
        // With damping every mode decays.
        assert!(damped_modes(&lm).iter().all(|m| m.damping_ratio > 0.0));
    }

    #[test]
    fn static_frf_follows_the_road() {
        // At f → 0 the whole vehicle follows the road: unit gain on z, zero deflection.
        let lm = table3_model();
        let h = frf(&lm, 10.0, 1e-6);
        let get = |n: &str| h[index(n).unwrap()];
        assert!((get("body_z") - Complex64::new(1.0, 0.0)).norm() < 1e-4);
        assert!(get("defl_3").norm() < 1e-4);
        assert!(get("pitch").norm() < 1e-4);
    }

    #[test]
    fn frf_matches_a_direct_solve_of_the_wheel_equation() {
        // Wheel 1 row of the dynamic stiffness: check the residual of the solved response.
        let lm = table3_model();
        let f = 3.7;
        let h = frf(&lm, 10.0, f);
        let w = 2.0 * PI * f;
        let q: Vec<Complex64> = [
            "body_z",
            "pitch",
            "wheel_z_1",
            "wheel_z_2",
            "wheel_z_3",
            "wheel_z_4",
            "wheel_z_5",
        ]
        .iter()
        .map(|n| h[index(n).unwrap()])
        .collect();
        for r in 0..DOF {
            let mut lhs = Complex64::new(0.0, 0.0);
            for c in 0..DOF {
                lhs += Complex64::new(lm.k[(r, c)] - w * w * lm.m[(r, c)], w * lm.c[(r, c)]) * q[c];
            }
            let rhs = if r >= 2 {
                let i = r - 2;
                Complex64::new(lm.wheel_stiffness[i], w * lm.wheel_damping[i])
                    * Complex64::from_polar(1.0, -w * (lm.stations[0] - lm.stations[i]) / 10.0)
            } else {
                Complex64::new(0.0, 0.0)
            };
            assert!((lhs - rhs).norm() < 1e-6 * rhs.norm().max(1.0), "row {r}");
        }
    }
}
