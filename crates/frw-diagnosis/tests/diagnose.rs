//! The diagnosis, checked blind on `frw twin` cases with fixed seeds: it is given the
//! measured-like columns only, and its answer is compared with the hidden truth. Each of
//! the four failures of the blind trial on an independent generator (issue 12) is pinned
//! by a case of its kind.

use frw_core::channels::Columns;
use frw_core::scenario::Scenario;
use frw_core::wheel::Contact;
use frw_diagnosis::diagnose::compare::delayed;
use frw_diagnosis::diagnose::fit::MAX_ITERATIONS;
use frw_diagnosis::diagnose::{
    Diagnosis, OUTSIDE, Options, VerdictKind, diagnose, diagnose_again, diagnose_runs,
    measured::MeasuredRun,
};
use frw_diagnosis::twin::{Answer, Hidden, RECORDABLE, TwinOptions, make_case};

fn nominal() -> Scenario {
    let mut s = Scenario::default();
    s.wheel.contact = Some(Contact::Bilateral);
    s
}

/// A 30 s twin case with options `opt`, its runs edited by `edit`, diagnosed under
/// `dopt`.
fn case_full(
    hidden: &str,
    seed: u64,
    opt: TwinOptions,
    edit: impl Fn(&mut Columns),
    dopt: &Options,
) -> (Answer, Diagnosis) {
    let opt = TwinOptions {
        duration: 30.0,
        ..opt
    };
    let (answer, [mut a, mut b]) =
        make_case(&nominal(), Hidden::parse(hidden).unwrap(), seed, &opt).unwrap();
    edit(&mut a);
    edit(&mut b);
    let fit = MeasuredRun::new("fit.csv", &a.names, &a.columns, None).unwrap();
    let hold = MeasuredRun::new("holdout.csv", &b.names, &b.columns, None).unwrap();
    (answer, diagnose(&nominal(), fit, Some(hold), dopt).unwrap())
}

fn case_with(
    hidden: &str,
    seed: u64,
    opt: TwinOptions,
    edit: impl Fn(&mut Columns),
) -> (Answer, Diagnosis) {
    case_full(hidden, seed, opt, edit, &Options::default())
}

fn case(hidden: &str, seed: u64) -> (Answer, Diagnosis) {
    case_with(hidden, seed, TwinOptions::default(), |_| {})
}

/// Every channel the twin records, loads included (17 response channels).
fn every_channel() -> TwinOptions {
    TwinOptions {
        channels: RECORDABLE.iter().map(|c| c.to_string()).collect(),
        ..TwinOptions::default()
    }
}

fn column<'a>(run: &'a mut Columns, name: &str) -> &'a mut Vec<f64> {
    let k = run.names.iter().position(|n| n == name).unwrap();
    &mut run.columns[k]
}

fn weight(d: &Diagnosis, hypothesis: &str) -> f64 {
    d.verdict
        .weights
        .iter()
        .find(|w| w.hypothesis == hypothesis)
        .map_or(0.0, |w| w.weight)
}

fn param(d: &Diagnosis, key: &str) -> f64 {
    d.params.iter().find(|p| p.key == key).unwrap().value
}

