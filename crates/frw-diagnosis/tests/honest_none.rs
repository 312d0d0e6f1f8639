//! A "none" has to be earned: fixed-seed `frw twin` cases whose measured columns are
//! edited to carry what no library form has (a periodic excitation the road does not
//! carry) or a sensor problem (clipping, a stuck reading, spikes), and a described
//! sensor noise. Each must stay out of "none"; the untouched null must stay in it.

use frw_core::channels::Columns;
use frw_core::scenario::Scenario;
use frw_core::sensors::{Noise, Sensor};
use frw_core::wheel::Contact;
use frw_diagnosis::diagnose::quality::Problem;
use frw_diagnosis::diagnose::residual::{FloorSource, HELD_OUT_ONLY};
use frw_diagnosis::diagnose::{Diagnosis, Options, VerdictKind, diagnose, measured::MeasuredRun};
use frw_diagnosis::twin::{Hidden, RECORDABLE, TwinOptions, make_case};

fn nominal() -> Scenario {
    let mut s = Scenario::default();
    s.wheel.contact = Some(Contact::Bilateral);
    s
}

fn runs(seed: u64, noise: f64, edit: impl Fn(&mut Columns, f64)) -> (MeasuredRun, MeasuredRun) {
    let opt = TwinOptions {
        duration: 30.0,
        noise,
        ..TwinOptions::default()
    };
    let (_, [mut a, mut b]) =
        make_case(&nominal(), Hidden::parse("none").unwrap(), seed, &opt).unwrap();
    let speed = |c: &Columns| {
        let k = c.names.iter().position(|n| n == "speed");
        k.map_or(10.0, |k| c.columns[k][0])
    };
    let (va, vb) = (speed(&a), speed(&b));
    edit(&mut a, va);
    edit(&mut b, vb);
    (
        MeasuredRun::new("fit.csv", &a.names, &a.columns, None).unwrap(),
        MeasuredRun::new("holdout.csv", &b.names, &b.columns, None).unwrap(),
    )
}

fn run_case(seed: u64, edit: impl Fn(&mut Columns, f64)) -> Diagnosis {
    let (fit, hold) = runs(seed, 0.02, edit);
    diagnose(&nominal(), fit, Some(hold), &Options::default()).unwrap()
}

fn column<'a>(run: &'a mut Columns, name: &str) -> &'a mut Vec<f64> {
    let k = run.names.iter().position(|n| n == name).unwrap();
    &mut run.columns[k]
}

fn sd(x: &[f64]) -> f64 {
    let m = x.iter().sum::<f64>() / x.len() as f64;
    (x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / x.len() as f64).sqrt()
}

#[test]
fn the_untouched_null_is_still_none_with_every_residual_test_passed() {
    let d = run_case(21, |_, _| {});
    assert_eq!(d.verdict.kind, VerdictKind::None, "{}", d.verdict.message);
    assert!(
        d.verdict.residual_tests.iter().all(|r| r.passed),
        "{:?}",
        d.verdict.residual_tests
    );
    assert!(
        d.verdict.data_quality.is_empty(),
        "{:?}",
        d.verdict.data_quality
    );
}

#[test]
fn a_track_shoe_order_the_road_does_not_carry_is_a_line_and_an_order_of_distance() {
    // 0.45 m shoe pitch: 22 Hz at 10 m/s, a force on the wheels seen by the wheel
    // accelerometers
    let pitch = 0.45;
    let d = run_case(22, |run, v| {
        let t = run.columns[0].clone();
        for i in 1..=5 {
            let c = column(run, &format!("wheel_acc_{i}"));
            let a = 0.6 * sd(c);
            for (x, t) in c.iter_mut().zip(&t) {
                *x += a * (2.0 * std::f64::consts::PI * (v * t + 0.66 * i as f64) / pitch).sin();
            }
        }
    });
    assert_eq!(
        d.verdict.kind,
        VerdictKind::Unexplained,
        "{}",
        d.verdict.message
    );
    let line = d
        .verdict
        .residual_tests
        .iter()
        .filter(|r| r.channel.starts_with("wheel_acc"))
        .flat_map(|r| r.lines.first())
        .next()
        .expect("a line on a wheel accelerometer");
    assert_eq!(line.scaling, "order", "{line:?}");
    assert!((line.spatial_period / pitch - 1.0).abs() < 0.03, "{line:?}");
}

