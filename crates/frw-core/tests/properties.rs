//! Physics invariants over randomly drawn vehicles, roads, speeds and steps (proptest).
//! Ranges: masses ±30 % of Table 2, suspension stiffness and damping ×0.5–2, speeds 3–20 m/s,
//! smooth roads of up to ±6 cm.

use std::ops::ControlFlow;

use frw_core::channels::{Channels, Sample};
use frw_core::road::Profile;
use frw_core::scenario::{LawKind, Scenario};
use frw_core::simulate::Simulation;
use frw_core::vehicle::{DOF, Mode, PerStation, STATE_LEN, STATIONS, State, VehicleParams};
use frw_core::wheel::{Contact, Wheel, WheelLaw};
use proptest::prelude::*;

fn vehicle() -> impl Strategy<Value = VehicleParams> {
    (
        0.7f64..1.3,
        0.7f64..1.3,
        0.7f64..1.3,
        0.5f64..2.0,
        0.5f64..2.0,
    )
        .prop_map(|(m, i, w, k, c)| VehicleParams {
            hull_mass: 5109.0 * m,
            pitch_inertia: 12_856.0 * i,
            wheel_mass: PerStation::same(113.5 * w),
            suspension_stiffness: PerStation::same(104_000.0 * k),
            suspension_damping: PerStation::same(22_520.0 * c),
            ..Default::default()
        })
}

fn scenario(p: VehicleParams, mode: Mode, law: LawKind, speed: f64, duration: f64) -> Scenario {
    let mut sc = Scenario {
        mode,
        vehicle: p,
        ..Default::default()
    };
    sc.wheel.law = law;
    sc.run.speed = speed.into();
    sc.run.duration = duration;
    sc
}

/// A smooth random road: a sum of a few sines, sampled at 5 cm, starting flat.
fn road(amps: &[f64], length: f64, scale: f64, shift: f64) -> Profile {
    let dx = 0.05;
    let n = (length / dx) as usize + 1;
    let z = (0..n)
        .map(|k| {
            let x = k as f64 * dx - shift;
            if x < 10.0 {
                return 0.0;
            }
            let ramp = ((x - 10.0) / 5.0).min(1.0);
            scale
                * ramp
                * amps
                    .iter()
                    .enumerate()
                    .map(|(j, a)| a * (0.7 * (j + 1) as f64 * x).sin())
                    .sum::<f64>()
        })
        .collect();
    Profile::new(0.0, dx, z).unwrap()
}

fn run(sc: &Scenario, road: Profile) -> Channels {
    Simulation::new(sc, Some(road))
        .unwrap()
        .run_collect()
        .unwrap()
}

fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |m, v| m.max(v.abs()))
}

const RESPONSES: [&str; 6] = [
    "body_acc",
    "pitch_acc",
    "body_z",
    "defl_1",
    "defl_5",
    "dyn_load_3",
];

