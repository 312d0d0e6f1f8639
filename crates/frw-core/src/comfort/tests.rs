//! Tests of `comfort`.

use super::*;
use crate::spectra::rms;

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
    let c = evaluate(&x, fs, PowerFilter::Exact).unwrap();
    assert!((c.a_w - FRAC_1_SQRT_2).abs() < 0.01, "{}", c.a_w);
    let vdv = (3.0 * 200.0 / 8.0f64).powf(0.25);
    assert!((c.vdv / vdv - 1.0).abs() < 0.01, "{} vs {vdv}", c.vdv);
    assert!((c.crest_factor - 2f64.sqrt()).abs() < 0.05);
    assert!((c.mtvv / c.a_w - 1.0).abs() < 0.05);
}

#[test]
fn streaming_meter_equals_the_batch_evaluation_and_block_boundaries_do_not_matter() {
    let fs = 200.0;
    let x: Vec<f64> = (0..30_011)
        .map(|i| ((i as f64) * 0.37).sin() + 0.3 * ((i as f64) * 0.011).cos())
        .collect();
    let batch = evaluate(&x, fs, PowerFilter::Exact).unwrap();
    let mut m = Meter::new(fs, PowerFilter::Exact).unwrap();
    x.iter().for_each(|&a| m.push(a));
    assert_eq!(m.finish().unwrap(), batch);
    // The FIR equals direct convolution with its taps: compare a short record.
    let y = weight(&x[..9000], fs).unwrap();
    let f = AnalogFir::new(Response::Wk, fs).unwrap();
    let mut h = f.design.spectrum.clone();
    rustfft::FftPlanner::<f64>::new()
        .plan_fft_inverse(h.len())
        .process(&mut h);
    let taps: Vec<f64> = h[..f.design.taps].iter().map(|c| c.re).collect();
    for n in [0, 1, 100, 4095, 4096, 4097, 8999] {
        let direct: f64 = (0..=n.min(f.design.taps - 1))
            .map(|k| taps[k] * x[n - k])
            .sum();
        assert!(
            (direct - y[n]).abs() < 1e-9,
            "n = {n}: {direct} vs {}",
            y[n]
        );
    }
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

/// K(f) = |H(j2πf)|² and P of a 1 m/s² rms sine, from the definition's test figures (`docs/ride-criteria.md`).
const SPEC: [(f64, f64, f64); 7] = [
    (1.0, 0.007754, 0.0835),
    (2.0, 0.038153, 0.4107),
    (4.0, 0.196167, 2.1115),
    (5.0, 0.195930, 2.1090),
    (8.0, 0.079138, 0.8518),
    (10.0, 0.049350, 0.5312),
    (20.0, 0.012656, 0.1362),
];

/// P of a sine of RMS `rms` (m/s²) at `f` Hz, `secs` long at `fs`, the first 5 s
/// dropped (the filter's start-up), plus `offset`, through `filter`.
fn sine_power_by(filter: PowerFilter, f: f64, fs: f64, rms: f64, offset: f64, secs: f64) -> f64 {
    let mut p = AbsorbedPower::new(fs, filter).unwrap();
    let n = (secs * fs) as usize;
    let skip = (5.0 * fs) as usize;
    let mut y = Vec::with_capacity(n);
    for i in 0..n {
        let t = i as f64 / fs;
        p.push(
            offset + rms * 2f64.sqrt() * (2.0 * PI * f * t).sin(),
            &mut |v| y.push(v),
        );
    }
    p.finish(&mut |v| y.push(v));
    assert_eq!(y.len(), n, "one output per input");
    y[skip..].iter().map(|v| v * v).sum::<f64>() / (n - skip) as f64
}

/// [`sine_power_by`] through the default, exact filter.
fn sine_power(f: f64, fs: f64, rms: f64, offset: f64, secs: f64) -> f64 {
    sine_power_by(PowerFilter::Exact, f, fs, rms, offset, secs)
}

#[test]
fn absorbed_power_matches_the_spec_table() {
    for (f, k, p) in SPEC {
        let kf = absorbed_power_h(f).norm_sqr();
        assert!((kf / k - 1.0).abs() < 5e-4, "K({f}) = {kf}, table {k}");
        // P for 1 m/s² rms = K·(3.2808 ft/s²)²
        let pk = kf * FT_PER_M * FT_PER_M;
        assert!((pk / p - 1.0).abs() < 5e-3, "P({f}) = {pk}, table {p}");
        for filter in [PowerFilter::Exact, PowerFilter::Bilinear] {
            let measured = sine_power_by(filter, f, 1000.0, 1.0, 0.0, 60.0);
            assert!(
                (measured / p - 1.0).abs() < 5e-3,
                "{filter:?} P({f}) = {measured}, table {p}"
            );
        }
    }
    // the spec's worked figure, of Chrono's bilinear filter: 2.1116 W at 4 Hz, 1 kHz,
    // 60 s, first 5 s dropped
    let chrono = sine_power_by(PowerFilter::Bilinear, 4.0, 1000.0, 1.0, 0.0, 60.0);
    assert!((chrono - 2.1116).abs() < 2e-4, "{chrono}");
}

#[test]
fn the_exact_filter_keeps_k_within_half_a_percent_from_1_to_20_hz_at_every_rate() {
    // K(f) of the definition, read off steady sines of 1 m/s² rms: P = K·(ft per m)²
    for fs in [250.0, 500.0, 1000.0] {
        for f in [1.0, 2.0, 3.15, 4.46, 6.3, 8.0, 12.5, 16.0, 20.0] {
            let want = absorbed_power_h(f).norm_sqr() * FT_PER_M * FT_PER_M;
            let got = sine_power(f, fs, 1.0, 0.0, 40.0);
            assert!(
                (got / want - 1.0).abs() < 5e-3,
                "{fs} Hz, {f} Hz: {got} W vs K(f) {want} W"
            );
        }
    }
    // the check sees Chrono's warping: −4 % at 20 Hz sampled at 250 Hz
    let want = absorbed_power_h(20.0).norm_sqr() * FT_PER_M * FT_PER_M;
    let chrono = sine_power_by(PowerFilter::Bilinear, 20.0, 250.0, 1.0, 0.0, 40.0);
    assert!(
        chrono / want - 1.0 < -0.03,
        "bilinear at 250 Hz: {chrono} W vs {want} W"
    );
}

#[test]
fn the_discrete_filter_is_the_bilinear_transform_of_h() {
    // |H_d(e^{jωT})|² equals |H(jΩ)|² at the warped Ω = 2·fs·tan(ωT/2)
    let fs = 500.0;
    let p = Tustin::new(fs);
    for f in [0.5, 3.0, 4.46, 12.0, 40.0] {
        let z = Complex64::from_polar(1.0, -2.0 * PI * f / fs);
        let (mut num, mut den, mut zk) = (
            Complex64::new(0.0, 0.0),
            Complex64::new(0.0, 0.0),
            Complex64::new(1.0, 0.0),
        );
        for k in 0..4 {
            num += p.b[k] * zk;
            den += p.a[k] * zk;
            zk *= z;
        }
        let warped = 2.0 * fs * (PI * f / fs).tan() / (2.0 * PI);
        let want = absorbed_power_h(warped).norm_sqr();
        let got = (num / den).norm_sqr();
        assert!((got / want - 1.0).abs() < 1e-9, "{f} Hz: {got} vs {want}");
    }
}

#[test]
fn a_constant_offset_absorbs_no_power() {
    let acc = vec![9.81; 20_000];
    assert_eq!(
        absorbed_power(&acc, 1000.0, PowerFilter::Exact).unwrap(),
        0.0
    );
    // and 1 g under a sine changes nothing
    let with = sine_power(4.0, 1000.0, 1.0, 9.81, 30.0);
    let without = sine_power(4.0, 1000.0, 1.0, 0.0, 30.0);
    assert!((with / without - 1.0).abs() < 1e-9, "{with} vs {without}");
}

#[test]
fn absorbed_power_does_not_depend_on_the_sample_rate_from_250_hz() {
    // a ride-like record: sines from 0.8 to 20 Hz
    let power = |fs: f64| {
        let acc: Vec<f64> = (0..(60.0 * fs) as usize)
            .map(|i| {
                let t = i as f64 / fs;
                [
                    (0.8, 0.6),
                    (1.7, 1.0),
                    (3.1, 0.8),
                    (4.6, 0.7),
                    (7.9, 0.4),
                    (13.0, 0.3),
                    (20.0, 0.2),
                ]
                .iter()
                .map(|(f, a)| a * (2.0 * PI * f * t + f).sin())
                .sum()
            })
            .collect();
        absorbed_power(&acc, fs, PowerFilter::Exact).unwrap()
    };
    let reference = power(4000.0);
    for fs in [250.0, 500.0, 1000.0, 2000.0] {
        let p = power(fs);
        assert!(
            (p / reference - 1.0).abs() < 5e-3,
            "{fs} Hz: {p} W vs {reference} W"
        );
    }
}

#[test]
fn the_shock_filter_is_chronos_two_butterworth_low_passes() {
    // unit DC gain, and the bilinear corners: |H| = 1/sqrt(2) per 4-pole stage at the
    // warped corner f_w = fs/π·atan(π·fc/fs)
    let fs = 2000.0;
    let mut f = ShockFilter::new(fs).unwrap();
    let mut y = 0.0;
    for _ in 0..20_000 {
        y = f.push(G0);
    }
    assert!((y - 1.0).abs() < 1e-9, "{y}");
    for fc in [30.0, 75.0] {
        let mut b = Butterworth::new(4, fs, fc);
        let fw = fs / PI * (PI * fc / fs).atan();
        let (n, mut peak) = (40_000, 0.0f64);
        for k in 0..n {
            let v = b.filter((2.0 * PI * fw * k as f64 / fs).sin());
            if k > n / 2 {
                peak = peak.max(v.abs());
            }
        }
        assert!((peak - FRAC_1_SQRT_2).abs() < 2e-3, "{fc} Hz: {peak}");
    }
    // a 3 g half-sine bump of 50 ms (content below the corner) passes within 10 % (the
    // 4-pole filters overshoot a little), at its crest; one of 5 ms is cut below half
    let bump = |len: f64| -> Vec<f64> {
        (0..4000)
            .map(|k| {
                let t = k as f64 / fs - 0.5;
                if (0.0..len).contains(&t) {
                    3.0 * G0 * (PI * t / len).sin()
                } else {
                    0.0
                }
            })
            .collect()
    };
    let (short, _) = shock_peak(&bump(0.005), fs).unwrap();
    assert!(short < 1.5, "{short}");
    let (peak, at) = shock_peak(&bump(0.05), fs).unwrap();
    assert!((peak / 3.0 - 1.0).abs() < 0.1, "{peak}");
    // at the crest (0.525 s) plus the filters' group delay, about 2.6/ω_c for a 4-pole
    // Butterworth: 14 ms at 30 Hz and 5.5 ms at 75 Hz
    assert!((at as f64 / fs - 0.545).abs() < 0.005, "{at}");
}

#[test]
fn the_wk_design_cache_keeps_a_few_rates() {
    // a sweep over the output rate: more rates than are kept, each asked for twice
    for round in 0..2 {
        for k in 0..FIR_KEPT + 4 {
            let fs = 100.0 + 7.0 * k as f64;
            let d = FirDesign::at(Response::Wk, fs);
            assert!(
                Arc::ptr_eq(&d, &FirDesign::at(Response::Wk, fs)),
                "round {round}, {fs} Hz"
            );
        }
    }
    let kept = FIR_DESIGNS.lock().unwrap().len();
    assert!(kept <= FIR_KEPT, "{kept} designs kept");
}

#[test]
fn the_forward_plan_conjugated_is_rustffts_inverse_bit_for_bit() {
    // WkDesign keeps one plan and takes the inverse as conj(F(conj(x))): at the sizes of
    // 50 Hz to 2 kHz output (and odd sizes, which take other butterflies) that must be
    // what rustfft's inverse plan gives, to the bit
    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = || {
        seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for fs in [50.0, 200.0, 1000.0, 2000.0] {
        let m = 2 * FirDesign::at(Response::Wk, fs).taps;
        for m in [m, 3 * 5 * 7 * 11] {
            let mut planner = rustfft::FftPlanner::<f64>::new();
            let (f, i) = (planner.plan_fft_forward(m), planner.plan_fft_inverse(m));
            let x: Vec<Complex64> = (0..m).map(|_| Complex64::new(next(), next())).collect();
            let mut want = x.clone();
            i.process(&mut want);
            let mut got: Vec<Complex64> = x.iter().map(|c| c.conj()).collect();
            f.process(&mut got);
            for (k, (a, b)) in want.iter().zip(&got).enumerate() {
                assert!(
                    a.re.to_bits() == b.re.to_bits() && a.im.to_bits() == (-b.im).to_bits(),
                    "m = {m}, bin {k}: {a} against conj {b}"
                );
            }
        }
    }
}

#[test]
fn crossing_interpolates() {
    assert_eq!(
        crossing(&[5.0, 10.0, 15.0], &[0.2, 0.4, 0.8], 0.6),
        Crossing::At(12.5)
    );
    assert_eq!(
        crossing(&[5.0, 10.0], &[0.2, 0.4], 1.0),
        Crossing::NotReached
    );
    assert_eq!(
        crossing(&[5.0, 10.0], &[1.2, 1.4], 1.0),
        Crossing::BelowRange
    );
    // ordered as a speed: below the range, at a speed, beyond it
    assert!(Crossing::BelowRange < Crossing::At(3.0) && Crossing::At(3.0) < Crossing::NotReached);
}