#[test]
fn a_tone_the_held_out_run_alone_carries_counts_as_one_run_s_line() {
    // a 7 Hz tone on the deflections of the held-out run only (the second run edited):
    // the fit run's band holds 7 Hz both as an order and as a fixed frequency and shows
    // neither, yet at hundreds of times its local level it passes even the stricter rate
    // a line the fit run does not replicate must pass
    let calls = std::cell::Cell::new(0);
    let (fit, hold) = runs(21, 0.02, |run, _| {
        calls.set(calls.get() + 1);
        if calls.get() < 2 {
            return;
        }
        let t = run.columns[0].clone();
        for i in 1..=5 {
            let c = column(run, &format!("defl_{i}"));
            let a = 0.1 * sd(c);
            for (x, t) in c.iter_mut().zip(&t) {
                *x += a * (2.0 * std::f64::consts::PI * 7.0 * t).sin();
            }
        }
    });
    let d = diagnose(&nominal(), fit, Some(hold), &Options::default()).unwrap();
    let lines: Vec<_> = d
        .verdict
        .residual_tests
        .iter()
        .filter(|r| r.channel.starts_with("defl"))
        .flat_map(|r| r.lines.iter())
        .collect();
    assert!(
        !lines.is_empty()
            && lines
                .iter()
                .all(|l| l.scaling == HELD_OUT_ONLY && (l.frequency - 7.0).abs() < 0.2),
        "{lines:?}"
    );
    assert_ne!(d.verdict.kind, VerdictKind::None, "{}", d.verdict.message);
    assert!(
        d.verdict.message.contains("held-out run only"),
        "{}",
        d.verdict.message
    );
}

#[test]
fn a_hysteresis_with_internal_state_is_never_called_none() {
    // a play (backlash) operator of half-width w on each suspension's deflection: its
    // output lags the deflection by up to w and turns only when the deflection has come
    // back by 2w, a memory no library form has; half its departure from the deflection
    // is read on every deflection channel
    let d = run_case(23, |run, _| {
        for i in 1..=5 {
            let c = column(run, &format!("defl_{i}"));
            let w = 0.3 * sd(c);
            let mut y = c[0];
            for x in c.iter_mut() {
                y = y.clamp(*x - w, *x + w);
                *x += 0.5 * (y - *x);
            }
        }
    });
    assert!(
        !matches!(d.verdict.kind, VerdictKind::None | VerdictKind::Sensor),
        "{}",
        d.verdict.message
    );
    // unexplained: a deflection channel's residual test says where (a friction, the
    // nearest library form, may instead claim part of it)
    assert!(
        d.verdict.kind == VerdictKind::Effect
            || d.verdict
                .residual_tests
                .iter()
                .any(|r| r.channel.starts_with("defl") && !r.passed),
        "{:?}",
        d.verdict.residual_tests
    );
}

#[test]
fn a_clipping_channel_is_a_sensor_problem_masked_not_physics() {
    let d = run_case(23, |run, _| {
        let c = column(run, "body_acc");
        let lim = 1.6 * sd(c);
        c.iter_mut().for_each(|x| *x = x.clamp(-lim, lim));
    });
    assert_eq!(d.verdict.kind, VerdictKind::Sensor, "{}", d.verdict.message);
    assert!(
        d.verdict
            .data_quality
            .iter()
            .any(|q| q.channel == "body_acc" && q.problem == Problem::Clipping),
        "{:?}",
        d.verdict.data_quality
    );
    assert!(d.verdict.effects.is_empty());
}

#[test]
fn a_stuck_channel_is_named_with_its_time() {
    let d = run_case(24, |run, _| {
        let c = column(run, "defl_3");
        let held = c[2400];
        c[2400..3200].iter_mut().for_each(|x| *x = held);
    });
    assert_eq!(d.verdict.kind, VerdictKind::Sensor, "{}", d.verdict.message);
    let q = d
        .verdict
        .data_quality
        .iter()
        .find(|q| q.channel == "defl_3" && q.problem == Problem::Stuck)
        .expect("stuck named");
    // 2400 samples at 200 Hz: 12 s on each run's clock
    assert!((q.ranges[0][0] - 12.0).abs() < 0.1, "{q:?}");
}

#[test]
fn spikes_are_repaired_and_named() {
    let d = run_case(25, |run, _| {
        let c = column(run, "pitch_rate");
        let s = sd(c);
        for k in [900, 2500, 4100, 5000] {
            c[k] += 12.0 * s;
        }
    });
    assert_eq!(d.verdict.kind, VerdictKind::Sensor, "{}", d.verdict.message);
    assert!(
        d.verdict
            .data_quality
            .iter()
            .any(|q| q.channel == "pitch_rate" && q.problem == Problem::Spikes)
    );
}

#[test]
fn a_described_noise_is_the_floor_and_a_hidden_excess_is_a_gap() {
    // the twin's noise is 6 % of each channel's RMS (NMSE 0.0036); describe body_acc's
    // as 0.6 %, far below what is there: the channel is then above its described floor,
    // which the incoherent part (the noise itself) would have hidden
    let (fit, mut hold) = runs(26, 0.06, |_, _| {});
    let c = hold
        .channels
        .iter()
        .position(|c| c.0 == "body_acc")
        .unwrap();
    let rms = sd(&hold.channels[c].1);
    hold.sensors[c] = Sensor {
        noise: Some(Noise::Rms(0.006 * rms)),
        ..Sensor::dictionary("body_acc")
    };
    let mut fit = fit;
    fit.sensors[c] = hold.sensors[c].clone();
    let d = diagnose(&nominal(), fit, Some(hold), &Options::default()).unwrap();
    let check = d
        .verdict
        .residual_tests
        .iter()
        .find(|r| r.channel == "body_acc")
        .unwrap();
    assert_eq!(check.floor_source, FloorSource::Description);
    assert!(
        d.verdict.unfit.iter().any(|u| u.channel == "body_acc"),
        "{}",
        d.verdict.message
    );
    assert_ne!(d.verdict.kind, VerdictKind::None);
}

