//! Real ride-test data in: a logger-style twin (logger names and units, a seat
//! accelerometer with gravity, speed varying ±20 %, the course as z(x) at an unknown
//! start, 1 kHz, a 2 s dropout) must diagnose as the same truth written in the ideal
//! layout does, and its start on the course must be found.

use std::sync::Arc;

use frw_core::channels::Columns;
use frw_core::road::Profile;
use frw_core::scenario::Scenario;
use frw_core::wheel::Contact;
use frw_diagnosis::diagnose::inputs::ErrorSource;
use frw_diagnosis::diagnose::measured::MeasuredRun;
use frw_diagnosis::diagnose::verdict::VerdictKind;
use frw_diagnosis::diagnose::{Diagnosis, Options, diagnose};
use frw_diagnosis::measurement::{RawRun, RunPrep, Series, diagnose_measurement};
use frw_diagnosis::twin::logger::{LoggerCase, make_logger_case};
use frw_diagnosis::twin::{Hidden, TwinOptions};

fn nominal() -> Scenario {
    let mut s = Scenario::default();
    s.wheel.contact = Some(Contact::Bilateral);
    s
}

/// The logger run as a measurement description's reader would hand it over.
fn raw(run: &Columns, case: &LoggerCase) -> RawRun {
    let col = |n: &str| run.columns[run.names.iter().position(|c| c == n).unwrap()].clone();
    let t = col("TIME");
    let mut series: Vec<Series> = case
        .spec
        .sensors
        .iter()
        .map(|s| Series {
            t: t.clone(),
            v: col(s.column.as_deref().unwrap()),
        })
        .collect();
    series.push(Series {
        t: t.clone(),
        v: col("VEH_SPEED"),
    });
    RawRun {
        file: "logger.csv".into(),
        series,
    }
}

fn both(hidden: &str, seed: u64) -> (Diagnosis, Diagnosis, Vec<RunPrep>, LoggerCase) {
    let opt = TwinOptions {
        duration: 40.0,
        ..TwinOptions::default()
    };
    let (_, case) =
        make_logger_case(&nominal(), Hidden::parse(hidden).unwrap(), seed, &opt, "c").unwrap();
    let [a, b] = &case.ideal;
    let fit = MeasuredRun::new("fit.csv", &a.names, &a.columns, None).unwrap();
    let hold = MeasuredRun::new("holdout.csv", &b.names, &b.columns, None).unwrap();
    let opts = Options::default();
    let ideal = diagnose(&nominal(), fit, Some(hold), &opts).unwrap();
    let mut case = case;
    if std::env::var("EXP_GIVEN").is_ok() {
        case.spec.align.method = frw_diagnosis::measurement::AlignMethod::Given;
        for (r, s) in case.spec.runs.iter_mut().zip(case.starts) {
            r.start = Some(s);
        }
    }
    let course = Profile::from_samples(&case.course.0, &case.course.1).unwrap();
    let raws: Vec<RawRun> = case.runs.iter().map(|r| raw(r, &case)).collect();
    let md = diagnose_measurement(&case.spec, &nominal(), Arc::new(course), &raws, &opts).unwrap();
    (ideal, md.diagnosis, md.runs, case)
}

/// A start found within this many seconds of travel of the truth leaves a time shift
/// that varies along the run by under 0.1 ms (speed ±20 %).
const START_TOLERANCE_S: f64 = 5e-4;

#[test]
fn a_logger_twin_with_a_hidden_effect_diagnoses_as_its_ideal_layout() {
    let (ideal, log, prep, case) = both("damper_asymmetry", 3);
    for (r, truth) in prep.iter().zip(case.starts) {
        assert!(
            (r.start - truth).abs() < START_TOLERANCE_S * r.speed[0],
            "start {} m vs the truth's {truth} m",
            r.start
        );
        assert!(r.correlation.unwrap() > 0.8, "{r:?}");
    }
    assert_eq!(ideal.verdict.kind, log.verdict.kind, "{:?}", log.verdict);
    assert_eq!(ideal.verdict.effects, log.verdict.effects);
    let (a, b) = (ideal.shrink.chosen_cost, log.shrink.chosen_cost);
    // no worse than the ideal layout. It may be better: its road is the surveyed course,
    // read to 0.45 of the rate at the slowest speed, where the ideal layout's road_1 is
    // known to 0.4 of it; with the model's outputs anti-aliased the texture between
    // reaches the fit (held-out cost 0.0018 against 0.0025; both were 0.0027–0.0029
    // with point samples)
    assert!(b < 1.10 * a, "held-out cost {b} (logger) vs {a} (ideal)");
    // the fit run's dropout is found and the stretch after it left out, said so
    assert_eq!(prep[0].dropouts.len(), 1, "{:?}", prep[0]);
    assert_eq!(prep[0].segments.len(), 1, "{:?}", prep[0]);
    assert!(prep[0].notes[0].contains("shorter than"), "{:?}", prep[0]);
    assert!(log.holds_on_every_run, "{:?}", log.runs);
}

