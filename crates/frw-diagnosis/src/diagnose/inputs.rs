//! The measured road's own error, estimated from the road channel itself, and what the
//! diagnosis does with it.
//!
//! A road channel is a measurement like any other: a profilometer or a height sensor has
//! noise, and point samples of a road fold its texture beyond their Nyquist wavenumber
//! back into the band. The model drives over the channel as if it were the road, so the
//! vehicle's response to that error lands in every channel's residual at once, where it
//! reads as a shared residual, as a missing mechanism's does; and an input with error in
//! it biases a least-squares fit of the stiffnesses low (the attenuation of
//! errors-in-variables).
//!
//! A road's temporal spectrum falls as S(f) = A·f^−w (ISO 8608's G(n) ∝ n^−w seen at a
//! speed v: S(f) = G(f/v)/v), and an error that is independent of it, white noise or
//! folded texture, flattens it where the road has fallen below the error. [`estimate`]
//! fits `A·f^−w + N` to the channel's Welch PSD (relative least squares, w on a grid,
//! (A, N) in closed form) between [`FIT_LOW`] and 0.45 of its rate. Where the flat part
//! carries at least [`DETECT_SHARE`] of the upper quarter of the channel's band, the
//! error is taken as found. The diagnosis then drives the model over the channel's
//! Wiener estimate `S/(S+N)` ([`wiener`]), E[road | channel] under that spectrum: the
//! regression-calibration form of errors-in-variables, under which the fit of a linear
//! response to the estimate is unbiased. What the estimate still misses is an error of
//! spectrum `S·N/(S+N)` ([`RoadError::error_psd`]), independent of the estimate, and the
//! floor the residual tests judge against carries the model's response to draws of it
//! ([`crate::diagnose::texture::floor`]).

use num_complex::Complex64;
use serde::Serialize;

use frw_core::spectra::welch;

/// Lowest frequency (Hz) of the spectrum fit: below it a measured road's spectrum may
/// leave the power law (the ISO 8608 range starts at 0.011 cycles/m, and a course's
/// longest waves are often filtered out).
pub const FIT_LOW: f64 = 1.0;

/// Highest frequency of the fit, as a share of the channel's rate: the last bins before
/// Nyquist carry a Welch window's leakage.
pub const FIT_HIGH: f64 = 0.45;

/// Least share of the upper quarter of the band (0.25–0.45 of the rate) the flat part
/// must carry for the error to count as found: below it the channel is taken as exact.
pub const DETECT_SHARE: f64 = 0.1;

/// Welch segment of the fit (s): 16 segments in a 60-s run at half overlap.
const SEGMENT: f64 = 8.0;

/// Where a road error's estimate came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorSource {
    /// The road channel's own spectrum, where it stops following the road's slope.
    Spectrum,
    /// The measurement description's `noise` (the course's or the road channel's), the
    /// road's level and slope fitted to the spectrum with that noise held.
    Description,
}

/// A road channel's spectrum as a road and an error independent of it: S(f) = A·f^−w
/// for the road and a flat N for the error (noise and folded texture), one-sided, in
/// time at the channel's rate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RoadError {
    /// The road's PSD at 1 Hz, A (m²/Hz).
    pub level: f64,
    /// Its slope w (S ∝ f^−w): ISO 8608's waviness.
    pub waviness: f64,
    /// The error's flat PSD N (m²/Hz, one-sided).
    pub noise: f64,
    /// The channel's rate (Hz).
    pub fs: f64,
    /// The error's rms over the channel's band, √(N·fs/2) (m).
    pub rms: f64,
    /// Where the estimate came from.
    pub source: ErrorSource,
}

impl RoadError {
    /// The road's PSD at `f` (Hz, m²/Hz).
    pub fn signal(&self, f: f64) -> f64 {
        self.level * f.max(1e-3).powf(-self.waviness)
    }

    /// The Wiener gain S/(S+N) at `f`.
    pub fn gain(&self, f: f64) -> f64 {
        let s = self.signal(f);
        s / (s + self.noise)
    }

