//! The diagnosis, checked blind on `frw twin` cases with fixed seeds: it is given the
//! measured-like columns only, and its answer is compared with the hidden truth.

use frw_core::diagnose::{Diagnosis, Options, diagnose, measured::MeasuredRun};
use frw_core::scenario::Scenario;
use frw_core::twin::{Answer, Hidden, TwinOptions, make_case};
use frw_core::wheel::Contact;

fn nominal() -> Scenario {
    let mut s = Scenario::default();
    s.wheel.contact = Some(Contact::Bilateral);
    s
}

fn case(hidden: &str, seed: u64) -> (Answer, Diagnosis) {
    let opt = TwinOptions {
        duration: 30.0,
        ..TwinOptions::default()
    };
    let (answer, [a, b]) =
        make_case(&nominal(), Hidden::parse(hidden).unwrap(), seed, &opt).unwrap();
    let fit = MeasuredRun::new("fit.csv", &a.names, &a.columns, None).unwrap();
    let hold = MeasuredRun::new("holdout.csv", &b.names, &b.columns, None).unwrap();
    let d = diagnose(&nominal(), fit, Some(hold), &Options::default()).unwrap();
    (answer, d)
}

fn param(d: &Diagnosis, key: &str) -> f64 {
    d.params.iter().find(|p| p.key == key).unwrap().value
}

#[test]
fn a_hidden_bump_stop_is_named_its_travel_recovered_and_the_gap_closed() {
    let (ans, d) = case("bump_stop", 11);
    assert_eq!(d.verdict.kind, "effect", "{:?}", d.verdict);
    assert_eq!(d.verdict.effects, ["bump_stop"]);
    assert!(d.verdict.confidence >= 0.9, "{:?}", d.verdict);
    let travel = ans.magnitude[0].1;
    let fitted = param(&d, "effects.bump_stop.compression");
    // the exact structure is fitted: only the ±5 % base errors and 2 % noise blur it
    assert!((fitted / travel - 1.0).abs() < 0.02, "{fitted} vs {travel}");
    // held-out gap shrinks nearly all the way
    assert!(d.shrink.total_fraction > 0.95, "{:?}", d.shrink);
    // sensor delays are found apart from the physics (within 5 % of a 5 ms sample)
    for s in &d.sensors {
        let truth = ans.sensors.iter().find(|t| t.0 == s.channel).unwrap();
        assert!(
            (s.delay - truth.1).abs() < 2.5e-4,
            "{}: {} vs {}",
            s.channel,
            s.delay,
            truth.1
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
fn no_structural_effect_is_claimed_when_none_is_hidden() {
    let (_, d) = case("none", 12);
    assert_eq!(d.verdict.kind, "none", "{:?}", d.verdict);
    assert!(d.verdict.effects.is_empty());
    assert!(d.corrected.effects.is_none());
}

#[test]
fn a_hull_bending_mode_is_not_blamed_on_a_library_effect() {
    let (_, d) = case("hull_bending", 13);
    assert!(
        d.verdict.kind == "unexplained" || d.verdict.low_confidence,
        "{:?}",
        d.verdict
    );
    // and the gap map points at the hull accelerometer
    let top = &d.gap_holdout.top_cells[0];
    assert_eq!(top.channel, "body_acc", "{:?}", d.gap_holdout.top_cells);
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
