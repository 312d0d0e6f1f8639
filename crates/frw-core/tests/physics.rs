//! Issue 2 acceptance: the physics against independent truth.

use frw_core::Error;
use frw_core::channels::{Channels, N_CHANNELS, index};
use frw_core::metrics::channel_stats;
use frw_core::modal::{LinearModel, response_rms, undamped_modes};
use frw_core::road::{Method, RoadClass, RoadSpec, psd_check};
use frw_core::scenario::{LawKind, Scenario};
use frw_core::simulate::Simulation;
use frw_core::vehicle::{Mode, PerStation, STATE_LEN};

fn paper(law: LawKind) -> Scenario {
    let mut sc = Scenario {
        mode: Mode::Paper,
        ..Default::default()
    };
    sc.wheel.law = law;
    sc
}

fn rms_of(ch: &Channels, name: &str) -> f64 {
    channel_stats(ch)
        .into_iter()
        .find(|s| s.name == name)
        .unwrap()
        .rms
}

/// Undamped linear model, free vibration from an initial displacement on a flat road:
/// the exact solution is the modal superposition q(t) = Σ φ_j φ_jᵀ M q0 cos(ω_j t).
fn free_vibration_error(dt: f64) -> f64 {
    let mut sc = paper(LawKind::Linear);
    sc.vehicle.suspension_damping = PerStation::same(0.0);
    sc.vehicle.wheel_damping = PerStation::same(0.0);
    sc.run.duration = 2.0;
    sc.run.dt = dt;
    sc.run.output_rate = 1.0 / (dt * (0.01 / dt).round());
    let flat = frw_core::road::Profile::new(-10.0, 1.0, vec![0.0; 100]).unwrap();
    let sim = Simulation::new(&sc, Some(flat)).unwrap();
    let q0 = [0.02, 0.01, -0.005, 0.0, 0.004, 0.0, 0.003];
    let mut y0 = [0.0; STATE_LEN];
    y0[..7].copy_from_slice(&q0);
    let mut ch = Channels::default();
    sim.run_from(y0, &mut ch).unwrap();
    let lm = LinearModel::new(&sim.model);
    let modes = undamped_modes(&lm);
    let names = [
        "body_z",
        "pitch",
        "wheel_z_1",
        "wheel_z_2",
        "wheel_z_3",
        "wheel_z_4",
        "wheel_z_5",
    ];
    let t = ch.get("t").unwrap();
    let mut err: f64 = 0.0;
    for (k, &tk) in t.iter().enumerate() {
        for (r, name) in names.iter().enumerate() {
            let exact: f64 = modes
                .iter()
                .map(|m| {
                    let proj: f64 = (0..7).map(|c| m.shape[c] * lm.m[(c, c)] * q0[c]).sum();
                    m.shape[r] * proj * (2.0 * std::f64::consts::PI * m.freq_hz * tk).cos()
                })
                .sum();
            err = err.max((ch.get(name).unwrap()[k] - exact).abs());
        }
    }
    err
}

#[test]
fn free_vibration_matches_the_modal_solution() {
    let e = free_vibration_error(2.5e-4);
    assert!(e < 1e-7, "max error {e:e} m");
}

#[test]
fn rk4_is_fourth_order_on_the_full_model() {
    let e1 = free_vibration_error(1e-3);
    let e2 = free_vibration_error(5e-4);
    let ratio = e1 / e2;
    assert!(
        (12.0..20.0).contains(&ratio),
        "halving dt cut the error {ratio:.2}x ({e1:e} -> {e2:e})"
    );
}

#[test]
fn road_psd_matches_gd_for_every_class_and_method() {
    for method in [Method::Fwn, Method::Harmonic] {
        for class in RoadClass::ALL {
            // Average the band powers over seeds, then compare (the spec's criterion).
            let seeds = 6;
            let mut sum: Vec<(f64, f64, f64)> = vec![];
            for seed in 0..seeds {
                let spec = RoadSpec::class(class, method, 100 + seed, 0.025);
                let check = psd_check(&spec.synthesize(2000.0).unwrap(), class.gd_n0()).unwrap();
                if sum.is_empty() {
                    sum = check.bands.iter().map(|b| (b.n, 0.0, b.target)).collect();
                }
                for (s, b) in sum.iter_mut().zip(&check.bands) {
                    s.1 += b.measured / seeds as f64;
                }
            }
            assert!(sum.len() >= 19, "{} bands", sum.len());
            for (n, meas, target) in sum {
                let db = 10.0 * (meas / target).log10();
                assert!(
                    db.abs() < 1.5,
                    "{method:?} class {class:?}: {db:.2} dB at n = {n:.3} cycles/m"
                );
            }
        }
    }
}