    /// The PSD of what the Wiener estimate still misses, S·N/(S+N), at `f` (m²/Hz).
    pub fn error_psd(&self, f: f64) -> f64 {
        self.gain(f) * self.noise
    }

    /// This error, estimated on a profile sampled in space (`fs` samples per metre,
    /// PSDs per cycle/m, [`estimate`] on a course), as a road channel in time at speed
    /// `v` (m/s) would show it: S(f) = G(f/v)/v, so the level becomes A·v^(w−1), the
    /// noise N/v and the rate fs·v; the rms is the same.
    pub fn at_speed(&self, v: f64) -> RoadError {
        RoadError {
            level: self.level * v.powf(self.waviness - 1.0),
            noise: self.noise / v,
            fs: self.fs * v,
            ..*self
        }
    }
}

/// The error of road channel `z` sampled at `fs` (Hz), if its spectrum shows one
/// (module doc). `None` for a channel too short to fit, or whose spectrum follows the
/// road's slope to the top of its band.
pub fn estimate(z: &[f64], fs: f64) -> Option<RoadError> {
    let (e, f) = fitted(z, fs, None)?;
    let top: Vec<f64> = f
        .iter()
        .filter(|fi| **fi >= 0.25 * fs)
        .map(|fi| 1.0 - e.gain(*fi))
        .collect();
    let share = top.iter().sum::<f64>() / top.len().max(1) as f64;
    (e.noise > 0.0 && share >= DETECT_SHARE).then_some(e)
}

/// The error of road channel `z` sampled at `fs` (Hz) whose noise is known (a
/// measurement description's `noise`): white, `rms` (m) over the channel's band, N =
/// 2·rms²/fs, the road's level and slope fitted to the spectrum with N held. `None` for
/// a channel too short to fit.
pub fn described(z: &[f64], fs: f64, rms: f64) -> Option<RoadError> {
    fitted(z, fs, Some(2.0 * rms * rms / fs)).map(|(e, _)| RoadError {
        source: ErrorSource::Description,
        ..e
    })
}

/// `A·f^−w + N` fitted to the Welch PSD of `z` (module doc), N held at `noise` where
/// given, and the frequencies it was fitted at.
fn fitted(z: &[f64], fs: f64, noise: Option<f64>) -> Option<(RoadError, Vec<f64>)> {
    let seg = ((SEGMENT * fs).round() as usize).min(z.len() / 4);
    if seg < 64 {
        return None;
    }
    let psd = welch(z, fs, seg).ok()?;
    let (f, p): (Vec<f64>, Vec<f64>) = psd
        .f
        .iter()
        .zip(&psd.p)
        .filter(|(f, p)| **f >= FIT_LOW && **f <= FIT_HIGH * fs && **p > 0.0)
        .map(|(f, p)| (*f, *p))
        .unzip();
    if f.len() < 16 {
        return None;
    }
    // relative least squares, Σ ((A g + N − P)/d)² with g = f^−w, linear in (A, N) for
    // each w; d is P at first, then the fitted model (a Welch estimate in the
    // denominator would bias the fit low by its own scatter)
    let fit = |w: f64, d: &[f64]| -> (f64, f64, f64) {
        let (mut saa, mut san, mut snn, mut sa, mut sn) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for ((fi, pi), di) in f.iter().zip(&p).zip(d) {
            let a = fi.powf(-w) / di;
            let n = 1.0 / di;
            let y = pi / di;
            saa += a * a;
            san += a * n;
            snn += n * n;
            sa += a * y;
            sn += n * y;
        }
        let (big_a, big_n) = match noise {
            Some(held) => ((sa - held * san) / saa, held),
            None => {
                let det = saa * snn - san * san;
                let (a, n) = ((sa * snn - sn * san) / det, (saa * sn - san * sa) / det);
                if n > 0.0 && a > 0.0 {
                    (a, n)
                } else {
                    (sa / saa, 0.0)
                }
            }
        };
        let cost = f
            .iter()
            .zip(&p)
            .zip(d)
            .map(|((fi, pi), di)| ((big_a * fi.powf(-w) + big_n - pi) / di).powi(2))
            .sum();
        (big_a, big_n, cost)
    };
    let mut d = p.clone();
    let (mut best_w, mut best) = (0.0, (0.0, 0.0, f64::INFINITY));
    for _ in 0..3 {
        best = (0.0, 0.0, f64::INFINITY);
        for k in 0..=225 {
            let w = 0.5 + 0.02 * k as f64;
            let r = fit(w, &d);
            if r.2 < best.2 {
                (best_w, best) = (w, r);
            }
        }
        d = f
            .iter()
            .map(|fi| best.0 * fi.powf(-best_w) + best.1)
            .collect();
    }
    let (level, noise, _) = best;
    let e = RoadError {
        level,
        waviness: best_w,
        noise,
        fs,
        rms: (noise * 0.5 * fs).sqrt(),
        source: ErrorSource::Spectrum,
    };
    (level > 0.0).then_some((e, f))
}