#[test]
fn two_hidden_effects_are_both_named_with_their_shares() {
    let opt = TwinOptions {
        duration: 30.0,
        ..TwinOptions::default()
    };
    let (_, [a, b]) = make_case(
        &nominal(),
        Hidden::parse("bump_stop+friction").unwrap(),
        31,
        &opt,
    )
    .unwrap();
    let fit = MeasuredRun::new("fit.csv", &a.names, &a.columns, None).unwrap();
    let hold = MeasuredRun::new("holdout.csv", &b.names, &b.columns, None).unwrap();
    let d = diagnose(&nominal(), fit, Some(hold), &Options::default()).unwrap();
    assert_eq!(d.verdict.kind, VerdictKind::Effect, "{}", d.verdict.message);
    let mut named = d.verdict.effects.clone();
    named.sort();
    assert_eq!(named, ["bump_stop", "friction"], "{}", d.verdict.message);
    let total: f64 = d.verdict.effect_shares.iter().map(|s| s.1).sum();
    assert!((total - 1.0).abs() < 1e-9, "{:?}", d.verdict.effect_shares);
}

/// A run of `sc` with a Coulomb friction of `force` N at `speed` m/s on class-E road
/// `seed`, recorded at 200 Hz with 2 % white noise on each channel.
fn friction_run(force: f64, speed: f64, seed: u64) -> MeasuredRun {
    use frw_core::effects::Friction;
    use frw_core::road::RoadClass;
    use frw_core::simulate::Simulation;
    use frw_core::travel::Speed;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let mut sc = nominal();
    sc.road.class = RoadClass::E;
    sc.road.seed = seed;
    sc.run.speed = Speed::Constant(speed);
    sc.run.duration = 30.0;
    sc.run.output_rate = 200.0;
    sc.run.dt = 1.0 / 800.0;
    sc.effects.friction = Some(Friction {
        force,
        velocity_scale: 0.02,
    });
    let sim = Simulation::new(&sc, None).unwrap().run_collect().unwrap();
    let mut rng = rand_chacha::ChaCha20Rng::seed_from_u64(seed);
    let mut names = vec!["t".to_string(), "road_1".into()];
    let mut columns = vec![
        sim.get("t").unwrap().to_vec(),
        sim.get("road_1").unwrap().to_vec(),
    ];
    // the hull and the deflections: the twin's recordable channels before the wheels'
    for &c in &RECORDABLE[..7] {
        let x = sim.get(c).unwrap();
        let s = sd(x);
        names.push(c.to_string());
        columns.push(
            x.iter()
                .map(|v| {
                    let e: f64 = StandardNormal.sample(&mut rng);
                    v + 0.02 * s * e
                })
                .collect(),
        );
    }
    MeasuredRun::new(&format!("run_{seed}.csv"), &names, &columns, Some(speed)).unwrap()
}

#[test]
fn a_friction_whose_force_changes_with_speed_is_named_with_its_trend() {
    // 600 N at 9 m/s, 1800 N at 14 m/s: the form is the library's, its size is not one
    // number
    let fit = friction_run(600.0, 9.0, 51);
    let hold = friction_run(1800.0, 14.0, 52);
    let d = diagnose(&nominal(), fit, Some(hold), &Options::default()).unwrap();
    let table: Vec<String> = d
        .candidates
        .iter()
        .map(|c| {
            format!(
                "{} fit {:.4} held-out {:.4} gain {:.3} {:?}",
                c.name,
                c.fit_cost,
                c.holdout_cost,
                c.gain,
                c.params.iter().skip(7).map(|p| p.value).collect::<Vec<_>>()
            )
        })
        .collect();
    assert_eq!(
        d.verdict.kind,
        VerdictKind::Effect,
        "{}\n{}",
        table.join("\n"),
        d.verdict.message
    );
    assert_eq!(d.verdict.effects, ["friction"], "{}", d.verdict.message);
    let rd = d.verdict.run_dependent.as_ref().expect(&d.verdict.message);
    let p = &rd.params[0];
    assert!(
        (p.fit / 600.0 - 1.0).abs() < 0.3 && (p.holdout / 1800.0 - 1.0).abs() < 0.3,
        "{rd:?}"
    );
    assert!(rd.message.contains("would tell"), "{}", rd.message);
    // the weights say what the verdict says: the form at each run's own size, not a
    // mechanism outside those compared (one size for both runs leaves the held-out
    // run's residual beyond its floor, the form refitted there does not)
    let w = |h: &str| {
        d.verdict
            .weights
            .iter()
            .find(|r| r.hypothesis == h)
            .map_or(0.0, |r| r.weight)
    };
    assert!(
        w("friction") > 0.5 && w("friction") > w("outside"),
        "{:?}",
        d.verdict.weights
    );
}
