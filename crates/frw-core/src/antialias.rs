//! A data logger's anti-alias filter: what stands between a sensor and its samples.
//!
//! A logger takes a channel either as point samples (no filter: what lies above the
//! Nyquist frequency folds into the band), through a digital linear-phase FIR (a flat
//! pass band and a pure delay, which the diagnosis's sensor delay takes up), or through
//! an analog low-pass before the converter: a Butterworth (flattest magnitude) or a
//! Bessel (flattest group delay) of some order with its −3 dB corner in Hz. An analog
//! filter's phase is not linear: at a 100 Hz logger with an 8th-order Butterworth at
//! 25 Hz, a 10 Hz component comes out 4.5 % low and lags 0.12 s more than a 2 Hz one.
//! A model compared with such channels must go through the same filter.
//!
//! [`Sos::analog`] discretises the analog prototype by the bilinear transform with the
//! corner pre-warped, so the digital filter has the analog one's −3 dB point exactly and
//! its shape wherever the corner is well below the rate it runs at (the diagnosis runs it
//! at twice the logged rate or more); it runs as second-order sections from rest, as
//! `scipy.signal.sosfilt` does.

use num_complex::Complex64;
use serde::{Deserialize, Serialize};

/// A logger's anti-alias filter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum AntiAlias {
    /// Point samples, no filter.
    None,
    /// A digital linear-phase FIR with its cut at the Nyquist frequency: a pure delay in
    /// the band (the diagnosis's ideal low-pass).
    #[default]
    LinearPhase,
    /// An analog Butterworth low-pass.
    Butterworth {
        /// Order (1–10).
        order: usize,
        /// −3 dB corner (Hz).
        corner: f64,
    },
    /// An analog Bessel low-pass, its −3 dB point at `corner` (scipy's `norm = "mag"`).
    Bessel {
        /// Order (1–10).
        order: usize,
        /// −3 dB corner (Hz).
        corner: f64,
    },
}

impl AntiAlias {
    /// The filter in words, for reports: "point samples", "linear-phase FIR",
    /// "4th-order Butterworth at 40.0 Hz".
    pub fn describe(&self) -> String {
        match self {
            AntiAlias::None => "point samples (no filter)".into(),
            AntiAlias::LinearPhase => "a linear-phase FIR".into(),
            AntiAlias::Butterworth { order, corner } => {
                format!("an order-{order} Butterworth at {corner:.1} Hz")
            }
            AntiAlias::Bessel { order, corner } => {
                format!("an order-{order} Bessel at {corner:.1} Hz")
            }
        }
    }

    /// An analog filter's corner (Hz).
    pub fn corner(&self) -> Option<f64> {
        match *self {
            AntiAlias::Butterworth { corner, .. } | AntiAlias::Bessel { corner, .. } => {
                Some(corner)
            }
            _ => None,
        }
    }

    /// The same filter with its corner at `corner` (Hz); a filter without one as it is.
    pub fn with_corner(&self, corner: f64) -> AntiAlias {
        match *self {
            AntiAlias::Butterworth { order, .. } => AntiAlias::Butterworth { order, corner },
            AntiAlias::Bessel { order, .. } => AntiAlias::Bessel { order, corner },
            other => other,
        }
    }

    /// The analog filter as sections at `fs` (Hz), if it is one.
    pub fn sections(&self, fs: f64) -> Option<Sos> {
        match *self {
            AntiAlias::Butterworth { order, corner } => {
                Some(Sos::analog(&butterworth_poles(order), corner, fs))
            }
            AntiAlias::Bessel { order, corner } => {
                Some(Sos::analog(&bessel_poles(order), corner, fs))
            }
            _ => None,
        }
    }
}

/// The poles of the order-`n` Butterworth prototype (−3 dB at 1 rad/s), left half-plane.
pub fn butterworth_poles(n: usize) -> Vec<Complex64> {
    (0..n)
        .map(|k| {
            let a = std::f64::consts::PI * (2 * k + n + 1) as f64 / (2 * n) as f64;
            Complex64::from_polar(1.0, a)
        })
        .collect()
}

