//! Any bytes as a course profile: the first byte picks the columns' units and whether a
//! spacing is given, the rest is the CSV. Reading it must give a course with finite,
//! evenly spaced samples or a clear error, never a panic.
#![no_main]

use std::path::Path;

use frw_diagnosis::measurement::{Between, CourseSpec, course_profile};
use libfuzzer_sys::fuzz_target;

const UNITS: [&str; 4] = ["m", "cm", "mm", "inch"];

fuzz_target!(|data: &[u8]| {
    let Some((&pick, csv)) = data.split_first() else { return };
    let Ok(table) = frw_io::csv::parse_table(csv, Path::new("course.csv")) else { return };
    let (Some(x), Some(z)) = (table.get("x"), table.get("z")) else { return };
    let spec = CourseSpec {
        profile: "course.csv".into(),
        x_column: "x".into(),
        z_column: "z".into(),
        unit: UNITS[(pick & 3) as usize].into(),
        x_unit: (pick & 4 != 0).then(|| UNITS[((pick >> 4) & 3) as usize].into()),
        z_unit: (pick & 8 != 0).then(|| UNITS[((pick >> 6) & 3) as usize].into()),
        dx: (pick & 0x30 == 0x30).then_some(0.01),
        between: Between::Linear,
    };
    // a spacing far finer than the course is long is refused before it is allocated
    if let Ok(p) = course_profile(&spec, x, z) {
        assert!(p.dx() > 0.0 && p.dx().is_finite());
        assert!(p.z().iter().all(|v| v.is_finite()));
    }
});
