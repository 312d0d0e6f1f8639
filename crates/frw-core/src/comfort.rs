//! Whole-body vibration per ISO 2631-1:1997: the vertical frequency weighting Wk, the
//! weighted RMS a_w, VDV, MTVV, crest factor, and the comfort reactions of Annex C.
//!
//! Wk is built from the standard's filter definition (Annex A, Table A.1): band limiting
//! (2-pole Butterworth high pass f1 = 0.4 Hz and low pass f2 = 100 Hz), the
//! acceleration–velocity transition (f3 = f4 = 12.5 Hz, Q4 = 0.63) and the upward step
//! (f5 = 2.37 Hz, Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91). It is applied in the frequency
//! domain (exact magnitude and phase of the analogue filter, no bilinear warping) over a
//! zero-padded FFT, so the weighted signal is the linear, causal filter output.

use std::f64::consts::{FRAC_1_SQRT_2, PI};

use num_complex::Complex64;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::spectra::rms;

/// The Wk frequency weighting H(j2πf) (dimensionless).
pub fn wk(f: f64) -> Complex64 {
    let s = Complex64::new(0.0, 2.0 * PI * f);
    let w = |f: f64| 2.0 * PI * f;
    let (w1, w2, w3, w4, w5, w6) = (w(0.4), w(100.0), w(12.5), w(12.5), w(2.37), w(3.35));
    let (q1, q4, q5, q6) = (FRAC_1_SQRT_2, 0.63, 0.91, 0.91);
    let hh = s * s / (s * s + s * w1 / q1 + w1 * w1);
    let hl = w2 * w2 / (s * s + s * w2 / q1 + w2 * w2);
    let ht = (1.0 + s / w3) / (1.0 + s / (q4 * w4) + s * s / (w4 * w4));
    let hs = (1.0 + s / (q5 * w5) + s * s / (w5 * w5)) / (1.0 + s / (q6 * w6) + s * s / (w6 * w6))
        * (w5 * w5 / (w6 * w6));
    hh * hl * ht * hs
}

/// Applies Wk to an acceleration record `acc` (m/s²) sampled at `fs` (Hz).
pub fn weight(acc: &[f64], fs: f64) -> Result<Vec<f64>> {
    if acc.len() < 2 || !(fs > 0.0) {
        return Err(Error::InvalidInput(format!(
            "comfort needs at least 2 samples and fs > 0 (got {} samples, fs = {fs})",
            acc.len()
        )));
    }
    if let Some(i) = acc.iter().position(|v| !v.is_finite()) {
        return Err(Error::InvalidInput(format!(
            "acceleration sample {i} is not finite"
        )));
    }
    let n = (2 * acc.len()).next_power_of_two();
    let mut buf: Vec<Complex64> = acc.iter().map(|&v| Complex64::new(v, 0.0)).collect();
    buf.resize(n, Complex64::new(0.0, 0.0));
    let mut planner = rustfft::FftPlanner::<f64>::new();
    planner.plan_fft_forward(n).process(&mut buf);
    for (k, b) in buf.iter_mut().enumerate() {
        let kk = if k <= n / 2 {
            k as f64
        } else {
            k as f64 - n as f64
        };
        let f = kk * fs / n as f64;
        let h = if kk >= 0.0 { wk(f) } else { wk(-f).conj() };
        *b *= h / n as f64;
    }
    planner.plan_fft_inverse(n).process(&mut buf);
    Ok(buf[..acc.len()].iter().map(|c| c.re).collect())
}

/// Vertical acceleration (m/s²) of the hull at `x` m ahead of the centre of mass:
/// z̈_b + x·θ̈ (small angles).
pub fn point_acceleration(body_acc: &[f64], pitch_acc: &[f64], x: f64) -> Vec<f64> {
    body_acc
        .iter()
        .zip(pitch_acc)
        .map(|(a, p)| a + x * p)
        .collect()
}

/// ISO 2631-1 figures of one acceleration record.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comfort {
    /// Frequency-weighted RMS a_w (m/s²).
    pub a_w: f64,
    /// Vibration dose value (∫a_w⁴ dt)^(1/4) (m/s^1.75).
    pub vdv: f64,
    /// Maximum transient vibration value: the largest 1 s running RMS (m/s²).
    pub mtvv: f64,
    /// Peak |a_w| / a_w.
    pub crest_factor: f64,
    /// MTVV / a_w (the standard's basic method suffices while below 1.5).
    pub mtvv_ratio: f64,
    /// VDV / (a_w·T^(1/4)) (the standard's basic method suffices while below 1.75).
    pub vdv_ratio: f64,
    /// Annex C reaction, e.g. "a little uncomfortable".
    pub reaction: String,
}