#[test]
fn a_hidden_bump_stop_is_named_its_travel_recovered_and_the_gap_closed() {
    let (ans, d) = case("bump_stop", 11);
    assert_eq!(d.verdict.kind, VerdictKind::Effect, "{:?}", d.verdict);
    assert_eq!(d.verdict.effects, ["bump_stop"]);
    assert!(d.verdict.confidence >= 0.9, "{:?}", d.verdict);
    let travel = ans.magnitude[0].1;
    let fitted = param(&d, "effects.bump_stop.compression");
    // the exact structure is fitted: only the ±5 % base errors and 2 % noise blur it
    assert!((fitted / travel - 1.0).abs() < 0.02, "{fitted} vs {travel}");
    // held-out gap shrinks nearly all the way
    assert!(d.shrink.total_fraction > 0.95, "{:?}", d.shrink);
    // sensor delays are found apart from the physics (within 5 % of a 5 ms sample), each
    // with an interval about it narrower than a sample
    for s in &d.sensors {
        let truth = ans.sensors.iter().find(|t| t.0 == s.channel).unwrap();
        assert!(
            (s.delay - truth.1).abs() < 2.5e-4,
            "{}: {} vs {}",
            s.channel,
            s.delay,
            truth.1
        );
        let [lo, hi] = s.delay_interval;
        assert!(
            lo < s.delay && s.delay < hi && hi - lo < 5e-3,
            "{}: {lo}–{hi}",
            s.channel
        );
        let [glo, ghi] = s.gain_interval;
        assert!(
            glo < s.gain && s.gain < ghi,
            "{}: gain {glo}–{ghi}",
            s.channel
        );
    }
    // the corrected scenario runs and carries the stop
    let stop = d
        .corrected
        .effects
        .bump_stop
        .expect("bump stop in the corrected scenario");
    assert_eq!(stop.compression, fitted);
    d.corrected.validate().unwrap();
}

#[test]
fn a_diagnosis_continued_from_its_own_fits_keeps_them_for_fewer_simulations() {
    let (_, [a, b]) = make_case(
        &nominal(),
        Hidden::parse("damper_asymmetry").unwrap(),
        13,
        &TwinOptions {
            duration: 30.0,
            ..TwinOptions::default()
        },
    )
    .unwrap();
    let fit = MeasuredRun::new("fit.csv", &a.names, &a.columns, None).unwrap();
    let hold = MeasuredRun::new("holdout.csv", &b.names, &b.columns, None).unwrap();
    let opt = Options::default();
    let first = diagnose_runs(&nominal(), vec![fit.clone()], vec![hold.clone()], &opt).unwrap();
    let again = diagnose_again(
        &nominal(),
        vec![fit],
        vec![hold],
        &opt,
        &first.candidates,
        MAX_ITERATIONS,
    )
    .unwrap();
    assert_eq!(
        again.verdict.kind, first.verdict.kind,
        "{:?}",
        again.verdict
    );
    assert_eq!(again.verdict.effects, first.verdict.effects);
    // each fit starts where the first ended, on the same runs: it can only go down
    for row in &again.candidates {
        let before = first
            .candidates
            .iter()
            .find(|r| r.name == row.name)
            .unwrap_or_else(|| panic!("{} was not fitted the first time", row.name));
        assert!(
            row.fit_cost <= before.fit_cost,
            "{}: {} after {}",
            row.name,
            row.fit_cost,
            before.fit_cost
        );
    }
    assert!(
        2 * again.simulations < first.simulations,
        "{} simulations continued, {} the first time",
        again.simulations,
        first.simulations
    );
}

#[test]
fn no_structural_effect_is_claimed_when_none_is_hidden() {
    let (_, d) = case("none", 12);
    assert_eq!(d.verdict.kind, VerdictKind::None, "{:?}", d.verdict);
    assert!(d.verdict.unfit.is_empty() && d.verdict.sensor_faults.is_empty());
    // every channel within its floor: nothing is left for a mechanism outside those compared
    assert_eq!(weight(&d, OUTSIDE), 0.0, "{:?}", d.verdict.weights);
    assert!(weight(&d, "none") > 0.9, "{:?}", d.verdict.weights);
    assert!(d.verdict.effects.is_empty());
    assert!(d.corrected.effects.is_none());
}

