//! Road-wheel radial stiffness laws, contact, and the paper's stiffness fit (Section III, Table 1).
//!
//! Sign convention: the radial compression `delta` (m) is positive when the wheel is pressed
//! into the track; the returned forces (N) push the wheel up.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, require_non_negative, require_positive};

/// Table 1, linear fit: K (N/m).
pub const PAPER_K: f64 = 1.22e6;
/// Table 1, polynomial fit: k1 (N/m).
pub const PAPER_K1: f64 = 2.01e5;
/// Table 1, polynomial fit: k2 (N/m²; Table 2 prints the unit wrongly as N/m).
pub const PAPER_K2: f64 = 3.47e7;

/// The radial stiffness law F(δ) of one road wheel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WheelLaw {
    /// F = K·δ.
    Linear {
        /// K (N/m).
        k: f64,
    },
    /// F = k1·δ + k2·δ·|δ| (odd extension of k1·δ + k2·δ², restoring both ways).
    Quadratic {
        /// k1 (N/m).
        k1: f64,
        /// k2 (N/m²).
        k2: f64,
    },
}

impl Default for WheelLaw {
    fn default() -> Self {
        WheelLaw::Quadratic {
            k1: PAPER_K1,
            k2: PAPER_K2,
        }
    }
}

impl WheelLaw {
    /// Elastic force F(δ) in N for compression δ in m.
    #[inline(always)]
    pub fn force(&self, delta: f64) -> f64 {
        match *self {
            WheelLaw::Linear { k } => k * delta,
            WheelLaw::Quadratic { k1, k2 } => k1 * delta + k2 * delta * delta.abs(),
        }
    }

    /// Tangent stiffness dF/dδ in N/m at compression δ.
    #[inline(always)]
    pub fn tangent(&self, delta: f64) -> f64 {
        match *self {
            WheelLaw::Linear { k } => k,
            WheelLaw::Quadratic { k1, k2 } => k1 + 2.0 * k2 * delta.abs(),
        }
    }

    /// Compression (m) at which the elastic force equals `load` (N), for `load` ≥ 0.
    pub fn compression_for(&self, load: f64) -> f64 {
        match *self {
            WheelLaw::Linear { k } => load / k,
            WheelLaw::Quadratic { k1, k2: 0.0 } => load / k1,
            WheelLaw::Quadratic { k1, k2 } => {
                (-k1 + (k1 * k1 + 4.0 * k2 * load).sqrt()) / (2.0 * k2)
            }
        }
    }

    /// Rejects non-physical coefficients. `key` is the scenario section, e.g. `wheel`.
    pub fn validate(&self, key: &str) -> Result<()> {
        match *self {
            WheelLaw::Linear { k } => require_positive(&format!("{key}.k"), k),
            WheelLaw::Quadratic { k1, k2 } => {
                require_non_negative(&format!("{key}.k1"), k1)?;
                require_non_negative(&format!("{key}.k2"), k2)?;
                if k1 == 0.0 && k2 == 0.0 {
                    return Err(Error::param(
                        &format!("{key}.k1"),
                        k1,
                        "k1 and k2 are both zero, so the wheel carries no load",
                        "give k1 > 0 or k2 > 0",
                    ));
                }
                Ok(())
            }
        }
    }
}

/// Whether the track may pull on the wheel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Contact {
    /// The law holds for any δ: the contact force may be negative (the paper's set-up).
    Bilateral,
    /// The track cannot pull: spring and damper force together are clipped at zero, and a
    /// wheel with δ ≤ 0 is off the track.
    Unilateral,
}

/// A road wheel: stiffness law, radial damping and contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wheel {
    /// Elastic law.
    pub law: WheelLaw,
    /// Radial damping c_w (N·s/m).
    pub damping: f64,
    /// Rubber loss time β (s): extra damping β·dF/dδ, 0 for none
    /// ([`crate::effects::Rubber`]).
    pub loss_time: f64,
    /// Contact model.
    pub contact: Contact,
}

impl Wheel {
    /// Total contact force (N, upward on the wheel) and whether the wheel touches the track,
    /// for compression `delta` (m) and compression rate `delta_rate` (m/s).
    #[inline(always)]
    pub fn contact_force(&self, delta: f64, delta_rate: f64) -> (f64, bool) {
        self.contact_force_with::<true>(delta, delta_rate)
    }

