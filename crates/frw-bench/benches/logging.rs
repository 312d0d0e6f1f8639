//! A 100 s run with and without the MCAP log (JSON and protobuf `/state`): what logging
//! costs. `cargo bench -p frw-bench --bench logging`.

use std::ops::ControlFlow;

use criterion::{Criterion, criterion_group, criterion_main};
use frw_core::channels::Sample;
use frw_core::scenario::Scenario;
use frw_core::simulate::Simulation;
use frw_io::mcap_log::{Encoding, McapSink};

fn bench(c: &mut Criterion) {
    let mut sc = Scenario::default();
    sc.run.duration = 100.0;
    let sim = Simulation::new(&sc, None).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bench.mcap");
    let mut g = c.benchmark_group("100 s physical quadratic");
    g.sample_size(10);
    g.bench_function("without log", |b| {
        b.iter(|| {
            sim.run(&mut |_: &Sample| ControlFlow::Continue(()))
                .unwrap()
        })
    });
    for (name, encoding) in [
        ("with MCAP log (JSON)", Encoding::Json),
        ("with MCAP log (protobuf)", Encoding::Protobuf),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut log = McapSink::create(&path, &sim, encoding).unwrap();
                sim.run(&mut log).unwrap();
                log.finish(&Default::default()).unwrap()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
