//! Any bytes as an frw MCAP log: Ok or a clear error, never a panic or an unbounded
//! allocation. Seeds are valid logs, so the mutations reach the chunk and JSON decoders.
//! The check is `mcap_log` of `crates/frw-io/tests/common/fuzz_checks.rs`, where the test
//! suite replays this target's corpus.
#![no_main]

#[path = "../../crates/frw-io/tests/common/fuzz_checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::mcap_log(data));
