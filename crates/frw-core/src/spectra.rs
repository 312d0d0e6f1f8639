//! Spectral estimates with `scipy.signal`'s conventions and numbers.
//!
//! Welch: periodic Hann window of `nperseg` samples, `nperseg/2` overlap, constant (mean)
//! detrend per segment, one-sided density scaling `1/(fs·Σw²)` with every bin but DC (and
//! Nyquist for even `nperseg`) doubled, mean over segments. A PSD of a signal in unit U is
//! in U²/Hz (or U²/(cycle/m) when `fs` is in samples per metre).

use std::f64::consts::PI;

use num_complex::Complex64;
use serde::Serialize;

use crate::error::{Error, Result};

/// A real one-sided spectrum: frequencies and densities.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Spectrum {
    /// Frequencies (Hz, or cycles/m).
    pub f: Vec<f64>,
    /// Density (U²/Hz), or coherence (dimensionless).
    pub p: Vec<f64>,
}

/// A complex one-sided spectrum (cross-spectral density, frequency response).
#[derive(Debug, Clone, PartialEq)]
pub struct ComplexSpectrum {
    /// Frequencies (Hz).
    pub f: Vec<f64>,
    /// Complex values.
    pub p: Vec<Complex64>,
}

fn check(x: &[f64], y: &[f64], fs: f64, nperseg: usize) -> Result<()> {
    if !(fs.is_finite() && fs > 0.0) {
        return Err(Error::InvalidInput(format!(
            "sample rate fs = {fs} must be finite and > 0"
        )));
    }
    if x.len() != y.len() {
        return Err(Error::InvalidInput(format!(
            "signals differ in length: {} and {}",
            x.len(),
            y.len()
        )));
    }
    if nperseg < 2 {
        return Err(Error::InvalidInput(format!(
            "nperseg = {nperseg}: a segment needs at least 2 samples"
        )));
    }
    if nperseg > x.len() {
        return Err(Error::InvalidInput(format!(
            "nperseg = {nperseg} exceeds the signal length {}: use a shorter segment or a longer record",
            x.len()
        )));
    }
    if let Some(i) = x.iter().chain(y).position(|v| !v.is_finite()) {
        return Err(Error::InvalidInput(format!(
            "sample {} is not finite",
            i % x.len()
        )));
    }
    Ok(())
}

/// The periodic Hann window (`scipy.signal.get_window("hann", n)`).
pub(crate) fn hann(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / n as f64).cos())
        .collect()
}

fn cross_spectral(
    x: &[f64],
    y: &[f64],
    fs: f64,
    nperseg: usize,
    same: bool,
) -> Result<ComplexSpectrum> {
    check(x, y, fs, nperseg)?;
    let noverlap = nperseg / 2;
    let step = nperseg - noverlap;
    let nseg = (x.len() - noverlap) / step;
    let win = hann(nperseg);
    let scale = 1.0 / (fs * win.iter().map(|w| w * w).sum::<f64>());
    let nf = nperseg / 2 + 1;
    let fft = rustfft::FftPlanner::<f64>::new().plan_fft_forward(nperseg);
    let mut acc = vec![Complex64::new(0.0, 0.0); nf];
    let mut bx = vec![Complex64::new(0.0, 0.0); nperseg];
    let mut by = bx.clone();
    // kept across segments: `process` would allocate a fresh one for every segment
    let mut scratch = vec![Complex64::new(0.0, 0.0); fft.get_inplace_scratch_len()];
    let load = |buf: &mut [Complex64], s: &[f64]| {
        let mean = s.iter().sum::<f64>() / s.len() as f64;
        for ((b, v), w) in buf.iter_mut().zip(s).zip(&win) {
            *b = Complex64::new((v - mean) * w, 0.0);
        }
    };
    for k in 0..nseg {
        let r = k * step..k * step + nperseg;
        load(&mut bx, &x[r.clone()]);
        fft.process_with_scratch(&mut bx, &mut scratch);
        if same {
            for (a, b) in acc.iter_mut().zip(&bx) {
                *a += b.norm_sqr();
            }
        } else {
            load(&mut by, &y[r]);
            fft.process_with_scratch(&mut by, &mut scratch);
            for ((a, b), c) in acc.iter_mut().zip(&bx).zip(&by) {
                *a += b.conj() * c;
            }
        }
    }
    let last_doubled = if nperseg.is_multiple_of(2) {
        nf - 1
    } else {
        nf
    };
    for (k, a) in acc.iter_mut().enumerate() {
        *a *= scale / nseg as f64;
        if k >= 1 && k < last_doubled {
            *a *= 2.0;
        }
    }
    let f = (0..nf).map(|k| k as f64 * fs / nperseg as f64).collect();
    Ok(ComplexSpectrum { f, p: acc })
}

