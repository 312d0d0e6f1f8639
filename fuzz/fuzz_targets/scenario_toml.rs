//! Any bytes as a scenario file: parsing and validation must return Ok or a clear error,
//! never panic or hang. A valid scenario must also build its simulation (road included)
//! whenever the run is short enough to afford in a fuzz iteration.
//! The check is `scenario_toml` of `crates/frw-io/tests/common/fuzz_checks.rs`, where the test
//! suite replays this target's corpus.
#![no_main]

#[path = "../../crates/frw-io/tests/common/fuzz_checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::scenario_toml(data));
