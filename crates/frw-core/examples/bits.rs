//! Prints every channel of the default scenario (the bundled M113 on quadratic FRW, class
//! D, 10 m/s, 30 s), one line per output sample, each value as the hex of its f64 bits,
//! in dictionary order (`channels::NAMES`). Two builds agree bit for bit when their
//! printouts are equal: `tests/python/test_trust.py` compares this example unoptimised
//! (a debug build of frw-core alone) and optimised (built by `cargo test --release`),
//! and both with `frw.simulate(frw.Scenario())`.
//!
//! ```sh
//! cargo run --release -p frw-core --example bits > release.txt
//! ```

use std::io::{BufWriter, Write};

use frw_core::scenario::Scenario;
use frw_core::simulate::Simulation;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let run = Simulation::new(&Scenario::default(), None)?.run_collect()?;
    let mut out = BufWriter::new(std::io::stdout().lock());
    for k in 0..run.len() {
        let line: Vec<String> = run
            .columns
            .iter()
            .map(|c| format!("{:016x}", c[k].to_bits()))
            .collect();
        writeln!(out, "{}", line.join(" "))?;
    }
    out.flush()?;
    Ok(())
}
