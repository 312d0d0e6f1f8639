//! Any bytes as an frw MCAP log: Ok or a clear error, never a panic or an unbounded
//! allocation. Seeds are valid logs, so the mutations reach the chunk and JSON decoders.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(log) = frw_io::mcap_log::parse_mcap(data, Path::new("fuzz.mcap")) {
        let columns = &log.channels.columns;
        let n = columns.first().map_or(0, Vec::len);
        assert!(columns.iter().all(|c| c.len() == n));
    }
});
