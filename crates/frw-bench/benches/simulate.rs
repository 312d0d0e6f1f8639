//! One RK4 step of the model, 100 s runs (200 000 steps at 0.5 ms) of the linear and
//! quadratic wheel in paper and physical mode with statistics streamed (no log), and
//! eight 10 s runs of different vehicles on one road, one after another against
//! together in an ensemble (`frw_core::ensemble`), on one thread.
//! `cargo bench -p frw-bench --bench simulate`.

use std::hint::black_box;
use std::ops::ControlFlow;

use criterion::measurement::WallTime;
use criterion::{BenchmarkGroup, Criterion, criterion_group, criterion_main};
use frw_core::channels::Sample;
use frw_core::integrate::rk4_step;
use frw_core::metrics::Accumulator;
use frw_core::scenario::{LawKind, Scenario};
use frw_core::simulate::Simulation;
use frw_core::vehicle::{Mode, STATE_LEN};

fn scenario(mode: Mode, law: LawKind) -> Scenario {
    let mut sc = Scenario {
        mode,
        ..Default::default()
    };
    sc.wheel.law = law;
    sc.run.duration = 100.0;
    sc
}

fn bench(c: &mut Criterion) {
    let sim = Simulation::new(&scenario(Mode::Physical, LawKind::Quadratic), None).unwrap();
    let model = sim.model.clone();
    c.bench_function("rk4_step (physical, quadratic)", |b| {
        let mut y = [1e-3; STATE_LEN];
        let zr = [1e-3; 5];
        let vr = [0.0; 5];
        let mut f = |_t: f64, y: &[f64; STATE_LEN], dy: &mut [f64; STATE_LEN]| {
            model.derivatives(y, &zr, &vr, dy);
        };
        b.iter(|| rk4_step(&mut f, 0.0, black_box(&mut y), 5e-4));
    });
    let mut g = c.benchmark_group("100 s run");
    g.sample_size(20);
    for (mode, mname) in [(Mode::Paper, "paper"), (Mode::Physical, "physical")] {
        for (law, lname) in [
            (LawKind::Linear, "linear"),
            (LawKind::Quadratic, "quadratic"),
        ] {
            let sim = Simulation::new(&scenario(mode, law), None).unwrap();
            g.bench_function(format!("{mname} {lname}, no sink work"), |b| {
                b.iter(|| {
                    let mut sink = |s: &Sample| {
                        black_box(s);
                        ControlFlow::Continue(())
                    };
                    sim.run(&mut sink).unwrap()
                })
            });
            g.bench_function(
                format!("{mname} {lname}, streaming statistics and comfort"),
                |b| {
                    b.iter(|| {
                        let mut acc =
                            Accumulator::new(sim.output_rate(), 0.5, sim.power_filter).unwrap();
                        sim.run(&mut acc).unwrap();
                        acc.finish().unwrap()
                    })
                },
            );
        }
    }
    g.finish();
    let mut g = c.benchmark_group("8 vehicles x 10 s, one thread");
    g.sample_size(20);
    let members = eight_vehicles();
    g.bench_function("one after another", |b| {
        b.iter(|| {
            for sim in &members {
                let mut acc = Accumulator::new(sim.output_rate(), 0.5, sim.power_filter).unwrap();
                sim.run(&mut acc).unwrap();
                black_box(acc.finish().unwrap());
            }
        })
    });
    no_sink_work(&mut g, &members);
    g.bench_function("ensemble", |b| {
        b.iter(|| black_box(frw_core::ensemble::summarize(&members, &[0.5; 8]).unwrap()))
    });
    g.finish();
    let mut g = c.benchmark_group("4 vehicles with stops and friction x 10 s, one thread");
    g.sample_size(20);
    let members: Vec<Simulation> = eight_vehicles()
        .into_iter()
        .take(4)
        .map(|mut s| {
            s.model.effects.bump_stop = Some(frw_core::effects::BumpStop {
                compression: 0.01,
                rebound: 0.01,
                stiffness: 4e5,
            });
            s.model.effects.friction = Some(frw_core::effects::Friction {
                force: 900.0,
                velocity_scale: 0.02,
            });
            s
        })
        .collect();
    no_sink_work(&mut g, &members);
    g.finish();
}

/// `members` one after another against together in an ensemble, their samples dropped.
fn no_sink_work(g: &mut BenchmarkGroup<'_, WallTime>, members: &[Simulation]) {
    let drop = |s: &Sample| {
        black_box(s);
        ControlFlow::Continue(())
    };
    g.bench_function("one after another, no sink work", |b| {
        b.iter(|| {
            for sim in members {
                sim.run(&mut { drop }).unwrap();
            }
        })
    });
    g.bench_function("ensemble, no sink work", |b| {
        b.iter(|| {
            let mut sinks: Vec<_> = members.iter().map(|_| drop).collect();
            frw_core::ensemble::run(members, &mut sinks).unwrap()
        })
    });
}

/// Eight hull masses and suspension dampings on one class D road at 10 m/s.
fn eight_vehicles() -> Vec<Simulation> {
    let mut base = scenario(Mode::Physical, LawKind::Quadratic);
    base.run.duration = 10.0;
    let first = Simulation::new(&base, None).unwrap();
    let road = std::sync::Arc::clone(&first.road);
    (0..8)
        .map(|k| {
            let mut sc = base.clone();
            sc.vehicle.hull_mass *= 0.8 + 0.05 * k as f64;
            sc.vehicle.suspension_damping.0 = [22_520.0 * (0.7 + 0.1 * k as f64); 5];
            Simulation::on_road(&sc, std::sync::Arc::clone(&road)).unwrap()
        })
        .collect()
}

criterion_group!(benches, bench);
criterion_main!(benches);
