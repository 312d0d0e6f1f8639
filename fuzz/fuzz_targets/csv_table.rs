//! Any bytes as a CSV table, road profile and run log: Ok or a clear error, never a panic.
//! The check is `csv_table` of `crates/frw-io/tests/common/fuzz_checks.rs`, where the test
//! suite replays this target's corpus.
#![no_main]

#[path = "../../crates/frw-io/tests/common/fuzz_checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::csv_table(data));