    /// [`Wheel::contact_force`]; with `RUBBER` false the rubber's loss time is known to
    /// be zero (the model without effects), and its branch is compiled out.
    #[inline(always)]
    pub(crate) fn contact_force_with<const RUBBER: bool>(
        &self,
        delta: f64,
        delta_rate: f64,
    ) -> (f64, bool) {
        let mut c = self.damping;
        if RUBBER && self.loss_time > 0.0 {
            c += self.loss_time * self.law.tangent(delta);
        }
        let f = self.law.force(delta) + c * delta_rate;
        let touching = self.contact == Contact::Bilateral || (delta > 0.0 && f > 0.0);
        (if touching { f } else { 0.0 }, touching)
    }
}

/// Goodness of fit of one least-squares stiffness law (Table 1 layout).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitResult {
    /// `linear` or `quadratic`.
    pub law: &'static str,
    /// Fitted coefficients: `[K]` (N/m) or `[k1 (N/m), k2 (N/m²)]`.
    pub coefficients: Vec<f64>,
    /// Residual sum of squares divided by the degrees of freedom n − p (N²).
    pub reduced_chi_sqr: f64,
    /// Coefficient of determination against the corrected total sum of squares.
    pub r_squared: f64,
    /// Adjusted R² = 1 − (RSS/(n−p)) / (TSS/(n−1)).
    pub adj_r_squared: f64,
    /// Number of samples.
    pub n: usize,
}

/// Both fits of the paper's Table 1.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WheelFit {
    /// y = K·x, without intercept.
    pub linear: FitResult,
    /// y = k1·x + k2·x², without intercept.
    pub quadratic: FitResult,
}

/// Fits F = K·δ and F = k1·δ + k2·δ² by least squares without intercept.
///
/// `deflection` in m, `load` in N. Reduced chi-square and adjusted R² follow the usual
/// definitions (Origin's, which the paper used): RSS/(n−p) and 1 − (RSS/(n−p))/(TSS/(n−1))
/// with the corrected total sum of squares TSS = Σ(y − ȳ)².
pub fn fit(deflection: &[f64], load: &[f64]) -> Result<WheelFit> {
    let n = deflection.len();
    if n != load.len() {
        return Err(Error::InvalidInput(format!(
            "deflection has {n} samples but load has {}",
            load.len()
        )));
    }
    if n < 4 {
        return Err(Error::InvalidInput(format!(
            "the stiffness fit needs at least 4 load-deflection samples, got {n}"
        )));
    }
    if let Some(i) = deflection.iter().chain(load).position(|v| !v.is_finite()) {
        return Err(Error::InvalidInput(format!(
            "sample {} is not a finite number",
            i % n + 1
        )));
    }
    let s = |p: i32| deflection.iter().map(|x| x.powi(p)).sum::<f64>();
    let sy = |p: i32| {
        deflection
            .iter()
            .zip(load)
            .map(|(x, y)| x.powi(p) * y)
            .sum::<f64>()
    };
    let (s2, s3, s4) = (s(2), s(3), s(4));
    if s2 == 0.0 {
        return Err(Error::InvalidInput(
            "all deflections are zero: nothing to fit".into(),
        ));
    }
    let k = sy(1) / s2;
    let det = s2 * s4 - s3 * s3;
    if det.abs() <= 1e-12 * s2 * s4 {
        return Err(Error::InvalidInput(
            "the deflections are too few distinct values for a quadratic fit".into(),
        ));
    }
    let k1 = (sy(1) * s4 - sy(2) * s3) / det;
    let k2 = (s2 * sy(2) - s3 * sy(1)) / det;
    let linear = goodness("linear", vec![k], deflection, load, |x| k * x);
    let quadratic = goodness("quadratic", vec![k1, k2], deflection, load, |x| {
        k1 * x + k2 * x * x
    });
    Ok(WheelFit { linear, quadratic })
}

fn goodness(
    law: &'static str,
    coefficients: Vec<f64>,
    x: &[f64],
    y: &[f64],
    model: impl Fn(f64) -> f64,
) -> FitResult {
    let n = x.len();
    let p = coefficients.len();
    let mean = y.iter().sum::<f64>() / n as f64;
    let rss: f64 = x.iter().zip(y).map(|(&x, &y)| (y - model(x)).powi(2)).sum();
    let tss: f64 = y.iter().map(|&y| (y - mean).powi(2)).sum();
    let reduced = rss / (n - p) as f64;
    FitResult {
        law,
        coefficients,
        reduced_chi_sqr: reduced,
        r_squared: 1.0 - rss / tss,
        adj_r_squared: 1.0 - reduced / (tss / (n - 1) as f64),
        n,
    }
}

