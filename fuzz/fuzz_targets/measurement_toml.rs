//! Any bytes as a measurement description: Ok or a clear error that names the file, line
//! and key, never a panic. What a parsed description derives (its speed columns, the
//! course's units, its sensors) must be Ok or an error too.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(m) = frw_io::measurement::MeasurementFile::parse(text, Path::new("fuzz.toml")) {
        let _ = m.spec.speed_columns();
        let _ = m.spec.course.scales();
        let _ = m.spec.validate(0.5);
        let _ = m.scenario_path();
    }
});