#[test]
fn one_run_split_in_time_says_so() {
    let opt = TwinOptions {
        duration: 60.0,
        ..TwinOptions::default()
    };
    let (_, [a, _]) = make_case(
        &nominal(),
        Hidden::parse("track_coupling").unwrap(),
        14,
        &opt,
    )
    .unwrap();
    let fit = MeasuredRun::new("one.csv", &a.names, &a.columns, None).unwrap();
    let d = diagnose(&nominal(), fit, None, &Options::default()).unwrap();
    assert!(d.split);
    assert!(d.windows[0][1] <= d.windows[1][0] + 1e-9, "{:?}", d.windows);
    assert_eq!(d.verdict.effects, ["track_coupling"], "{:?}", d.verdict);
}

#[test]
fn bad_measurements_are_refused_not_guessed() {
    let opt = TwinOptions {
        duration: 30.0,
        ..TwinOptions::default()
    };
    let (_, [mut a, b]) = make_case(&nominal(), Hidden::None, 15, &opt).unwrap();
    // body_acc in g
    let k = a.names.iter().position(|n| n == "body_acc").unwrap();
    for v in &mut a.columns[k] {
        *v /= 9.81;
    }
    let fit = MeasuredRun::new("g.csv", &a.names, &a.columns, None).unwrap();
    let hold = MeasuredRun::new("h.csv", &b.names, &b.columns, None).unwrap();
    let e = diagnose(&nominal(), fit, Some(hold.clone()), &Options::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("body_acc") && e.contains("in g"), "{e}");
    // a deflection in mm: still refused with the bound raised to 25
    let (_, [mut a, _]) = make_case(&nominal(), Hidden::None, 15, &opt).unwrap();
    let k = a.names.iter().position(|n| n == "defl_2").unwrap();
    for v in &mut a.columns[k] {
        *v *= 1000.0;
    }
    let fit = MeasuredRun::new("mm.csv", &a.names, &a.columns, None).unwrap();
    let e = diagnose(&nominal(), fit, Some(hold.clone()), &Options::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("defl_2") && e.contains("times the nominal model's"),
        "{e}"
    );
    // too short for the lowest band
    let short: Vec<Vec<f64>> = b.columns.iter().map(|c| c[..3000].to_vec()).collect();
    let s = MeasuredRun::new("short.csv", &b.names, &short, None).unwrap();
    let e = diagnose(&nominal(), s, Some(hold), &Options::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("short.csv") && e.contains("0.5 Hz band needs 20 s"),
        "{e}"
    );
}

#[test]
fn a_hull_bending_mode_is_not_blamed_on_a_library_effect() {
    let (_, d) = case("hull_bending", 13);
    assert_eq!(d.verdict.kind, VerdictKind::Unexplained, "{:?}", d.verdict);
    // the weights leave the mode to a mechanism outside the hypotheses compared
    assert_eq!(
        d.verdict.weights[0].hypothesis, OUTSIDE,
        "{:?}",
        d.verdict.weights
    );
    let sum: f64 = d.verdict.weights.iter().map(|w| w.weight).sum();
    assert!((sum - 1.0).abs() < 1e-9, "{sum}");
    assert_eq!(
        d.verdict.unfit[0].channel, "body_acc",
        "{:?}",
        d.verdict.unfit
    );
    // and the gap map points at the hull accelerometer
    let top = &d.gap_holdout.top_cells[0];
    assert_eq!(top.channel, "body_acc", "{:?}", d.gap_holdout.top_cells);
}