/// Welch power spectral density of `x` sampled at `fs`.
pub fn welch(x: &[f64], fs: f64, nperseg: usize) -> Result<Spectrum> {
    let c = cross_spectral(x, x, fs, nperseg, true)?;
    Ok(Spectrum {
        f: c.f,
        p: c.p.into_iter().map(|v| v.re).collect(),
    })
}

/// Cross-spectral density P_xy = E[conj(X)·Y] (as `scipy.signal.csd(x, y)`).
pub fn csd(x: &[f64], y: &[f64], fs: f64, nperseg: usize) -> Result<ComplexSpectrum> {
    cross_spectral(x, y, fs, nperseg, false)
}

/// Magnitude-squared coherence |P_xy|²/(P_xx·P_yy), between 0 and 1.
pub fn coherence(x: &[f64], y: &[f64], fs: f64, nperseg: usize) -> Result<Spectrum> {
    let pxx = welch(x, fs, nperseg)?;
    let pyy = welch(y, fs, nperseg)?;
    let pxy = csd(x, y, fs, nperseg)?;
    let p = pxy
        .p
        .iter()
        .zip(pxx.p.iter().zip(&pyy.p))
        .map(|(c, (a, b))| {
            if *a > 0.0 && *b > 0.0 {
                c.norm_sqr() / (a * b)
            } else {
                0.0
            }
        })
        .collect();
    Ok(Spectrum { f: pxx.f, p })
}

/// H1 frequency-response estimate from input x to output y: P_xy / P_xx.
pub fn frf_h1(x: &[f64], y: &[f64], fs: f64, nperseg: usize) -> Result<ComplexSpectrum> {
    let pxx = welch(x, fs, nperseg)?;
    let pxy = csd(x, y, fs, nperseg)?;
    let p = pxy
        .p
        .iter()
        .zip(&pxx.p)
        .map(|(c, a)| {
            if *a > 0.0 {
                c / a
            } else {
                Complex64::new(0.0, 0.0)
            }
        })
        .collect();
    Ok(ComplexSpectrum { f: pxy.f, p })
}

/// One 1/3-octave band (base-10 centres f_c = 10^(k/10), edges f_c·10^(∓1/20)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Band {
    /// Exact centre frequency.
    pub center: f64,
    /// Lower edge.
    pub lower: f64,
    /// Upper edge.
    pub upper: f64,
    /// Mean-square content of the band: ∫ PSD df over it (U²).
    pub power: f64,
    /// 10·log10(power) in dB re 1 U² (−inf for an empty band).
    pub level_db: f64,
}

/// Integrates a one-sided PSD on a uniform frequency grid over the 1/3-octave bands whose
/// nominal centres lie in [fmin, fmax] (so `50.0` includes the band centred on 10^1.7 =
/// 50.12). Each bin counts for ±df/2 around its frequency, split
/// between bands in proportion to overlap.
pub fn band_levels(f: &[f64], p: &[f64], fmin: f64, fmax: f64) -> Vec<Band> {
    if f.len() < 2 || !(fmin > 0.0) || !(fmax >= fmin) {
        return vec![];
    }
    let df = f[1] - f[0];
    let k0 = (10.0 * fmin.log10()).round() as i32;
    let k1 = (10.0 * fmax.log10()).round() as i32;
    (k0..=k1)
        .map(|k| {
            let center = 10f64.powf(k as f64 / 10.0);
            let (lower, upper) = (center * 10f64.powf(-0.05), center * 10f64.powf(0.05));
            let power: f64 = f
                .iter()
                .zip(p)
                .map(|(&fi, &pi)| {
                    let overlap = (fi + df / 2.0).min(upper) - (fi - df / 2.0).max(lower);
                    if overlap > 0.0 { pi * overlap } else { 0.0 }
                })
                .sum();
            Band {
                center,
                lower,
                upper,
                power,
                level_db: 10.0 * power.log10(),
            }
        })
        .collect()
}

/// The nominal (preferred-number) label of a 1/3-octave band centre, as IEC 61260 and
/// ISO 266 print it: 0.5, 0.63, 0.8, 1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8, 10, …
pub fn nominal_center(center: f64) -> f64 {
    const M: [f64; 10] = [1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0];
    let k = (10.0 * center.log10()).round() as i32;
    let (dec, idx) = (k.div_euclid(10), k.rem_euclid(10) as usize);
    M[idx] * 10f64.powi(dec)
}

/// A spectral peak.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Peak {
    /// Bin index.
    pub index: usize,
    /// Frequency.
    pub f: f64,
    /// Value at the peak.
    pub value: f64,
    /// Prominence in dB: how far the peak stands above the higher of its two bases
    /// (the lowest points between it and the nearest higher sample on either side).
    pub prominence_db: f64,
}

