//! Inputs the fuzzers found (fuzz/, scripts/fuzz.sh), kept as regression tests.

use std::path::Path;

fn data(name: &str) -> Vec<u8> {
    std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data")
            .join(name),
    )
    .unwrap()
}

#[test]
fn mcap_string_claiming_gigabytes_is_refused_without_allocating() {
    // libFuzzer: out-of-memory (malloc(4294639620)) in mcap_log, 2026-12-14: a mutated
    // string length in a top-level record, which the mcap crate allocated before checking.
    let e =
        frw_io::mcap_log::parse_mcap(&data("fuzz_oom_string_length_1.mcap"), Path::new("x.mcap"))
            .unwrap_err();
    assert!(
        e.to_string().contains("x.mcap")
            && e.to_string().contains("runs past the end of its record"),
        "{e}"
    );
}

#[test]
fn mcap_string_length_past_its_record_is_refused_before_parsing() {
    // libFuzzer: out-of-memory (malloc(2751922180)) inside mcap::read::parse_record, 2026-12-14.
    let e =
        frw_io::mcap_log::parse_mcap(&data("fuzz_oom_string_length_2.mcap"), Path::new("y.mcap"))
            .unwrap_err();
    assert!(
        e.to_string().contains("runs past the end of its record"),
        "{e}"
    );
}

#[test]
fn mcap_record_length_inside_a_chunk_is_bounded() {
    // AddressSanitizer: allocation-size-too-big (0x4c4b40000009) in the crate's chunk
    // decompression, 2026-12-14: a record inside a chunk claiming 83 TB.
    let e = frw_io::mcap_log::parse_mcap(
        &data("fuzz_record_length_in_chunk.mcap"),
        Path::new("z.mcap"),
    )
    .unwrap_err();
    assert!(e.to_string().contains("z.mcap"), "{e}");
}
