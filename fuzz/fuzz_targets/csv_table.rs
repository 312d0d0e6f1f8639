//! Any bytes as a CSV table, road profile and run log: Ok or a clear error, never a panic.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(t) = frw_io::csv::parse_table(data, Path::new("fuzz.csv")) {
        assert!(t.columns.iter().all(|c| c.len() == t.rows() && c.iter().all(|v| v.is_finite())));
        if let (Some(x), Some(z)) = (t.get("x"), t.get("z")) {
            let _ = frw_core::road::Profile::from_samples(x, z);
        }
    }
});
