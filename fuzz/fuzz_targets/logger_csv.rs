//! Any bytes as a data logger's run file for a fixed description: a seat accelerometer
//! in g with gravity, a deflection in mm and the speed in km/h, time in s; the first
//! byte picks how dropouts are handled. Reading the columns (empty cells are missing)
//! and putting the run on one grid (dropouts, rates, speed) must give channels as long
//! as the grid and a finite speed >= 0, or a clear error, never a panic.
//! The check is `logger_csv` of `crates/frw-io/tests/common/fuzz_checks.rs`, where the test
//! suite replays this target's corpus.
#![no_main]

#[path = "../../crates/frw-io/tests/common/fuzz_checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::logger_csv(data));