#[test]
fn a_logger_twin_without_an_effect_says_none_as_its_ideal_layout() {
    let (ideal, log, prep, case) = both("none", 5);
    for (r, truth) in prep.iter().zip(case.starts) {
        assert!(
            (r.start - truth).abs() < START_TOLERANCE_S * r.speed[0],
            "start {} m vs the truth's {truth} m",
            r.start
        );
    }
    assert_eq!(ideal.verdict.kind, log.verdict.kind, "{:?}", log.verdict);
    assert!(log.verdict.effects.is_empty(), "{:?}", log.verdict);
    // both at the measurement's noise: recalibration leaves under 0.5 % of the variance
    assert!(
        log.shrink.chosen_cost < 0.005,
        "{:?}",
        log.shrink.chosen_cost
    );
}

#[test]
fn a_described_course_noise_reaches_every_run_as_its_wheels_meet_it_and_none_stays_none() {
    let opt = TwinOptions {
        duration: 30.0,
        ..TwinOptions::default()
    };
    let (_, mut case) = make_logger_case(&nominal(), Hidden::None, 5, &opt, "c").unwrap();
    // a profilometer of 0.2 mm noise (the course is in m); the course itself is exact,
    // so its Wiener estimate loses true content, which the floor then carries
    case.spec.course.noise = Some(2e-4);
    let course = Profile::from_samples(&case.course.0, &case.course.1).unwrap();
    let dx = course.dx();
    let raws: Vec<RawRun> = case.runs.iter().map(|r| raw(r, &case)).collect();
    let md = diagnose_measurement(
        &case.spec,
        &nominal(),
        Arc::new(course),
        &raws,
        &Options::default(),
    )
    .unwrap();
    let d = md.diagnosis;
    assert!(!d.inputs.is_empty());
    // every segment of every run (a dropout splits one), at a speed the runs drove
    let lo = md
        .runs
        .iter()
        .map(|r| r.speed[1])
        .fold(f64::INFINITY, f64::min);
    let hi = md.runs.iter().map(|r| r.speed[2]).fold(0.0, f64::max);
    for row in &d.inputs {
        let e = row.road_error.expect("described");
        assert_eq!(e.source, ErrorSource::Description);
        assert!((e.rms - 2e-4).abs() < 1e-12, "{}", e.rms);
        // in time at the segment's mean speed: the course's samples per metre times it
        let v = e.fs * dx;
        assert!(v > lo && v < hi, "{v} m/s against {lo}-{hi} m/s");
    }
    assert_eq!(d.verdict.kind, VerdictKind::None, "{:?}", d.verdict);
}

#[test]
fn a_wrong_course_or_a_slow_channel_is_refused_with_its_value() {
    let opt = TwinOptions {
        duration: 30.0,
        ..TwinOptions::default()
    };
    let (_, case) = make_logger_case(&nominal(), Hidden::None, 7, &opt, "c").unwrap();
    let raws: Vec<RawRun> = case.runs.iter().map(|r| raw(r, &case)).collect();
    // another road than the one driven: the best correlation is weak, and said
    let mut other = nominal();
    other.road.seed = 999;
    let wrong = other
        .road
        .spec()
        .synthesize(case.course.0.last().unwrap() + 1.0)
        .unwrap();
    let e = diagnose_measurement(
        &case.spec,
        &nominal(),
        Arc::new(wrong),
        &raws,
        &Options::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("correlates only") && e.contains("min_correlation"),
        "{e}"
    );
    // one channel logged at 50 Hz cannot carry a 50 Hz band
    let course = Arc::new(Profile::from_samples(&case.course.0, &case.course.1).unwrap());
    let mut slow = raws.clone();
    for r in &mut slow {
        let s = &mut r.series[1];
        s.t = s.t.iter().step_by(20).copied().collect();
        s.v = s.v.iter().step_by(20).copied().collect();
    }
    let opts = Options {
        f_high: Some(50.0),
        ..Options::default()
    };
    let e = diagnose_measurement(&case.spec, &nominal(), course, &slow, &opts)
        .unwrap_err()
        .to_string();
    assert!(e.contains("sampled at 50.0 Hz, too slow"), "{e}");
}
