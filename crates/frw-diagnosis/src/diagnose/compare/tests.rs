//! Tests of `compare`.

use super::*;

#[test]
fn a_delayed_sine_lines_up_again() {
    let fs = 200.0;
    let x: Vec<f64> = (0..2000)
        .map(|k| (2.0 * std::f64::consts::PI * 3.0 * k as f64 / fs).sin())
        .collect();
    let tau = 0.0037;
    let y = delayed(&x, tau, fs);
    // y(t) = x(t − tau)
    for k in 100..1900 {
        let t = k as f64 / fs - tau;
        let expect = (2.0 * std::f64::consts::PI * 3.0 * t).sin();
        assert!((y[k] - expect).abs() < 1e-3, "{k}: {} vs {expect}", y[k]);
    }
    let (est, at_bound) = estimate_delay(&y, &x, &(100..1900), fs, Prior::default());
    assert!((est - tau).abs() < 5e-4 && !at_bound, "{est}");
}

#[test]
fn each_physical_group_weighs_the_same() {
    let w = weights(&["body_acc", "load_1", "load_2", "load_3", "load_4", "load_5"]);
    assert_eq!(w, [0.5, 0.1, 0.1, 0.1, 0.1, 0.1]);
    let w = weights(&["pitch_rate", "defl_1", "wheel_acc_1", "dyn_load_2"]);
    assert_eq!(w, [0.25; 4]);
    assert!(
        (weights(&["body_acc", "pitch_rate", "defl_2"])
            .iter()
            .sum::<f64>()
            - 1.0)
            .abs()
            < 1e-15
    );
}

#[test]
fn the_coarse_search_finds_a_long_delay_and_a_flip_but_keeps_a_normal_sensor() {
    // broadband: a sum of incommensurate sines from 0.7 to 31 Hz
    let fs = 200.0;
    let x: Vec<f64> = (0..12000)
        .map(|k| {
            let t = k as f64 / fs;
            [0.7, 1.9, 4.3, 9.1, 17.3, 31.0]
                .iter()
                .enumerate()
                .map(|(j, f)| (2.0 * std::f64::consts::PI * f * t + j as f64).sin())
                .sum()
        })
        .collect();
    let w = 200..11800;
    let far = delayed(&x, 0.137, fs);
    let p = coarse(&far, &x, &w, fs);
    assert!((p.delay - 0.137).abs() < 1e-3 && p.polarity == 1.0, "{p:?}");
    let flipped: Vec<f64> = delayed(&x, 0.003, fs).iter().map(|v| -v).collect();
    let p = coarse(&flipped, &x, &w, fs);
    assert!(
        p.polarity == -1.0 && (p.delay - 0.003).abs() < 1e-3,
        "{p:?}"
    );
    let normal = delayed(&x, 0.004, fs);
    assert_eq!(coarse(&normal, &x, &w, fs), Prior::default());
}

#[test]
fn a_broadband_delay_is_found_exactly_at_any_fraction_of_a_sample() {
    // a wheel accelerometer's kind of signal: sines from 2 to 45 Hz at 200 Hz, whose
    // correlation peak is a few samples wide, where a parabola through three lags is off
    let fs = 200.0;
    let x: Vec<f64> = (0..8000)
        .map(|k| {
            let t = k as f64 / fs;
            [2.1, 5.3, 11.7, 17.9, 26.3, 33.1, 44.7]
                .iter()
                .enumerate()
                .map(|(j, f)| (2.0 * std::f64::consts::PI * f * t + 1.3 * j as f64).sin())
                .sum()
        })
        .collect();
    let w = 200..7800;
    let mut worst_parabola: f64 = 0.0;
    for frac in [0.1, 0.25, 0.4, 0.6, 0.85] {
        let tau = frac / fs;
        let y = delayed(&x, tau, fs);
        let (est, at_bound) = estimate_delay(&y, &x, &w, fs, Prior::default());
        assert!(!at_bound);
        assert!((est - tau).abs() < 2e-6, "{frac}: {est} vs {tau}");
        // the parabola alone, for the record that the refinement is needed
        let c = |lag: isize| -> f64 {
            w.clone()
                .map(|k| y[k] * x[(k as isize - lag) as usize])
                .sum()
        };
        let l = frac.round() as isize;
        let (a, b, d) = (c(l - 1), c(l), c(l + 1));
        let vertex = (l as f64 + 0.5 * (a - d) / (a - 2.0 * b + d)) / fs;
        worst_parabola = worst_parabola.max((vertex - tau).abs());
    }
    assert!(worst_parabola > 2e-5, "{worst_parabola}");
}

#[test]
fn the_half_band_filter_passes_the_band_and_stops_what_would_fold_into_it() {
    // a sine at each frequency (in units of the input rate), halved: its sine and cosine
    // parts at the output (least squares, away from the ends); zero phase passes no
    // cosine. The design's ripple is 1.16e-4 in both bands.
    let n = 4000;
    let gain = |f: f64| {
        let x: Vec<f64> = (0..n)
            .map(|k| (2.0 * std::f64::consts::PI * f * k as f64).sin())
            .collect();
        let y = halved(&x);
        assert_eq!(y.len(), n / 2);
        let (mut ss, mut cc, mut sc, mut ys, mut yc) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (j, v) in y.iter().enumerate().take(n / 2 - 100).skip(100) {
            let ph = 2.0 * std::f64::consts::PI * f * (2 * j) as f64;
            let (s, c) = ph.sin_cos();
            ss += s * s;
            cc += c * c;
            sc += s * c;
            ys += v * s;
            yc += v * c;
        }
        let det = ss * cc - sc * sc;
        let a = (ys * cc - yc * sc) / det;
        let b = (yc * ss - ys * sc) / det;
        (a, b)
    };
    for f in [0.0125, 0.05, 0.1, 0.15, 0.2] {
        let (a, b) = gain(f);
        assert!(
            (a - 1.0).abs() < 1.5e-4 && b.abs() < 1.5e-4,
            "passband {f}: {a} {b}"
        );
    }
    for f in [0.3, 0.35, 0.4, 0.45, 0.49] {
        let (a, b) = gain(f);
        assert!(a.hypot(b) < 1.5e-4, "stopband {f}: {a} {b}");
    }
}

#[test]
fn the_line_is_fitted_over_the_window_alone() {
    // a line through the window, and a start far off it (a simulation's start from rest)
    let fs = 10.0;
    let x: Vec<f64> = (0..200)
        .map(|k| if k < 50 { 5.0 } else { 0.3 + 0.02 * k as f64 })
        .collect();
    let (flat, slope) = detrend_over(&x, fs, &(50..200));
    assert!((slope - 0.2).abs() < 1e-12, "slope {slope} unit/s");
    assert!(flat[50..].iter().all(|v| v.abs() < 1e-12));
    // the whole record's line is taken out before the window too
    assert!((flat[0] - (5.0 - 0.3)).abs() < 1e-12, "{}", flat[0]);
}