/// Failure 1 of the blind trial: a hull mode seen by one accelerometer among many
/// channels was called "none" because the road-coherent residual was averaged over every
/// channel. Here the unexplained level is set above that average, so the old rule would
/// say "none"; decided per channel, the hull accelerometer is named, with its band.
#[test]
fn a_hull_mode_on_one_channel_among_seventeen_is_unexplained_not_none() {
    let dopt = Options {
        unexplained: 0.1,
        ..Options::default()
    };
    let (ans, d) = case_full("hull_bending", 21, every_channel(), |_| {}, &dopt);
    let after = &d.gap_holdout.channels;
    assert_eq!(after.len(), 17);
    let mean = after.iter().map(|c| c.coherent_nmse).sum::<f64>() / after.len() as f64;
    assert!(mean < dopt.unexplained, "{mean}");
    assert_eq!(d.verdict.kind, VerdictKind::Unexplained, "{:?}", d.verdict);
    let first = &d.verdict.unfit[0];
    assert_eq!(first.channel, "body_acc", "{:?}", d.verdict.unfit);
    // the bending mode (8-14 Hz drawn) is where the measurement most exceeds the model on
    // that channel. (Not always where the residual's energy peaks: an accelerometer's
    // residual leans to the higher bands, and with body_acc's sensor taken as it is, not
    // as the 0.17 s flipped one the nominal alone suggested, this case's energy peaks two
    // bands above the mode, at 20 Hz, with +16.5 dB at 12.5 Hz against +6.6 dB there.)
    let f = ans.magnitude[0].1;
    let resonance = d
        .gap_holdout
        .bands
        .iter()
        .filter(|b| b.channel == "body_acc" && b.diff_db.is_finite())
        .max_by(|a, b| a.diff_db.total_cmp(&b.diff_db))
        .expect("body_acc has bands");
    assert!(
        resonance.center / f > 0.7 && resonance.center / f < 1.45,
        "band {} Hz ({:+.1} dB), mode {f} Hz",
        resonance.center,
        resonance.diff_db
    );
}

/// Failure 2: a velocity-squared wheel damper, outside the library, was called "none".
/// It must be unexplained with the wheel loads among the channels left unfit, whatever
/// the nearest library form closes.
#[test]
fn a_velocity_squared_wheel_damper_is_unexplained_with_the_loads_named() {
    let (_, d) = case_with("quadratic_wheel_damper", 22, every_channel(), |_| {});
    assert_eq!(d.verdict.kind, VerdictKind::Unexplained, "{:?}", d.verdict);
    assert!(d.verdict.low_confidence);
    let loads = d
        .verdict
        .unfit
        .iter()
        .filter(|u| u.channel.starts_with("load_"))
        .count();
    assert!(loads >= 3, "{:?}", d.verdict.unfit);
}

/// Issue 43's item 6: a gain that drifts along each run (a sensor warming up, +30 % over
/// the run) is a sensor fault with its drift, not a mechanism: every other channel fits.
#[test]
fn a_drifting_gain_is_a_sensor_fault_with_its_drift() {
    let (_, d) = case_with("none", 24, TwinOptions::default(), |run| {
        let n = run.rows() as f64;
        let c = column(run, "defl_2");
        for (k, v) in c.iter_mut().enumerate() {
            *v *= 1.0 + 0.3 * (k as f64 / n - 0.5);
        }
    });
    assert_eq!(d.verdict.kind, VerdictKind::Sensor, "{:?}", d.verdict);
    assert!(d.verdict.effects.is_empty() && d.verdict.unfit.is_empty());
    let f = &d.verdict.sensor_faults;
    assert_eq!(f.len(), 1, "{f:?}");
    assert_eq!(
        (f[0].channel.as_str(), &f[0].faults[..]),
        ("defl_2", &["gain_drift".to_string()][..])
    );
    // over the scored window, most of the run
    let [t0, t1] = d.windows[1];
    let expected = 0.3 * (t1 - t0) / 30.0;
    assert!(
        (f[0].gain_drift / expected - 1.0).abs() < 0.25,
        "{f:?} against {expected}"
    );
    assert!(f[0].nmse_uncorrected > 2.0 * f[0].nmse_corrected, "{f:?}");
}

