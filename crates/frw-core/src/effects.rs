//! Mechanisms beyond the paper's model, each off unless a scenario switches it on.
//!
//! They are the physical candidates the sim-to-real diagnosis (the `frw-diagnosis` crate) tries,
//! and a user can run any of them with `frw run` (scenario section `[effects.*]`). Sign
//! conventions are those of `docs/model.md`: suspension deflection `defl` and its rate `v_s`
//! are compression positive, and every suspension force below adds to the upward force
//! `F_si` on the hull (so it pushes the wheel down). Deflections are measured from static
//! equilibrium, like every state.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, require_non_negative, require_positive};

/// Suspension end stops: a spring of `stiffness` engages when the deflection passes
/// `compression` (bump) or `-rebound` (rebound). Piecewise linear.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BumpStop {
    /// Free travel in compression from static equilibrium (m).
    pub compression: f64,
    /// Free travel in rebound from static equilibrium (m).
    pub rebound: f64,
    /// Stop stiffness (N/m).
    pub stiffness: f64,
}

impl BumpStop {
    /// Stop force (N, upward on the hull) at deflection `defl` (m).
    #[inline]
    pub fn force(&self, defl: f64) -> f64 {
        if defl > self.compression {
            self.stiffness * (defl - self.compression)
        } else if defl < -self.rebound {
            self.stiffness * (defl + self.rebound)
        } else {
            0.0
        }
    }
}

/// A damper whose rebound coefficient differs from its compression one: the damping force
/// is `c_s·v_s` in compression (`v_s > 0`) and `rebound_ratio·c_s·v_s` in rebound.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Damper {
    /// Rebound over compression damping (dimensionless, 1 = symmetric).
    pub rebound_ratio: f64,
}

/// Dry (Coulomb) friction in each suspension, regularised as
/// `force·tanh(v_s / velocity_scale)` so RK4 sees a smooth law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Friction {
    /// Breakaway friction force (N).
    pub force: f64,
    /// Velocity (m/s) over which the force builds up; 0.02 m/s by default.
    #[serde(default = "Friction::default_velocity_scale")]
    pub velocity_scale: f64,
}

impl Friction {
    fn default_velocity_scale() -> f64 {
        0.02
    }
}

/// The track belt between adjacent wheels, as a shear spring: wheel i feels
/// `stiffness·Σ_j (z_wj − z_wi)` over its neighbours j = i ± 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Track {
    /// Coupling stiffness between adjacent wheels (N/m).
    pub stiffness: f64,
}

/// The contact patch: each wheel feels the road averaged over `length` centred under it,
/// a moving average that attenuates short wavelengths (a sinc in wavenumber).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Patch {
    /// Patch length along the road (m).
    pub length: f64,
}

/// Rate-dependent rubber damping of the road wheel, proportional to its tangent
/// stiffness: an extra radial damping force `loss_time·k_t(δ)·dδ/dt`, so it grows with
/// the load on a stiffening (quadratic) wheel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rubber {
    /// Loss time constant (s): damping over tangent stiffness.
    pub loss_time: f64,
}

/// The optional mechanisms of a model; all `None` is the paper's model.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Effects {
    /// Suspension bump and rebound stops.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bump_stop: Option<BumpStop>,
    /// Compression/rebound damper asymmetry.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damper: Option<Damper>,
    /// Suspension Coulomb friction.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub friction: Option<Friction>,
    /// Track-belt coupling of adjacent wheels.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub track: Option<Track>,
    /// Contact-patch filtering of the road.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub patch: Option<Patch>,
    /// Stiffness-proportional rubber damping of the wheel.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rubber: Option<Rubber>,
}

impl Effects {
    /// Whether every mechanism is off.
    pub fn is_none(&self) -> bool {
        *self == Effects::default()
    }

    /// Whether any mechanism acts inside the equations of motion (the patch acts on the
    /// road instead).
    pub(crate) fn in_equations(&self) -> bool {
        self.bump_stop.is_some()
            || self.damper.is_some()
            || self.friction.is_some()
            || self.track.is_some()
            || self.rubber.is_some()
    }