#[test]
fn linear_model_time_rms_matches_the_analytic_frequency_domain_rms() {
    let mut sc = paper(LawKind::Linear);
    sc.run.duration = 600.0;
    sc.road.lead_in = 0.0;
    let sim = Simulation::new(&sc, None).unwrap();
    let ch = sim.run_collect().unwrap();
    let lm = LinearModel::new(&sim.model);
    let spec = sc.road.spec();
    // Integrate to 4 image periods of the road sampling (v/dx each).
    let fmax = 4.0 * sc.run.speed.constant("run.speed").unwrap() / spec.dx;
    let mut f: Vec<f64> = (1..=20_000).map(|k| k as f64 * 0.0025).collect();
    let mut x = 50.0;
    while x < fmax {
        x += 0.02;
        f.push(x);
    }
    let analytic = response_rms(
        &lm,
        sc.run.speed.constant("run.speed").unwrap(),
        |n| spec.profile_psd(n),
        &f,
    );
    let mut names = vec!["body_acc", "pitch_acc"];
    let extra: Vec<String> = (1..=5)
        .flat_map(|i| [format!("defl_{i}"), format!("dyn_load_{i}")])
        .collect();
    names.extend(extra.iter().map(String::as_str));
    for name in names {
        let a = analytic[index(name).unwrap()];
        let t = rms_of(&ch, name);
        assert!(
            (t / a - 1.0).abs() < 0.05,
            "{name}: time {t:.5} vs analytic {a:.5}"
        );
    }
    assert_eq!(analytic.len(), N_CHANNELS);
}

#[test]
fn paper_mode_quadratic_wheel_lowers_body_acceleration_markedly() {
    let lin = Simulation::new(&paper(LawKind::Linear), None)
        .unwrap()
        .run_collect()
        .unwrap();
    let quad = Simulation::new(&paper(LawKind::Quadratic), None)
        .unwrap()
        .run_collect()
        .unwrap();
    let (a, b) = (rms_of(&lin, "body_acc"), rms_of(&quad, "body_acc"));
    let change = 100.0 * (b - a) / a;
    // The paper reports -43 %; "markedly" here means at least a 20 % reduction.
    assert!(change < -20.0, "body_acc RMS change {change:.1} %");
}

#[test]
fn a_step_beyond_the_rk4_bound_is_refused_with_the_bound() {
    let mut sc = paper(LawKind::Linear);
    sc.run.dt = 0.05;
    sc.run.output_rate = 20.0;
    match Simulation::new(&sc, None) {
        Err(Error::StepTooLarge {
            max_stable_dt, dt, ..
        }) => {
            assert!(
                max_stable_dt < dt && max_stable_dt > 1e-3,
                "{max_stable_dt}"
            );
        }
        other => panic!("expected StepTooLarge, got {other:?}"),
    }
    let msg = Simulation::new(&sc, None).unwrap_err().to_string();
    assert!(msg.contains("run.dt") && msg.contains("<="), "{msg}");
}

#[test]
fn a_diverging_run_names_time_and_state() {
    // A wheel that stiffens enormously with compression: stable where linearised (at
    // δ = 0) but not once the road compresses it.
    let mut sc = paper(LawKind::Quadratic);
    sc.wheel.k1 = Some(2.0e5);
    sc.wheel.k2 = Some(1.0e13);
    sc.road.class = RoadClass::H;
    sc.run.dt = 0.01;
    sc.run.output_rate = 100.0;
    sc.run.duration = 20.0;
    match Simulation::new(&sc, None).unwrap().run_collect() {
        Err(Error::Diverged {
            t, state, value, ..
        }) => {
            assert!(t > 0.0 && !value.is_finite(), "{t} {state} {value}");
            assert!(
                frw_core::vehicle::STATE_NAMES.contains(&state.as_str()),
                "{state}"
            );
        }
        other => panic!("expected Diverged, got {:?}", other.map(|c| c.len())),
    }
}

#[test]
fn the_road_must_cover_the_run() {
    let sc = paper(LawKind::Linear);
    let short = frw_core::road::Profile::new(0.0, 0.1, vec![0.0; 100]).unwrap();
    assert!(matches!(
        Simulation::new(&sc, Some(short)),
        Err(Error::RoadTooShort { .. })
    ));
}

#[test]
fn a_vehicle_that_tips_at_rest_is_refused() {
    // All stations ahead of the centre of mass: no static equilibrium with every wheel loaded.
    let mut sc = Scenario::default();
    sc.vehicle.stations = [3.0, 2.5, 2.0, 1.5, 1.0];
    let e = Simulation::new(&sc, None).unwrap_err();
    assert!(matches!(e, Error::StaticEquilibrium(_)), "{e}");
    assert!(e.to_string().contains("wheel"), "{e}");
}

#[test]
fn roads_too_fine_or_too_long_are_refused_before_allocating() {
    let mut sc = paper(LawKind::Linear);
    sc.road.dx = 1e-9;
    assert!(
        Simulation::new(&sc, None)
            .unwrap_err()
            .to_string()
            .contains("road.dx")
    );
    let spec = RoadSpec::class(RoadClass::D, Method::Fwn, 1, 0.001);
    let e = spec.synthesize(1e9).unwrap_err().to_string();
    assert!(e.contains("exceed the limit"), "{e}");
}