/// Failure 3: one channel's 20 ms delay and 8 % gain error were fitted at the old
/// ±10 ms bound and the rest blamed on a physical effect. It is a sensor verdict naming
/// the channel, the delay is found (off any bound), and no effect is claimed.
#[test]
fn a_delayed_hull_accelerometer_is_a_sensor_fault_not_physics() {
    let (ans, d) = case_with("none", 23, TwinOptions::default(), |run| {
        let c = column(run, "body_acc");
        *c = delayed(c, 0.020, 200.0).iter().map(|v| 0.92 * v).collect();
    });
    assert_eq!(d.verdict.kind, VerdictKind::Sensor, "{:?}", d.verdict);
    assert!(d.verdict.effects.is_empty());
    let f = &d.verdict.sensor_faults;
    assert_eq!(f.len(), 1, "{f:?}");
    assert_eq!(f[0].channel, "body_acc");
    let truth = ans.sensors.iter().find(|s| s.0 == "body_acc").unwrap();
    assert!(
        (f[0].delay - (truth.1 + 0.020)).abs() < 5e-4,
        "{f:?} {truth:?}"
    );
    assert!((f[0].gain - 0.92 * truth.2).abs() < 0.02, "{f:?}");
    let row = d.sensors.iter().find(|s| s.channel == "body_acc").unwrap();
    assert!(!row.delay_at_bound && !row.gain_at_bound, "{row:?}");
    assert!(f[0].nmse_uncorrected > 10.0 * f[0].nmse_corrected, "{f:?}");
}

/// A delay of 200 ms and a sign flip, each on one channel, are sensor faults too.
#[test]
fn a_long_delay_and_a_flipped_sensor_are_named() {
    let (_, d) = case_with("none", 24, TwinOptions::default(), |run| {
        let c = column(run, "defl_3");
        *c = delayed(c, 0.2, 200.0);
        column(run, "wheel_acc_2").iter_mut().for_each(|v| *v = -*v);
    });
    assert_eq!(d.verdict.kind, VerdictKind::Sensor, "{:?}", d.verdict);
    let mut named: Vec<(String, Vec<String>)> = d
        .verdict
        .sensor_faults
        .iter()
        .map(|f| (f.channel.clone(), f.faults.clone()))
        .collect();
    named.sort();
    assert_eq!(
        named,
        [
            ("defl_3".to_string(), vec!["delay".to_string()]),
            ("wheel_acc_2".to_string(), vec!["polarity".to_string()])
        ]
    );
}

/// Failure 4: the cost grew with the logging rate. Runs logged at 1 kHz are analysed at
/// 200 Hz after an anti-alias resampling, and give the 200 Hz answer.
#[test]
fn a_fast_logger_is_analysed_at_the_band_s_rate() {
    let opt = TwinOptions {
        rate: 1000.0,
        ..TwinOptions::default()
    };
    let (_, d) = case_with("bump_stop", 25, opt, |_| {});
    assert!((d.analysis_rate - 200.0).abs() < 0.1, "{}", d.analysis_rate);
    assert_eq!(d.verdict.kind, VerdictKind::Effect, "{:?}", d.verdict);
    assert_eq!(d.verdict.effects, ["bump_stop"]);
}

/// A slow logger gets the highest band its rate allows, unless one is asked for.
#[test]
fn a_slow_logger_lowers_the_band_and_an_explicit_band_is_refused() {
    let opt = TwinOptions {
        rate: 100.0,
        ..TwinOptions::default()
    };
    let (_, d) = case_with("none", 26, opt.clone(), |_| {});
    // 31.5 Hz: the 40 Hz band's upper edge (44.9 Hz) passes 0.4 of the rate
    assert_eq!(d.band, [0.5, 31.5]);
    assert_eq!(d.verdict.kind, VerdictKind::None, "{:?}", d.verdict);
    let asked = Options {
        f_high: Some(50.0),
        ..Options::default()
    };
    let opt = TwinOptions {
        duration: 30.0,
        ..opt
    };
    let (_, [a, b]) = make_case(&nominal(), Hidden::None, 26, &opt).unwrap();
    let fit = MeasuredRun::new("fit.csv", &a.names, &a.columns, None).unwrap();
    let hold = MeasuredRun::new("holdout.csv", &b.names, &b.columns, None).unwrap();
    let e = diagnose(&nominal(), fit, Some(hold), &asked)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("100.0 Hz, too slow for bands up to 50 Hz"),
        "{e}"
    );
    assert!(!e.contains("--"), "core errors name no CLI flag: {e}");
}