/// The poles of the order-`n` Bessel prototype with its −3 dB point at 1 rad/s: the
/// roots of the reverse Bessel polynomial θ_n(s) = Σ_k (2n−k)!/(2^(n−k) k! (n−k)!) s^k
/// (Durand–Kerner), scaled from unit group delay to unit −3 dB frequency (bisection).
pub fn bessel_poles(n: usize) -> Vec<Complex64> {
    let fact = |k: usize| (1..=k).map(|v| v as f64).product::<f64>();
    // coefficients, highest power first, made monic (a_n = 1)
    let a: Vec<f64> = (0..=n)
        .rev()
        .map(|k| fact(2 * n - k) / (2f64.powi((n - k) as i32) * fact(k) * fact(n - k)))
        .collect();
    let eval = |z: Complex64| {
        a.iter()
            .fold(Complex64::new(0.0, 0.0), |acc, c| acc * z + c)
    };
    let mut roots: Vec<Complex64> = (0..n)
        .map(|k| Complex64::new(0.4, 0.9).powu(k as u32) * (n as f64))
        .collect();
    for _ in 0..500 {
        let prev = roots.clone();
        for i in 0..n {
            let den = (0..n)
                .filter(|&j| j != i)
                .fold(Complex64::new(1.0, 0.0), |acc, j| {
                    acc * (roots[i] - roots[j])
                });
            let step = eval(roots[i]) / den;
            roots[i] -= step;
        }
        if roots.iter().zip(&prev).all(|(r, p)| (r - p).norm() < 1e-14) {
            break;
        }
    }
    // |H(jw)| with unit DC gain, H = Π(−p)/Π(jw − p)
    let mag = |w: f64, p: &[Complex64]| {
        p.iter()
            .map(|pk| (-pk).norm() / (Complex64::new(0.0, w) - pk).norm())
            .product::<f64>()
    };
    let (mut lo, mut hi): (f64, f64) = (1e-3, 1e3);
    for _ in 0..200 {
        let mid = (lo * hi).sqrt();
        if mag(mid, &roots) > std::f64::consts::FRAC_1_SQRT_2 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let w3 = (lo * hi).sqrt();
    roots.iter().map(|p| p / w3).collect()
}

/// A digital filter as second-order sections `[b0, b1, b2, 1, a1, a2]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Sos {
    sections: Vec<[f64; 6]>,
}

impl Sos {
    /// The analog low-pass of prototype `poles` (all-pole, −3 dB at 1 rad/s) with its
    /// corner at `corner` Hz, at rate `fs` (Hz), by the bilinear transform pre-warped at
    /// the corner, unit gain at DC.
    pub fn analog(poles: &[Complex64], corner: f64, fs: f64) -> Sos {
        let k = 2.0 * fs;
        let wa = k * (std::f64::consts::PI * corner.min(0.499 * fs) / fs).tan();
        let z: Vec<Complex64> = poles
            .iter()
            .map(|p| {
                let s = p * wa;
                (1.0 + s / k) / (1.0 - s / k)
            })
            .collect();
        // pair each upper-half-plane pole with its conjugate; a real one alone
        let mut sections = Vec::new();
        let mut real: Vec<f64> = z
            .iter()
            .filter(|p| p.im.abs() < 1e-12)
            .map(|p| p.re)
            .collect();
        for p in z.iter().filter(|p| p.im > 1e-12) {
            let (a1, a2) = (-2.0 * p.re, p.norm_sqr());
            // zeros at z = −1 twice, unit DC gain: b = g(1, 2, 1), g = (1 + a1 + a2)/4
            let g = (1.0 + a1 + a2) / 4.0;
            sections.push([g, 2.0 * g, g, 1.0, a1, a2]);
        }
        while real.len() >= 2 {
            let (p, q) = (real.pop().expect("two"), real.pop().expect("two"));
            let (a1, a2) = (-(p + q), p * q);
            let g = (1.0 + a1 + a2) / 4.0;
            sections.push([g, 2.0 * g, g, 1.0, a1, a2]);
        }
        if let Some(p) = real.pop() {
            let g = (1.0 - p) / 2.0;
            sections.push([g, g, 0.0, 1.0, -p, 0.0]);
        }
        Sos { sections }
    }

