//! Any bytes as a course profile: the first byte picks the columns' units and whether a
//! spacing is given, the rest is the CSV. Reading it must give a course with finite,
//! evenly spaced samples or a clear error, never a panic.
//! The check is `course_csv` of `crates/frw-io/tests/common/fuzz_checks.rs`, where the test
//! suite replays this target's corpus.
#![no_main]

#[path = "../../crates/frw-io/tests/common/fuzz_checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::course_csv(data));