/// The bundled synthetic load–deflection set: `n` deflections evenly spaced on
/// (0, `max_deflection`] m, loads from the paper's quadratic law plus Gaussian noise of
/// standard deviation `noise` N, drawn from ChaCha20 seeded with `seed`.
pub fn synthetic_samples(
    n: usize,
    max_deflection: f64,
    noise: f64,
    seed: u64,
) -> (Vec<f64>, Vec<f64>) {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha20Rng::seed_from_u64(seed);
    let law = WheelLaw::Quadratic {
        k1: PAPER_K1,
        k2: PAPER_K2,
    };
    let x: Vec<f64> = (1..=n)
        .map(|i| max_deflection * i as f64 / n as f64)
        .collect();
    let y = x
        .iter()
        .map(|&d| law.force(d) + noise * rng.sample::<f64, _>(rand_distr::StandardNormal))
        .collect();
    (x, y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quadratic_law_is_odd_and_restoring() {
        let law = WheelLaw::default();
        for d in [1e-4, 0.01, 0.05] {
            assert_eq!(law.force(-d), -law.force(d));
            assert!(law.force(d) > 0.0);
        }
        assert_eq!(law.tangent(0.0), PAPER_K1);
    }

    #[test]
    fn compression_inverts_force() {
        for law in [WheelLaw::Linear { k: PAPER_K }, WheelLaw::default()] {
            let d = law.compression_for(11_137.0);
            assert!((law.force(d) - 11_137.0).abs() < 1e-6);
        }
        let d0 = WheelLaw::default().compression_for(11_137.0);
        assert!((d0 - 0.01525).abs() < 1e-4, "{d0}");
    }

    #[test]
    fn unilateral_contact_never_pulls() {
        let w = Wheel {
            law: WheelLaw::default(),
            damping: 300.0,
            loss_time: 0.0,
            contact: Contact::Unilateral,
        };
        assert_eq!(w.contact_force(-0.01, 5.0), (0.0, false));
        assert_eq!(w.contact_force(0.001, -10.0), (0.0, false));
        let (f, c) = w.contact_force(0.01, 0.0);
        assert!(c && f > 0.0);
        let b = Wheel {
            contact: Contact::Bilateral,
            ..w
        };
        assert!(b.contact_force(-0.01, 0.0).0 < 0.0);
    }

    #[test]
    fn fit_recovers_exact_coefficients() {
        let x: Vec<f64> = (1..=20).map(|i| i as f64 * 0.002).collect();
        let y: Vec<f64> = x.iter().map(|x| 2.0e5 * x + 3.0e7 * x * x).collect();
        let f = fit(&x, &y).unwrap();
        assert!((f.quadratic.coefficients[0] / 2.0e5 - 1.0).abs() < 1e-9);
        assert!((f.quadratic.coefficients[1] / 3.0e7 - 1.0).abs() < 1e-9);
        assert!(f.quadratic.reduced_chi_sqr < 1e-12 * f.linear.reduced_chi_sqr);
        assert!(f.linear.adj_r_squared < 1.0);
    }

    #[test]
    fn fit_of_paper_law_over_39_mm_gives_table_1_slope() {
        // The spec: the linear slope 1.22e6 implies test deflections up to about 39 mm.
        let (x, y) = synthetic_samples(400, 0.039, 0.0, 1);
        let f = fit(&x, &y).unwrap();
        let k = f.linear.coefficients[0];
        assert!((k / PAPER_K - 1.0).abs() < 0.02, "K = {k}");
    }

    #[test]
    fn fit_rejects_bad_samples() {
        assert!(fit(&[0.01, 0.02], &[1.0, 2.0]).is_err());
        assert!(fit(&[0.01, 0.02, 0.03, f64::NAN], &[1.0, 2.0, 3.0, 4.0]).is_err());
        assert!(fit(&[0.0; 5], &[1.0; 5]).is_err());
        assert!(fit(&[0.01; 3], &[1.0; 4]).is_err());
    }
}
