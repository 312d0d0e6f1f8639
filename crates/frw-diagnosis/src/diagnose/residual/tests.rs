//! The residual tests on records whose truth is known: coloured noise alone, and noise
//! with a line, a sign-of-rate force or a burst added.

use rand::SeedableRng;
use rand_chacha::ChaCha20Rng;
use rand_distr::{Distribution, StandardNormal};

use super::drift::drift;
use super::lines::{chi2_over_nu_quantile, probit, spectral_lines, strict_line_at};
use super::state::state_dependence;

/// White noise through a first-order low-pass at `fc` Hz: coloured sensor noise.
fn coloured(n: usize, fs: f64, fc: f64, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha20Rng::seed_from_u64(seed);
    let a = (-2.0 * std::f64::consts::PI * fc / fs).exp();
    let mut y = 0.0;
    (0..n)
        .map(|_| {
            let e: f64 = StandardNormal.sample(&mut rng);
            y = a * y + (1.0 - a) * e;
            y
        })
        .collect()
}

#[test]
fn chi2_quantile_matches_tables() {
    // χ²_10 upper 1 % point 23.209; χ²_20 upper 0.1 % point 45.315
    assert!((10.0 * chi2_over_nu_quantile(10.0, 0.01) - 23.209).abs() < 0.15);
    assert!((20.0 * chi2_over_nu_quantile(20.0, 0.001) - 45.315).abs() < 0.3);
    assert!((probit(0.975) - 1.959964).abs() < 1e-6);
}

#[test]
fn a_line_in_coloured_noise_is_found_and_noise_alone_is_not() {
    let (fs, n) = (200.0, 12_000);
    let band = (0.45, 56.0);
    let mut false_alarms = 0;
    for seed in 0..40 {
        let x = coloured(n, fs, 20.0, seed);
        false_alarms += usize::from(!spectral_lines(&x, fs, band).is_empty());
    }
    // family-wise 0.1 %: none in 40 null records
    assert_eq!(false_alarms, 0);
    let x = coloured(n, fs, 20.0, 99);
    let sd = (x.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
    let y: Vec<f64> = x
        .iter()
        .enumerate()
        .map(|(k, v)| v + 0.5 * sd * (2.0 * std::f64::consts::PI * 44.0 * k as f64 / fs).sin())
        .collect();
    let lines = spectral_lines(&y, fs, band);
    assert!(!lines.is_empty());
    assert!((lines[0].frequency - 44.0).abs() < 0.2, "{lines:?}");
    // a sine of amplitude 0.5 sd carries 0.125/(1 + 0.125) of the variance
    assert!((lines[0].share - 0.111).abs() < 0.03, "{lines:?}");
}

#[test]
fn a_sign_of_rate_force_is_found_and_independent_noise_is_not() {
    let (fs, n) = (200.0, 12_000);
    let v: Vec<f64> = coloured(n, fs, 2.0, 7);
    let noise = coloured(n, fs, 20.0, 8);
    let sd = |x: &[f64]| (x.iter().map(|a| a * a).sum::<f64>() / x.len() as f64).sqrt();
    let (sv, sn) = (sd(&v), sd(&noise));
    let vars: Vec<(&str, &[f64])> = vec![("defl_2 rate", &v)];
    assert!(state_dependence(&noise, &vars).is_none());
    let r: Vec<f64> = noise
        .iter()
        .zip(&v)
        .map(|(e, x)| e / sn + 0.6 * (x / (0.1 * sv)).tanh())
        .collect();
    let found = state_dependence(&r, &vars).expect("a friction-like residual");
    assert_eq!(found.moment, "mean");
    assert!(found.condition.contains("steps"), "{found:?}");
}

#[test]
fn a_burst_is_nonstationary_and_stationary_noise_is_not() {
    let (fs, n) = (200.0, 12_000);
    let level = coloured(n, fs, 5.0, 77);
    for seed in 0..20 {
        assert!(drift(&coloured(n, fs, 20.0, 100 + seed), &level, fs, 0.0).is_none());
    }
    // a stuck-like burst: one stretch (of eight) at three times the amplitude
    let mut x = coloured(n, fs, 20.0, 3);
    for v in &mut x[4500..6000] {
        *v *= 3.0;
    }
    let d = drift(&x, &level, fs, 0.0).expect("a burst");
    assert!(d.loudest == [22.5, 30.0], "{d:?}");
    // twice the amplitude (4x the mean square) is below DRIFT_RATIO
    let mut y = coloured(n, fs, 20.0, 3);
    for v in &mut y[4500..6000] {
        *v *= 2.0;
    }
    assert!(drift(&y, &level, fs, 0.0).is_none());
    // the same burst where the response is three times as large too (a gain error over
    // a rougher stretch) follows the level: no drift
    let mut loud = level.clone();
    for v in &mut loud[4500..6000] {
        *v *= 3.0;
    }
    assert!(drift(&x, &loud, fs, 0.0).is_none());
}

#[test]
fn a_line_just_past_the_usual_rate_fails_the_one_run_rate_and_a_clear_one_passes() {
    // noise piled at low frequency (a 1 Hz first-order low-pass, 60 s at 100 Hz) with a
    // 2.1 Hz tone: at 0.4 sd it stands 3.1× over its background, a line at the
    // family-wise 0.1 % but not at the stricter rate a line one run alone shows must
    // pass; at 0.6 sd (6.7×) it passes both
    let (fs, n) = (100.0, 6_000);
    let band = (0.45, 31.5);
    let x = coloured(n, fs, 1.0, 5);
    let sd = (x.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
    let tone = |a: f64| -> Vec<f64> {
        x.iter()
            .enumerate()
            .map(|(k, v)| v + a * sd * (2.0 * std::f64::consts::PI * 2.1 * k as f64 / fs).sin())
            .collect()
    };
    for (a, strict) in [(0.4, false), (0.6, true)] {
        let y = tone(a);
        let found = spectral_lines(&y, fs, band);
        assert!(
            found.len() == 1 && (found[0].frequency - 2.1).abs() < 0.1,
            "{a}: {found:?}"
        );
        assert_eq!(
            strict_line_at(&y, fs, band, found[0].frequency),
            strict,
            "{a}: {found:?}"
        );
    }
}