proptest! {
    // A fixed seed keeps CI reproducible; PROPTEST_CASES=500 explores more locally.
    // Failures found are replayed first from properties.proptest-regressions.
    #![proptest_config(ProptestConfig { cases: 12, rng_seed: proptest::test_runner::RngSeed::Fixed(20261214), ..ProptestConfig::default() })]

    #[test]
    fn linear_model_is_linear_in_the_road(p in vehicle(), speed in 3.0f64..20.0, a in -3.0f64..3.0,
                                          amps in prop::collection::vec(-0.02f64..0.02, 3)) {
        let sc = scenario(p, Mode::Paper, LawKind::Linear, speed, 4.0);
        let len = 20.0 + speed * 4.0;
        let r1 = run(&sc, road(&amps, len, 1.0, 0.0));
        let ra = run(&sc, road(&amps, len, a, 0.0));
        let other: Vec<f64> = amps.iter().rev().map(|v| 0.5 * v).collect();
        let r2 = run(&sc, road(&other, len, 1.0, 0.0));
        let sum_road = {
            let p1 = road(&amps, len, 1.0, 0.0);
            let p2 = road(&other, len, 1.0, 0.0);
            Profile::new(0.0, p1.dx(), p1.z().iter().zip(p2.z()).map(|(x, y)| x + y).collect()).unwrap()
        };
        let rs = run(&sc, sum_road);
        for name in RESPONSES {
            let (x1, xa, x2, xs) = (r1.get(name).unwrap(), ra.get(name).unwrap(), r2.get(name).unwrap(), rs.get(name).unwrap());
            let scale = max_abs(x1).max(max_abs(x2)).max(1e-12);
            for k in 0..x1.len() {
                prop_assert!((xa[k] - a * x1[k]).abs() <= 1e-9 * scale * a.abs().max(1.0), "{} scaling at {}", name, k);
                prop_assert!((xs[k] - x1[k] - x2[k]).abs() <= 1e-9 * scale, "{} superposition at {}", name, k);
            }
        }
    }

    #[test]
    fn shifting_the_road_shifts_the_response_and_stations_meet_it_in_turn(p in vehicle(), n_shift in 15usize..100,
                                                                         amps in prop::collection::vec(-0.02f64..0.02, 3),
                                                                         law in prop_oneof![Just(LawKind::Linear), Just(LawKind::Quadratic)]) {
        // Shift the road by n whole samples (5 cm) and pick the speed so that this is τ = 0.25 s
        // = 50 output samples: the shifted road is then exactly the same samples, later.
        let tau = 0.25;
        let shift = n_shift as f64 * 0.05;
        let speed = shift / tau;
        let sc = scenario(p, Mode::Paper, law, speed, 4.0);
        let len = 20.0 + speed * 4.0 + shift;
        let base = run(&sc, road(&amps, len, 1.0, 0.0));
        let shifted = run(&sc, road(&amps, len, 1.0, shift));
        let lag = 50;
        // dyn_load holds c_w·v·dz/dx, which jumps at every kink of the interpolated road, so a
        // sample that rounds onto the other side of a kink differs by c_w·v·Δslope; compare
        // the responses that are continuous in time.
        for name in ["body_acc", "pitch_acc", "body_z", "defl_1", "defl_5", "wheel_z_3"] {
            let (x, y) = (base.get(name).unwrap(), shifted.get(name).unwrap());
            let scale = max_abs(x).max(1e-12);
            for k in 0..x.len() - lag {
                // Not to round-off: x0 + v·t rounds differently at t and t + τ, so an RK4 stage
                // can fall on the other side of a kink of the interpolated road (a slope jump).
                prop_assert!((y[k + lag] - x[k]).abs() <= 2e-3 * scale, "{} at {}: {} vs {}", name, k, y[k + lag], x[k]);
            }
        }
        // Road under station i = road under station 1 delayed by (l1 - li)/v.
        let l = sc.vehicle.stations;
        let t = base.get("t").unwrap();
        let r1 = base.get("road_1").unwrap();
        for i in 2..=STATIONS {
            let ri = base.get(&format!("road_{i}")).unwrap();
            let delay = (l[0] - l[i - 1]) / speed;
            for (k, &tk) in t.iter().enumerate() {
                let tq = tk - delay;
                if tq < 0.0 { continue; }
                let u = tq * 200.0;
                let j = u.floor() as usize;
                if j + 1 >= r1.len() { break; }
                let interp = r1[j] + (u - j as f64) * (r1[j + 1] - r1[j]);
                // Linear interpolation between output samples of a piecewise-linear road.
                prop_assert!((ri[k] - interp).abs() <= 0.02 * max_abs(r1).max(1e-12) + 1e-12, "station {} at t = {}", i, tk);
            }
        }
    }

    #[test]
    fn energy_is_conserved_to_the_integrators_order_and_never_grows_with_damping(p in vehicle(), kick in prop::collection::vec(-0.02f64..0.02, 7),
                                                                    law in prop_oneof![Just(LawKind::Linear), Just(LawKind::Quadratic)]) {
        prop_assume!(kick.iter().any(|v| v.abs() > 1e-3));
        let energies = |damped: bool, dt: f64| -> Vec<f64> {
            let mut pv = p.clone();
            if !damped {
                pv.suspension_damping = PerStation::same(0.0);
                pv.wheel_damping = PerStation::same(0.0);
            }
            let mut sc = scenario(pv, Mode::Paper, law, 10.0, 5.0);
            sc.run.dt = dt;
            sc.run.output_rate = 100.0;
            let sim = Simulation::new(&sc, Some(Profile::new(-20.0, 1.0, vec![0.0; 100]).unwrap())).unwrap();
            let mut y0: State = [0.0; STATE_LEN];
            y0[..DOF].copy_from_slice(&kick);
            let mut energy = vec![];
            sim.run_from(y0, &mut |s: &Sample| {
                energy.push(total_energy(&sim, s));
                ControlFlow::Continue(())
            }).unwrap();
            energy
        };
        let drift = |e: &[f64]| e.iter().map(|v| (v / e[0] - 1.0).abs()).fold(0.0, f64::max);
        let (coarse, fine) = (drift(&energies(false, 1e-3)), drift(&energies(false, 5e-4)));
        prop_assert!(fine < 1e-4, "undamped energy drift {} at dt = 0.5 ms", fine);
        // RK4's energy error on a smooth oscillator is O(dt^5) over a fixed time: halving dt
        // cuts it by about 32, and at least 12 shows 4th order. The quadratic law's odd
        // extension k2·δ|δ| has a discontinuous second derivative at δ = 0, which paper-mode
        // wheels cross at every oscillation, so there the energy error converges only at
        // about first order (measured: ratios 1.9-4 on halving dt).
        let min_ratio = if law == LawKind::Linear { 12.0 } else { 1.5 };
        prop_assert!(coarse < 1e-12 || coarse / fine > min_ratio, "drift {} -> {} when dt halves ({:?})", coarse, fine, law);
        let damped = energies(true, 5e-4);
        for k in 1..damped.len() {
            prop_assert!(damped[k] <= damped[k - 1] * (1.0 + 1e-9) + 1e-12, "energy grew at sample {}", k);
        }
    }

    #[test]
    fn mirrored_vehicle_gives_the_mirrored_pitch_response(a in 0.8f64..1.6, b in 0.3f64..0.7, kick in 0.001f64..0.02) {
        let p = VehicleParams { stations: [a, b, 0.0, -b, -a], ..Default::default() };
        let sc = scenario(p, Mode::Paper, LawKind::Quadratic, 10.0, 3.0);
        let flat = Profile::new(-20.0, 1.0, vec![0.0; 100]).unwrap();
        let sim = Simulation::new(&sc, Some(flat)).unwrap();
        let (mut front, mut rear) = ([0.0; STATE_LEN], [0.0; STATE_LEN]);
        front[2] = kick;
        rear[2 + STATIONS - 1] = kick;
        let (mut cf, mut cr) = (Channels::default(), Channels::default());
        sim.run_from(front, &mut cf).unwrap();
        sim.run_from(rear, &mut cr).unwrap();
        let (pf, pr) = (cf.get("pitch").unwrap(), cr.get("pitch").unwrap());
        let (bf, br) = (cf.get("body_z").unwrap(), cr.get("body_z").unwrap());
        let scale = max_abs(pf).max(1e-15);
        for k in 0..pf.len() {
            prop_assert!((pf[k] + pr[k]).abs() <= 1e-9 * scale, "pitch not mirrored at {}", k);
            prop_assert!((bf[k] - br[k]).abs() <= 1e-9 * max_abs(bf).max(1e-15), "bounce differs at {}", k);
        }
    }

    #[test]
    fn physical_mode_at_rest_stays_at_rest_and_loads_sum_to_the_weight(p in vehicle(), front in 1.0f64..2.0, rear in -2.0f64..-0.8,
                                                                       law in prop_oneof![Just(LawKind::Linear), Just(LawKind::Quadratic)]) {
        let mut pv = p;
        pv.stations = [front, 0.5 * front, 0.1, 0.5 * rear, rear];
        let sc = scenario(pv, Mode::Physical, law, 10.0, 100.0);
        let flat = Profile::new(-50.0, 1.0, vec![0.0; 1200]).unwrap();
        let sim = Simulation::new(&sc, Some(flat)).unwrap();
        let w = sc.vehicle.total_weight();
        prop_assert!((sim.model.op.static_load.iter().sum::<f64>() - w).abs() < 1e-9 * w);
        let ch = sim.run_collect().unwrap();
        for name in ["body_z", "pitch", "wheel_z_1", "wheel_z_5", "defl_3"] {
            prop_assert!(max_abs(ch.get(name).unwrap()) < 1e-9, "{} drifted to {}", name, max_abs(ch.get(name).unwrap()));
        }
    }

    #[test]
    fn unilateral_contact_never_pulls_and_a_lifted_wheel_flies_free(delta in -0.05f64..0.05, rate in -2.0f64..2.0,
                                                                     zw in 0.0f64..0.1, vw in -1.0f64..1.0) {
        let w = Wheel { law: WheelLaw::Quadratic { k1: 2.01e5, k2: 3.47e7 }, damping: 300.0, loss_time: 0.0, contact: Contact::Unilateral };
        let (f, touching) = w.contact_force(delta, rate);
        prop_assert!(f >= 0.0);
        prop_assert!(touching || f == 0.0);
        // In the full model: a wheel lifted above the road feels only its suspension and W.
        let sc = Scenario::default();
        let model = sc.model().unwrap();
        let mut y: State = [0.0; STATE_LEN];
        y[2] = model.op.delta0[0] + zw + 1e-6; // above the road: δ = δ0 − z_w < 0
        y[DOF + 2] = vw;
        let mut dy = [0.0; STATE_LEN];
        let forces = model.derivatives(&y, &[0.0; 5], &[0.0; 5], &mut dy);
        prop_assert!(!forces.contact[0] && forces.load[0] == 0.0);
        let p = &model.params;
        let fs = p.suspension_stiffness.0[0] * forces.defl[0] + p.suspension_damping.0[0] * vw;
        let free = (-model.op.static_load[0] - fs) / p.wheel_mass.0[0];
        prop_assert!((dy[DOF + 2] - free).abs() <= 1e-9 * free.abs().max(1.0));
        prop_assert!(forces.load.iter().all(|l| *l >= 0.0));
    }
}

/// Kinetic plus elastic energy (J) of the hull, wheels, springs and wheel law (paper mode).
fn total_energy(sim: &Simulation, s: &Sample) -> f64 {
    let p = &sim.model.params;
    let mut e = 0.5 * p.hull_mass * s.body[1].powi(2) + 0.5 * p.pitch_inertia * s.pitch[1].powi(2);
    for i in 0..STATIONS {
        e += 0.5 * p.wheel_mass.0[i] * s.wheel_vz[i].powi(2);
        e += 0.5 * p.suspension_stiffness.0[i] * s.defl[i].powi(2);
        let d = s.road[i] - s.wheel_z[i];
        e += match sim.model.wheels[i].law {
            WheelLaw::Linear { k } => 0.5 * k * d * d,
            WheelLaw::Quadratic { k1, k2 } => 0.5 * k1 * d * d + k2 * d.abs().powi(3) / 3.0,
        };
    }
    e
}