    /// Rejects non-physical values, naming the scenario key (`effects.*`).
    pub fn validate(&self) -> Result<()> {
        if let Some(b) = self.bump_stop {
            require_non_negative("effects.bump_stop.compression", b.compression)?;
            require_non_negative("effects.bump_stop.rebound", b.rebound)?;
            require_non_negative("effects.bump_stop.stiffness", b.stiffness)?;
        }
        if let Some(d) = self.damper {
            at_most(
                "effects.damper.rebound_ratio",
                d.rebound_ratio,
                20.0,
                "more than 20 times the compression damping",
                "give a ratio between 0.2 and 5",
            )?;
            require_positive("effects.damper.rebound_ratio", d.rebound_ratio)?;
        }
        if let Some(f) = self.friction {
            require_non_negative("effects.friction.force", f.force)?;
            require_positive("effects.friction.velocity_scale", f.velocity_scale)?;
        }
        if let Some(t) = self.track {
            require_non_negative("effects.track.stiffness", t.stiffness)?;
        }
        if let Some(p) = self.patch {
            at_most(
                "effects.patch.length",
                p.length,
                2.0,
                "longer than 2 m, more than a road wheel's contact",
                "give the contact length in m, typically 0.1-0.5",
            )?;
        }
        if let Some(r) = self.rubber {
            at_most(
                "effects.rubber.loss_time",
                r.loss_time,
                0.05,
                "a loss time above 50 ms would overdamp the wheel",
                "give a value in s, typically 1e-3 to 4e-3",
            )?;
        }
        Ok(())
    }

    /// Extra suspension force (N, upward on the hull) for deflection `defl` (m), its
    /// rate `v` (m/s, compression positive) and the nominal damping `c_s` (N·s/m); the
    /// nominal `k_s·defl + c_s·v` is not included.
    #[inline]
    pub(crate) fn suspension_force(&self, defl: f64, v: f64, c_s: f64) -> f64 {
        let mut f = 0.0;
        if let Some(b) = &self.bump_stop {
            f += b.force(defl);
        }
        if let Some(d) = &self.damper
            && v < 0.0
        {
            f += (d.rebound_ratio - 1.0) * c_s * v;
        }
        if let Some(fr) = &self.friction {
            f += fr.force * tanh(v / fr.velocity_scale);
        }
        f
    }

    /// Track-coupling force on each wheel (N, upward) for wheel heights `zw` (m).
    #[inline]
    pub(crate) fn track_forces<const N: usize>(&self, zw: &[f64; N]) -> [f64; N] {
        let mut out = [0.0; N];
        if let Some(t) = &self.track {
            for i in 0..N {
                if i > 0 {
                    out[i] += t.stiffness * (zw[i - 1] - zw[i]);
                }
                if i + 1 < N {
                    out[i] += t.stiffness * (zw[i + 1] - zw[i]);
                }
            }
        }
        out
    }
}

/// tanh(x) from one exponential of −2|x|: (1 − e)/(1 + e), with the sign of x. Within
/// 2.3e-16 of `f64::tanh` everywhere (in absolute terms; the law is a force, so that is
/// the error that matters). `f64::tanh` goes through `expm1` for a relative accuracy near
/// 0 that a force never needs, and libm's `exp` is a call per value that the ensemble's
/// lanes cannot vectorise: on a fit with friction either was a sixth to a third of the
/// run time.
#[inline(always)]
pub(crate) fn tanh(x: f64) -> f64 {
    tanh_lanes([x])[0]
}

/// [`tanh`] of each lane, each step a loop over the lanes so that they go through it in
/// one vector: the exponential is fdlibm's `e_exp.c` (Sun Microsystems, 1993), within
/// 1 ulp. x = k·ln 2 + r with |r| ≤ ln 2 / 2, e^r from a degree-5 Remez form in r², and
/// 2^k built from k's bits. Arguments below −40 are taken as −40: e^−40 = 4.2e-18 is
/// below half an ulp of 1, so (1 − e)/(1 + e) rounds to 1 either way. NaN stays NaN.
/// No FMA (Rust never fuses by itself), so the result is the same bit for bit on every
/// x86-64 target and for every lane count.
#[inline(always)]
pub(crate) fn tanh_lanes<const W: usize>(x: [f64; W]) -> [f64; W] {
    // adding 1.5·2^52 rounds to an integer, which then sits in the low bits
    const ROUND: f64 = 6_755_399_441_055_744.0;
    // fdlibm's constants, bit for bit: ln 2 in two parts (the high one's low bits zero,
    // so k·LN2_HI is exact) and the Remez coefficients
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    const P: [f64; 5] = [
        f64::from_bits(0x3fc5_5555_5555_553e),
        f64::from_bits(0xbf66_c16c_16be_bd93),
        f64::from_bits(0x3f11_566a_af25_de2c),
        f64::from_bits(0xbebb_bd41_c5d2_6bf1),
        f64::from_bits(0x3e66_3769_72be_a4d0),
    ];
    let mut e = [0.0; W];
    for l in 0..W {
        let a = -2.0 * x[l].abs();
        let a = if a < -40.0 { -40.0 } else { a };
        let t = a * std::f64::consts::LOG2_E + ROUND;
        let k = t - ROUND;
        let hi = a - k * LN2_HI;
        let lo = k * LN2_LO;
        let r = hi - lo;
        let r2 = r * r;
        let c = r - r2 * (P[0] + r2 * (P[1] + r2 * (P[2] + r2 * (P[3] + r2 * P[4]))));
        let y = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi);
        // 2^k: k (−58 ≤ k ≤ 0) is t's bits less ROUND's, in two's complement
        let k_bits = t.to_bits().wrapping_sub(ROUND.to_bits());
        e[l] = y * f64::from_bits(k_bits.wrapping_add(1023) << 52);
    }
    let mut out = [0.0; W];
    for l in 0..W {
        out[l] = ((1.0 - e[l]) / (1.0 + e[l])).copysign(x[l]);
    }
    out
}