    /// `x` filtered from rest (transposed direct form II, section after section).
    pub fn filter(&self, x: &[f64]) -> Vec<f64> {
        let mut y = x.to_vec();
        for s in &self.sections {
            let (mut z1, mut z2) = (0.0, 0.0);
            for v in y.iter_mut() {
                let u = *v;
                let out = s[0] * u + z1;
                z1 = s[1] * u - s[4] * out + z2;
                z2 = s[2] * u - s[5] * out;
                *v = out;
            }
        }
        y
    }

    /// The filter's response at `f` Hz, for rate `fs`.
    pub fn response(&self, f: f64, fs: f64) -> Complex64 {
        let zi = Complex64::from_polar(1.0, -2.0 * std::f64::consts::PI * f / fs);
        self.sections
            .iter()
            .fold(Complex64::new(1.0, 0.0), |acc, s| {
                acc * (s[0] + s[1] * zi + s[2] * zi * zi) / (1.0 + s[4] * zi + s[5] * zi * zi)
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn butterworth_has_the_analytic_magnitude_at_prewarped_frequencies() {
        let fs = 1000.0;
        for order in 1..=8 {
            let sos = Sos::analog(&butterworth_poles(order), 100.0, fs);
            for f in [10.0, 50.0, 100.0, 200.0, 400.0] {
                // the bilinear map: the analog frequency that lands at f
                let wa = (std::f64::consts::PI * f / fs).tan();
                let wc = (std::f64::consts::PI * 100.0 / fs).tan();
                let want = 1.0 / (1.0 + (wa / wc).powi(2 * order as i32)).sqrt();
                let got = sos.response(f, fs).norm();
                assert!(
                    (got - want).abs() < 1e-9,
                    "order {order}, {f} Hz: {got} against {want}"
                );
            }
        }
    }

    #[test]
    fn bessel_poles_are_scipys_and_its_corner_is_minus_3_db() {
        // scipy.signal.besselap(4, norm="mag") poles
        let want = [
            (-0.995_208_764_350_272, 1.257_105_739_454_664),
            (-1.370_067_830_551_442_2, 0.410_249_717_493_751_55),
        ];
        let p = bessel_poles(4);
        for (re, im) in want {
            assert!(
                p.iter().any(|q| (q - Complex64::new(re, im)).norm() < 1e-9),
                "{re} + {im}i not among {p:?}"
            );
        }
        for order in 2..=8 {
            let sos = Sos::analog(&bessel_poles(order), 40.0, 2000.0);
            let g = sos.response(40.0, 2000.0).norm();
            assert!(
                (g - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-6,
                "order {order}: {g}"
            );
        }
    }

    #[test]
    fn filtering_a_sine_gives_the_response_in_the_steady_state() {
        let (fs, f) = (500.0, 30.0);
        let sos = AntiAlias::Butterworth {
            order: 6,
            corner: 60.0,
        }
        .sections(fs)
        .expect("analog");
        let x: Vec<f64> = (0..5000)
            .map(|k| (2.0 * std::f64::consts::PI * f * k as f64 / fs).sin())
            .collect();
        let y = sos.filter(&x);
        let h = sos.response(f, fs);
        for k in 4000..4100 {
            let t = k as f64 / fs;
            let want = h.norm() * (2.0 * std::f64::consts::PI * f * t + h.arg()).sin();
            assert!((y[k] - want).abs() < 1e-9, "{} against {want}", y[k]);
        }
    }
}