/// The Wiener estimate of the road under channel `z` with error `e` (module doc): the
/// line between the end values taken out, the rest filtered by S/(S+N) over the whole
/// record (zero phase), the line put back.
pub fn wiener(z: &[f64], e: &RoadError) -> Vec<f64> {
    let n = z.len();
    if n < 2 {
        return z.to_vec();
    }
    let (a, b) = (z[0], z[n - 1]);
    let line = |k: usize| a + (b - a) * k as f64 / (n - 1) as f64;
    let mut spec: Vec<Complex64> = z
        .iter()
        .enumerate()
        .map(|(k, v)| Complex64::new(v - line(k), 0.0))
        .collect();
    let mut planner = rustfft::FftPlanner::<f64>::new();
    planner.plan_fft_forward(n).process(&mut spec);
    let df = e.fs / n as f64;
    for (k, c) in spec.iter_mut().enumerate() {
        let j = k.min(n - k);
        if j > 0 {
            *c *= e.gain(j as f64 * df);
        }
    }
    planner.plan_fft_inverse(n).process(&mut spec);
    spec.iter()
        .enumerate()
        .map(|(k, c)| c.re / n as f64 + line(k))
        .collect()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha20Rng;
    use rand_distr::{Distribution, StandardNormal};

    /// A road of temporal PSD A·f^−w (random-phase bins with Gaussian amplitudes) at `fs`
    /// for `secs` s, and white noise of rms `sigma` on it.
    pub(crate) fn road(
        a: f64,
        w: f64,
        fs: f64,
        secs: f64,
        sigma: f64,
        seed: u64,
    ) -> (Vec<f64>, Vec<f64>) {
        let n = (fs * secs) as usize;
        let mut rng = ChaCha20Rng::seed_from_u64(seed);
        let df = fs / n as f64;
        let mut spec = vec![Complex64::new(0.0, 0.0); n];
        for k in 1..n.div_ceil(2) {
            let f = k as f64 * df;
            let amp = (a * f.powf(-w) * df / 4.0).sqrt() * n as f64;
            let re: f64 = StandardNormal.sample(&mut rng);
            let im: f64 = StandardNormal.sample(&mut rng);
            spec[k] = Complex64::new(amp * re, amp * im);
            spec[n - k] = spec[k].conj();
        }
        rustfft::FftPlanner::<f64>::new()
            .plan_fft_inverse(n)
            .process(&mut spec);
        let clean: Vec<f64> = spec.iter().map(|c| c.re / n as f64).collect();
        let noisy = clean
            .iter()
            .map(|v| {
                let e: f64 = StandardNormal.sample(&mut rng);
                v + sigma * e
            })
            .collect::<Vec<f64>>();
        (clean, noisy)
    }

    #[test]
    fn the_noise_and_slope_of_a_road_channel_are_recovered_from_its_spectrum() {
        for (sigma, w, fs) in [(3e-4, 2.0, 200.0), (1e-4, 2.4, 1000.0), (5e-4, 1.8, 100.0)] {
            let (_, noisy) = road(1e-5, w, fs, 60.0, sigma, 7);
            let e = estimate(&noisy, fs).expect("a noise floor this high is found");
            assert!(
                (e.rms / sigma - 1.0).abs() < 0.15,
                "rms {} against {sigma}",
                e.rms
            );
            assert!(
                (e.waviness - w).abs() < 0.15,
                "waviness {} against {w}",
                e.waviness
            );
        }
    }

    #[test]
    fn a_described_noise_is_held_and_the_road_fitted_around_it() {
        let (sigma, w, fs) = (3e-4, 2.2, 200.0);
        let (_, noisy) = road(1e-5, w, fs, 60.0, sigma, 9);
        let e = described(&noisy, fs, sigma).expect("fitted");
        assert_eq!(e.source, ErrorSource::Description);
        assert!((e.rms - sigma).abs() < 1e-15, "{}", e.rms);
        assert!((e.noise - 2.0 * sigma * sigma / fs).abs() < 1e-18);
        // the road's slope and level, fitted around the noise held, are the truth's
        assert!((e.waviness - w).abs() < 0.15, "waviness {}", e.waviness);
        assert!((e.level / 1e-5 - 1.0).abs() < 0.25, "level {}", e.level);
        // a description overrides the spectrum: twice the noise is taken as given
        let twice = described(&noisy, fs, 2.0 * sigma).expect("fitted");
        assert!((twice.rms - 2.0 * sigma).abs() < 1e-15);
    }

    #[test]
    fn an_error_in_space_reads_in_time_as_the_speed_maps_it() {
        // a course's error at 40 samples per metre, G(n) = A n^-w + N
        let e = RoadError {
            level: 3e-6,
            waviness: 2.3,
            noise: 4e-9,
            fs: 40.0,
            rms: (4e-9f64 * 20.0).sqrt(),
            source: ErrorSource::Spectrum,
        };
        let v = 12.5;
        let t = e.at_speed(v);
        for f in [0.5, 3.0, 40.0, 200.0] {
            // S(f) = G(f/v)/v, for the road and for the error the estimate misses
            assert!((t.signal(f) / (e.signal(f / v) / v) - 1.0).abs() < 1e-12);
            assert!((t.error_psd(f) / (e.error_psd(f / v) / v) - 1.0).abs() < 1e-12);
        }
        assert!((t.fs - 500.0).abs() < 1e-12);
        assert!((t.rms - (t.noise * 0.5 * t.fs).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn a_clean_road_channel_is_taken_as_exact() {
        let (clean, _) = road(1e-5, 2.0, 200.0, 60.0, 0.0, 3);
        assert_eq!(estimate(&clean, 200.0), None);
    }

    #[test]
    fn the_wiener_estimate_is_nearer_the_road_than_the_channel_and_misses_what_its_error_psd_says()
    {
        let (fs, sigma) = (500.0, 3e-4);
        let (clean, noisy) = road(1e-6, 2.0, fs, 60.0, sigma, 11);
        let e = estimate(&noisy, fs).expect("found");
        let est = wiener(&noisy, &e);
        let ms = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64;
        let raw_err: Vec<f64> = noisy.iter().zip(&clean).map(|(a, b)| a - b).collect();
        let est_err: Vec<f64> = est.iter().zip(&clean).map(|(a, b)| a - b).collect();
        assert!(
            ms(&est_err) < 0.5 * ms(&raw_err),
            "{} against {}",
            ms(&est_err),
            ms(&raw_err)
        );
        // the estimate's error has the variance ∫ S·N/(S+N) df
        let df = 0.01;
        let predicted: f64 = (1..(0.5 * fs / df) as usize)
            .map(|k| e.error_psd(k as f64 * df) * df)
            .sum();
        let ratio = ms(&est_err) / predicted;
        assert!(
            (0.7..1.4).contains(&ratio),
            "measured over predicted error {ratio}"
        );
    }
}