/// The comfort reactions of ISO 2631-1 Annex C for a weighted RMS (m/s²); the standard's
/// ranges overlap, and so may the answer ("a / b").
pub fn reaction(a_w: f64) -> String {
    const BANDS: [(f64, f64, &str); 6] = [
        (0.0, 0.315, "not uncomfortable"),
        (0.315, 0.63, "a little uncomfortable"),
        (0.5, 1.0, "fairly uncomfortable"),
        (0.8, 1.6, "uncomfortable"),
        (1.25, 2.5, "very uncomfortable"),
        (2.0, f64::INFINITY, "extremely uncomfortable"),
    ];
    BANDS
        .iter()
        .filter(|(lo, hi, _)| a_w >= *lo && a_w < *hi)
        .map(|b| b.2)
        .collect::<Vec<_>>()
        .join(" / ")
}

/// Evaluates a vertical acceleration record (m/s²) at `fs` Hz.
pub fn evaluate(acc: &[f64], fs: f64) -> Result<Comfort> {
    let aw = weight(acc, fs)?;
    let dt = 1.0 / fs;
    let a_w = rms(&aw);
    let vdv = (aw.iter().map(|v| v.powi(4)).sum::<f64>() * dt).powf(0.25);
    let win = (fs.round() as usize).clamp(1, aw.len());
    let mut sum: f64 = aw[..win].iter().map(|v| v * v).sum();
    let mut best = sum;
    for i in win..aw.len() {
        sum += aw[i] * aw[i] - aw[i - win] * aw[i - win];
        best = best.max(sum);
    }
    let mtvv = (best.max(0.0) / win as f64).sqrt();
    let peak = aw.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
    let duration = aw.len() as f64 * dt;
    let ratio = |x: f64| if a_w > 0.0 { x / a_w } else { 0.0 };
    Ok(Comfort {
        a_w,
        vdv,
        mtvv,
        crest_factor: ratio(peak),
        mtvv_ratio: ratio(mtvv),
        vdv_ratio: ratio(vdv / duration.powf(0.25)),
        reaction: reaction(a_w),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ISO 2631-1:1997 Table 3, Wk factors (×1000) at the 1/3-octave centres.
    const TABLE3: [(f64, f64); 22] = [
        (1.0, 482.0),
        (1.25, 484.0),
        (1.6, 494.0),
        (2.0, 531.0),
        (2.5, 631.0),
        (3.15, 804.0),
        (4.0, 967.0),
        (5.0, 1039.0),
        (6.3, 1054.0),
        (8.0, 1036.0),
        (10.0, 988.0),
        (12.5, 902.0),
        (16.0, 768.0),
        (20.0, 636.0),
        (25.0, 513.0),
        (31.5, 405.0),
        (40.0, 314.0),
        (50.0, 246.0),
        (63.0, 186.0),
        (80.0, 132.0),
        (100.0, 88.7),
        (0.5, 418.0),
    ];

    #[test]
    fn wk_matches_the_standards_table() {
        for (f, w) in TABLE3 {
            // The standard tabulates |Wk| at the nominal centre frequencies, to 3 digits.
            let got = wk(f).norm() * 1000.0;
            assert!((got / w - 1.0).abs() < 0.005, "{f} Hz: {got:.1} vs {w}");
        }
    }

    #[test]
    fn weighting_a_sine_scales_it_by_wk() {
        let fs = 400.0;
        let f = 5.0;
        let x: Vec<f64> = (0..40_000)
            .map(|i| (2.0 * PI * f * i as f64 / fs).sin())
            .collect();
        let y = weight(&x, fs).unwrap();
        let steady = &y[8000..32000];
        let ratio = rms(steady) / FRAC_1_SQRT_2;
        assert!(
            (ratio - wk(f).norm()).abs() < 2e-3,
            "{ratio} vs {}",
            wk(f).norm()
        );
    }

    #[test]
    fn dose_values_of_a_steady_sine() {
        // For a steady weighted sine, a_w = A/√2, VDV = A·(3T/8)^(1/4), crest factor √2.
        let fs = 400.0;
        let f = 6.3;
        let gain = wk(f).norm();
        let x: Vec<f64> = (0..80_000)
            .map(|i| (2.0 * PI * f * i as f64 / fs).sin() / gain)
            .collect();
        let c = evaluate(&x, fs).unwrap();
        assert!((c.a_w - FRAC_1_SQRT_2).abs() < 0.01, "{}", c.a_w);
        let vdv = (3.0 * 200.0 / 8.0f64).powf(0.25);
        assert!((c.vdv / vdv - 1.0).abs() < 0.01, "{} vs {vdv}", c.vdv);
        assert!((c.crest_factor - 2f64.sqrt()).abs() < 0.05);
        assert!((c.mtvv / c.a_w - 1.0).abs() < 0.05);
    }

    #[test]
    fn annex_c_reactions() {
        assert_eq!(reaction(0.2), "not uncomfortable");
        assert_eq!(
            reaction(0.55),
            "a little uncomfortable / fairly uncomfortable"
        );
        assert_eq!(reaction(3.0), "extremely uncomfortable");
    }
}
