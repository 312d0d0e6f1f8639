//! Every input of the committed fuzz corpora (`fuzz/corpus/TARGET/`, grown by
//! `scripts/fuzz.sh`) replayed through its target's check, so that a reader change that
//! breaks one of them fails here, without the nightly toolchain the fuzzers need.

#[path = "common/fuzz_checks.rs"]
mod fuzz_checks;

use std::path::Path;

/// Runs `check` on every file of `fuzz/corpus/<target>/`; returns how many there were.
fn replay(target: &str, check: fn(&[u8])) -> usize {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/corpus")
        .join(target);
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.unwrap().path();
        let data = std::fs::read(&path).unwrap();
        if let Err(p) = std::panic::catch_unwind(|| check(&data)) {
            panic!("{target}: {} fails its check: {p:?}", path.display());
        }
        n += 1;
    }
    n
}

#[test]
fn every_corpus_input_passes_its_targets_check() {
    for (target, check, at_least) in [
        (
            "scenario_toml",
            fuzz_checks::scenario_toml as fn(&[u8]),
            100,
        ),
        ("csv_table", fuzz_checks::csv_table, 100),
        ("mcap_log", fuzz_checks::mcap_log, 100),
        ("measurement_toml", fuzz_checks::measurement_toml, 1),
        ("course_csv", fuzz_checks::course_csv, 1),
        ("logger_csv", fuzz_checks::logger_csv, 1),
    ] {
        let n = replay(target, check);
        assert!(n >= at_least, "{target}: only {n} corpus inputs");
    }
}