/// Local maxima of a positive spectrum whose prominence (computed on 10·log10 of the
/// values, as `scipy.signal.peak_prominences` does on linear data) is at least
/// `min_prominence_db`, sorted by frequency.
pub fn find_peaks(f: &[f64], p: &[f64], min_prominence_db: f64) -> Vec<Peak> {
    let db: Vec<f64> = p.iter().map(|v| 10.0 * v.max(1e-300).log10()).collect();
    let n = db.len();
    let mut out = vec![];
    for i in 1..n.saturating_sub(1) {
        if !(db[i] > db[i - 1] && db[i] >= db[i + 1]) {
            continue;
        }
        let base = |range: &mut dyn Iterator<Item = usize>| {
            let mut lo = db[i];
            for j in range {
                if db[j] > db[i] {
                    break;
                }
                lo = lo.min(db[j]);
            }
            lo
        };
        let left = base(&mut (0..i).rev());
        let right = base(&mut (i + 1..n));
        let prominence_db = db[i] - left.max(right);
        if prominence_db >= min_prominence_db {
            out.push(Peak {
                index: i,
                f: f[i],
                value: p[i],
                prominence_db,
            });
        }
    }
    out
}

/// Root mean square of a signal.
pub fn rms(x: &[f64]) -> f64 {
    if x.is_empty() {
        0.0
    } else {
        (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise(n: usize, seed: u64) -> Vec<f64> {
        use rand::{RngExt, SeedableRng};
        let mut r = rand_chacha::ChaCha20Rng::seed_from_u64(seed);
        (0..n).map(|_| r.random::<f64>() - 0.5).collect()
    }

    #[test]
    fn parseval_white_noise_integrates_to_variance() {
        let x = noise(1 << 16, 3);
        let w = welch(&x, 100.0, 512).unwrap();
        let df = w.f[1] - w.f[0];
        let total: f64 = w.p.iter().sum::<f64>() * df;
        let var = rms(&x).powi(2);
        assert!((total / var - 1.0).abs() < 0.02, "{total} vs {var}");
    }

    #[test]
    fn nominal_centres_are_the_preferred_numbers() {
        let c: Vec<f64> = (-3..=17)
            .map(|k| nominal_center(10f64.powf(k as f64 / 10.0)))
            .collect();
        let expect = [
            0.5, 0.63, 0.8, 1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0, 10.0, 12.5, 16.0,
            20.0, 25.0, 31.5, 40.0, 50.0,
        ];
        for (a, b) in c.iter().zip(expect) {
            assert!((a - b).abs() < 1e-9 * b, "{a} vs {b}");
        }
    }

    #[test]
    fn sine_amplitude_is_recovered() {
        let fs = 64.0;
        let n = noise(8192, 9);
        let x: Vec<f64> = (0..8192)
            .map(|i| 2.0 * (2.0 * PI * 4.0 * i as f64 / fs).sin() + 0.01 * n[i])
            .collect();
        let w = welch(&x, fs, 256).unwrap();
        let df = w.f[1] - w.f[0];
        let i = w.f.iter().position(|&f| (f - 4.0).abs() < 1e-9).unwrap();
        let power: f64 = w.p[i - 2..=i + 2].iter().sum::<f64>() * df;
        assert!((power - 2.0).abs() < 0.01, "{power}");
        let peaks = find_peaks(&w.f, &w.p, 20.0);
        assert_eq!(peaks.len(), 1);
        assert_eq!(peaks[0].f, 4.0);
    }

    #[test]
    fn coherence_and_h1_of_a_known_gain() {
        let x = noise(20_000, 5);
        let y: Vec<f64> = x.iter().map(|v| -3.0 * v).collect();
        let c = coherence(&x, &y, 10.0, 128).unwrap();
        assert!(c.p[1..].iter().all(|v| (v - 1.0).abs() < 1e-9));
        let h = frf_h1(&x, &y, 10.0, 128).unwrap();
        assert!(
            h.p[1..]
                .iter()
                .all(|v| (v - Complex64::new(-3.0, 0.0)).norm() < 1e-9)
        );
    }

    #[test]
    fn bands_partition_the_spectrum() {
        let f: Vec<f64> = (0..2000).map(|k| k as f64 * 0.05).collect();
        let p = vec![1.0; f.len()];
        let b = band_levels(&f, &p, 1.0, 50.0);
        assert_eq!(b.len(), 18);
        assert!((b[0].center - 1.0).abs() < 1e-12 && (b[17].center - 50.118723).abs() < 1e-5);
        for band in &b {
            assert!((band.power - (band.upper - band.lower)).abs() < 1e-9);
        }
    }

    #[test]
    fn bad_arguments_are_refused() {
        let x = noise(100, 1);
        assert!(welch(&x, 1.0, 200).is_err());
        assert!(welch(&x, 0.0, 20).is_err());
        assert!(csd(&x, &x[..50], 1.0, 20).is_err());
        let mut y = x.clone();
        y[3] = f64::NAN;
        assert!(welch(&y, 1.0, 20).is_err());
    }
}