/// Diagnoses a noise-free twin hiding `hidden` with its own truth as the nominal model,
/// and asks every fitted factor to be 1 within 0.3 % (k1 and k2 1.5 %, c_w 8 %).
fn at_its_own_truth(hidden: &str) {
    let opt = TwinOptions {
        duration: 30.0,
        noise: 0.0,
        ..TwinOptions::default()
    };
    let (answer, [a, b]) = make_case(&nominal(), Hidden::parse(hidden).unwrap(), 1, &opt).unwrap();
    let fit = MeasuredRun::new("fit.csv", &a.names, &a.columns, None).unwrap();
    let hold = MeasuredRun::new("holdout.csv", &b.names, &b.columns, None).unwrap();
    let d = diagnose(&answer.truth, fit, Some(hold), &Options::default()).unwrap();
    assert_eq!(
        d.verdict.kind,
        VerdictKind::None,
        "{hidden}: {:?}",
        d.verdict
    );
    for p in &d.params {
        let tol = match p.key.as_str() {
            "wheel.k1" | "wheel.k2" => 0.015,
            "vehicle.wheel_damping" => 0.08,
            _ => 0.003,
        };
        assert!(
            (p.value - 1.0).abs() < tol,
            "{hidden}, {}: {}",
            p.key,
            p.value
        );
    }
}

#[test]
fn a_noise_free_twin_diagnosed_at_its_own_truth_gives_back_the_truth() {
    // the check that found the biases behind the intervals' coverage (docs/diagnosis.md
    // "Intervals"): with no noise and the truth as the nominal model every fitted factor
    // is 1; a parabola's sensor delays, the road's unmeasured texture through the
    // quadratic wheel and a half-cell road rate each moved k1 or the hull's masses and
    // springs by 0.5–4.4 %
    at_its_own_truth("none");
}

#[test]
fn a_switching_damper_is_sampled_as_the_logger_samples_the_run() {
    // A damper whose rebound differs from its compression switches at every zero of the
    // suspension velocity: the kink spreads the wheels' accelerations past the logger's
    // Nyquist frequency, where point samples of the model fold it into the band. On a
    // road its measured profile resolves (0.1 m knots), a noise-free twin at its own truth
    // left 2.0 % NRMSE on the wheel accelerometers with the model's outputs point-sampled
    // (0.5 % for a twin with no effect), and 0.7 % with them anti-aliased.
    let mut sc = nominal();
    sc.road.dx = 0.1;
    let opt = TwinOptions {
        duration: 30.0,
        noise: 0.0,
        ..TwinOptions::default()
    };
    let (answer, [a, b]) =
        make_case(&sc, Hidden::parse("damper_asymmetry").unwrap(), 1, &opt).unwrap();
    let fit = MeasuredRun::new("fit.csv", &a.names, &a.columns, None).unwrap();
    let hold = MeasuredRun::new("holdout.csv", &b.names, &b.columns, None).unwrap();
    let d = diagnose(&answer.truth, fit, Some(hold), &Options::default()).unwrap();
    let wheels: Vec<_> = d
        .gap_fit
        .channels
        .iter()
        .filter(|c| c.channel.starts_with("wheel_acc"))
        .collect();
    assert_eq!(wheels.len(), 5);
    for c in wheels {
        assert!(c.nrmse < 0.012, "{}: {}", c.channel, c.nrmse);
    }
}

#[test]
fn a_contact_patch_twin_diagnosed_at_its_own_truth_gives_back_the_truth() {
    // the patch's road sampled at the synthetic road's own 25 mm knots (and read linearly
    // between them) was low-passed once more: every factor came out 1.9 % low
    at_its_own_truth("contact_patch");
}
