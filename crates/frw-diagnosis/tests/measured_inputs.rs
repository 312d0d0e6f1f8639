//! The inputs are measured too: a road channel with its own noise, and a logger with its
//! own anti-alias filter. Fixed-seed `frw twin` nulls are edited the way a ride test
//! measures them, and each must still be called none, with the input's error found and
//! used, not read as a mechanism.

use frw_core::antialias::AntiAlias;
use frw_core::channels::Columns;
use frw_core::road::RoadClass;
use frw_core::scenario::Scenario;
use frw_core::wheel::Contact;
use frw_diagnosis::diagnose::inputs::ErrorSource;
use frw_diagnosis::diagnose::{Diagnosis, Options, VerdictKind, diagnose, measured::MeasuredRun};
use frw_diagnosis::twin::{Hidden, TwinOptions, make_case};
use rand::SeedableRng;
use rand_chacha::ChaCha20Rng;
use rand_distr::{Distribution, StandardNormal};

fn nominal() -> Scenario {
    let mut s = Scenario::default();
    s.wheel.contact = Some(Contact::Bilateral);
    s
}

/// A 30 s null twin on a class-C road at `rate` (Hz), its columns edited by `edit`, as
/// measured runs.
fn runs(seed: u64, rate: f64, edit: impl Fn(&mut Columns, u64)) -> (MeasuredRun, MeasuredRun) {
    let opt = TwinOptions {
        duration: 30.0,
        rate,
        class: RoadClass::C,
        ..TwinOptions::default()
    };
    let (_, [mut a, mut b]) =
        make_case(&nominal(), Hidden::parse("none").unwrap(), seed, &opt).unwrap();
    edit(&mut a, 1);
    edit(&mut b, 2);
    (
        MeasuredRun::new("fit.csv", &a.names, &a.columns, None).unwrap(),
        MeasuredRun::new("holdout.csv", &b.names, &b.columns, None).unwrap(),
    )
}

fn column<'a>(run: &'a mut Columns, name: &str) -> &'a mut Vec<f64> {
    let k = run.names.iter().position(|n| n == name).unwrap();
    &mut run.columns[k]
}

/// White noise of rms `sigma` (m) on the road channel.
fn noisy_road(sigma: f64) -> impl Fn(&mut Columns, u64) {
    move |c, seed| {
        let mut rng = ChaCha20Rng::seed_from_u64(seed);
        for v in column(c, "road_1").iter_mut() {
            let e: f64 = StandardNormal.sample(&mut rng);
            *v += sigma * e;
        }
    }
}

fn wheel_floor(d: &Diagnosis) -> f64 {
    d.verdict
        .residual_tests
        .iter()
        .filter(|r| r.channel.starts_with("wheel_acc"))
        .map(|r| r.floor_texture)
        .sum()
}

#[test]
fn a_noisy_road_channel_is_found_from_its_spectrum_and_its_error_counted_in_the_floor() {
    let sigma = 1e-3;
    let (fit, hold) = runs(31, 200.0, noisy_road(sigma));
    let d = diagnose(&nominal(), fit, Some(hold), &Options::default()).unwrap();
    for i in &d.inputs {
        let e = i.road_error.expect("the road channel's noise is found");
        assert_eq!(e.source, ErrorSource::Spectrum);
        assert!(
            (e.rms / sigma - 1.0).abs() < 0.3,
            "{}: {} m rms found against {sigma}",
            i.run,
            e.rms
        );
    }
    assert_eq!(d.verdict.kind, VerdictKind::None, "{}", d.verdict.message);
    // the same twin with an exact road channel: nothing found, and a lower floor
    let (fit, hold) = runs(31, 200.0, |_, _| {});
    let clean = diagnose(&nominal(), fit, Some(hold), &Options::default()).unwrap();
    assert!(clean.inputs.iter().all(|i| i.road_error.is_none()));
    assert!(
        wheel_floor(&d) > 2.0 * wheel_floor(&clean),
        "the wheels' input floor {} against {} with an exact road",
        wheel_floor(&d),
        wheel_floor(&clean)
    );
}

#[test]
fn a_described_analog_logger_filter_is_applied_to_the_model_and_reported() {
    // an 8th-order Butterworth at 30 Hz on every response channel of a twin taken at
    // 400 Hz, then every other sample: a 200 Hz logger's point samples behind its analog
    // filter (the description says what the logger did)
    let filter = AntiAlias::Butterworth {
        order: 8,
        corner: 30.0,
    };
    let through = |c: &mut Columns, _| {
        let sos = filter.sections(400.0).expect("analog");
        for (name, col) in c.names.iter().zip(c.columns.iter_mut()) {
            if !(name == "t" || name == "speed" || name.starts_with("road_")) {
                *col = sos.filter(col);
            }
            *col = col.iter().step_by(2).copied().collect();
        }
    };
    let (mut fit, mut hold) = runs(33, 400.0, through);
    fit.anti_alias = Some(filter);
    hold.anti_alias = Some(filter);
    let d = diagnose(&nominal(), fit, Some(hold), &Options::default()).unwrap();
    let l = d.logger.as_ref().expect("reported");
    assert_eq!((l.source, l.anti_alias), ("described", filter));
    assert_eq!(d.verdict.kind, VerdictKind::None, "{}", d.verdict.message);
}