/// Requires 0 ≤ `value` ≤ `max`.
fn at_most(key: &str, value: f64, max: f64, reason: &str, hint: &str) -> Result<()> {
    require_non_negative(key, value)?;
    if value > max {
        return Err(Error::param(key, value, reason, hint));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_friction_law_s_tanh_is_the_library_s_to_rounding() {
        let mut worst: f64 = 0.0;
        for k in -40_000..=40_000 {
            let x = k as f64 * 5e-4;
            worst = worst.max((tanh(x) - x.tanh()).abs());
        }
        assert!(worst < 2.3e-16, "{worst:e}");
        assert!(tanh(f64::NAN).is_nan());
        assert_eq!(tanh(1e3), 1.0);
        assert_eq!(tanh(-1e3), -1.0);
        assert_eq!(tanh(0.0), 0.0);
    }

    #[test]
    fn four_lanes_of_tanh_are_four_scalar_ones_bit_for_bit() {
        for k in -2_000..=2_000 {
            let x = [
                k as f64 * 1e-2,
                k as f64 * -3.7e-3,
                k as f64 * 1e-5,
                k as f64 * 40.1,
            ];
            let lanes = tanh_lanes(x);
            for l in 0..4 {
                assert_eq!(lanes[l].to_bits(), tanh(x[l]).to_bits(), "{}", x[l]);
            }
        }
    }

    #[test]
    fn stops_engage_only_beyond_their_travel() {
        let b = BumpStop {
            compression: 0.02,
            rebound: 0.03,
            stiffness: 1e6,
        };
        assert_eq!(b.force(0.019), 0.0);
        assert_eq!(b.force(-0.029), 0.0);
        assert!((b.force(0.025) - 5000.0).abs() < 1e-9);
        assert!((b.force(-0.04) + 10_000.0).abs() < 1e-9);
    }

    #[test]
    fn damper_asymmetry_acts_in_rebound_only() {
        let e = Effects {
            damper: Some(Damper { rebound_ratio: 3.0 }),
            ..Default::default()
        };
        assert_eq!(e.suspension_force(0.0, 0.1, 1000.0), 0.0);
        // rebound: total damping 3·c_s·v, of which c_s·v is nominal
        assert!((e.suspension_force(0.0, -0.1, 1000.0) + 200.0).abs() < 1e-9);
    }

    #[test]
    fn friction_saturates_and_opposes_motion() {
        let e = Effects {
            friction: Some(Friction {
                force: 500.0,
                velocity_scale: 0.02,
            }),
            ..Default::default()
        };
        assert!((e.suspension_force(0.0, 1.0, 0.0) - 500.0).abs() < 1e-6);
        assert!((e.suspension_force(0.0, -1.0, 0.0) + 500.0).abs() < 1e-6);
        assert_eq!(e.suspension_force(0.0, 0.0, 0.0), 0.0);
    }

    #[test]
    fn track_forces_are_internal() {
        let e = Effects {
            track: Some(Track { stiffness: 2e5 }),
            ..Default::default()
        };
        let f = e.track_forces(&[0.01, -0.02, 0.005, 0.0, 0.03]);
        assert!(f.iter().sum::<f64>().abs() < 1e-9, "{f:?}");
        assert!((f[0] - 2e5 * (-0.03)).abs() < 1e-9);
        // equal heights: no force
        assert_eq!(e.track_forces(&[0.01; 5]), [0.0; 5]);
    }

    #[test]
    fn bad_values_are_named() {
        let e = Effects {
            patch: Some(Patch { length: -0.1 }),
            ..Default::default()
        };
        assert!(
            e.validate()
                .unwrap_err()
                .to_string()
                .contains("effects.patch.length")
        );
    }
}
