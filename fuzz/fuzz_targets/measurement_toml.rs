//! Any bytes as a measurement description: Ok or a clear error that names the file, line
//! and key, never a panic. What a parsed description derives (its speed columns, the
//! course's units, its sensors) must be Ok or an error too.
//! The check is `measurement_toml` of `crates/frw-io/tests/common/fuzz_checks.rs`, where the test
//! suite replays this target's corpus.
#![no_main]

#[path = "../../crates/frw-io/tests/common/fuzz_checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::measurement_toml(data));
