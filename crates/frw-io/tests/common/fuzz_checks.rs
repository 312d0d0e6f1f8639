//! The checks of frw's fuzz targets, one function per target: any bytes through a reader
//! must give a valid value or a clear error, never a panic. `fuzz/fuzz_targets/*.rs` hand
//! libFuzzer's inputs to these functions; `tests/fuzz_corpora.rs` replays every input of
//! the committed corpora (`fuzz/corpus/TARGET/`) through them in each test run.
#![allow(dead_code)]

use frw_diagnosis::measurement::on_grid;
use frw_diagnosis::measurement::{Between, CourseSpec, course_profile};
use frw_io::measurement::MeasurementFile;
use std::path::Path;
use std::sync::LazyLock;

const UNITS: [&str; 4] = ["m", "cm", "mm", "inch"];

fn description(handle: &str) -> MeasurementFile {
    let text = format!(
        r#"
[course]
profile = "course.csv"
[speed]
source = "speed"
column = "V"
unit = "km/h"
[dropouts]
handle = "{handle}"
max_gap = 0.05
[[sensors]]
name = "seat"
column = "A"
kind = "seat"
unit = "g"
gravity = true
[[sensors]]
name = "pot"
column = "P"
kind = "deflection"
station = 2
unit = "mm"
[[runs]]
name = "r1"
file = "r1.csv"
role = "fit"
"#
    );
    MeasurementFile::parse(&text, Path::new("fuzz.toml")).expect("a valid description")
}

static DESCRIPTIONS: LazyLock<[MeasurementFile; 3]> =
    LazyLock::new(|| ["split", "interpolate", "refuse"].map(description));

/// Grids up to this many samples are built (a larger one is valid, but not in a fuzz
/// iteration's time and memory).
const AFFORDABLE: f64 = 2e6;

/// Any bytes as a scenario file: parsing and validation must return Ok or a clear error,
/// never panic or hang. A valid scenario must also build its simulation (road included)
/// whenever the run is short enough to afford in a fuzz iteration.
pub fn scenario_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(sf) = frw_io::scenario_file::ScenarioFile::parse(text, Path::new("fuzz.toml")) {
        let s = &sf.scenario;
        if s.road.profile.is_none() && s.steps() < 20_000 && s.distance().is_ok_and(|d| d < 2_000.0)
        {
            let _ = sf.simulation().and_then(|sim| Ok(sim.run_collect()?));
        }
    }
}

/// Any bytes as a CSV table, road profile and run log: Ok or a clear error, never a panic.
pub fn csv_table(data: &[u8]) {
    if let Ok(t) = frw_io::csv::parse_table(data, Path::new("fuzz.csv")) {
        assert!(
            t.columns
                .iter()
                .all(|c| c.len() == t.rows() && c.iter().all(|v| v.is_finite()))
        );
        if let (Some(x), Some(z)) = (t.get("x"), t.get("z")) {
            let _ = frw_core::road::Profile::from_samples(x, z);
        }
    }
}

/// Any bytes as an frw MCAP log: Ok or a clear error, never a panic or an unbounded
/// allocation. Seeds are valid logs, so the mutations reach the chunk and JSON decoders.
pub fn mcap_log(data: &[u8]) {
    if let Ok(log) = frw_io::mcap_log::parse_mcap(data, Path::new("fuzz.mcap")) {
        let columns = &log.channels.columns;
        let n = columns.first().map_or(0, Vec::len);
        assert!(columns.iter().all(|c| c.len() == n));
    }
}

/// Any bytes as a measurement description: Ok or a clear error that names the file, line
/// and key, never a panic. What a parsed description derives (its speed columns, the
/// course's units, its sensors) must be Ok or an error too.
pub fn measurement_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(m) = MeasurementFile::parse(text, Path::new("fuzz.toml")) {
        let _ = m.spec.speed_columns();
        let _ = m.spec.course.scales();
        let _ = m.spec.validate(0.5);
        let _ = m.scenario_path();
    }
}

/// Any bytes as a course profile: the first byte picks the columns' units and whether a
/// spacing is given, the rest is the CSV. Reading it must give a course with finite,
/// evenly spaced samples or a clear error, never a panic.
pub fn course_csv(data: &[u8]) {
    let Some((&pick, csv)) = data.split_first() else {
        return;
    };
    let Ok(table) = frw_io::csv::parse_table(csv, Path::new("course.csv")) else {
        return;
    };
    let (Some(x), Some(z)) = (table.get("x"), table.get("z")) else {
        return;
    };
    let spec = CourseSpec {
        profile: "course.csv".into(),
        x_column: "x".into(),
        z_column: "z".into(),
        unit: UNITS[(pick & 3) as usize].into(),
        x_unit: (pick & 4 != 0).then(|| UNITS[((pick >> 4) & 3) as usize].into()),
        z_unit: (pick & 8 != 0).then(|| UNITS[((pick >> 6) & 3) as usize].into()),
        dx: (pick & 0x30 == 0x30).then_some(0.01),
        between: Between::Linear,
        noise: None,
        footprint: None,
    };
    // a spacing far finer than the course is long is refused before it is allocated
    if let Ok(p) = course_profile(&spec, x, z) {
        assert!(p.dx() > 0.0 && p.dx().is_finite());
        assert!(p.z().iter().all(|v| v.is_finite()));
    }
}

/// Any bytes as a data logger's run file for a fixed description: a seat accelerometer
/// in g with gravity, a deflection in mm and the speed in km/h, time in s; the first
/// byte picks how dropouts are handled. Reading the columns (empty cells are missing)
/// and putting the run on one grid (dropouts, rates, speed) must give channels as long
/// as the grid and a finite speed >= 0, or a clear error, never a panic.
pub fn logger_csv(data: &[u8]) {
    let Some((&pick, csv)) = data.split_first() else {
        return;
    };
    let m = &DESCRIPTIONS[(pick % 3) as usize];
    let Ok(raw) = m.parse_run(csv, Path::new("r1.csv")) else {
        return;
    };
    let sensors = m.spec.validate(0.5).expect("validated");
    let speed = m.spec.speed_columns().expect("validated");
    let span = |s: &frw_diagnosis::measurement::Series| {
        let (a, b) = (
            s.t.first().copied().unwrap_or(0.0),
            s.t.last().copied().unwrap_or(0.0),
        );
        let step =
            s.t.windows(2)
                .map(|w| w[1] - w[0])
                .fold(f64::INFINITY, f64::min);
        (b - a) / step
    };
    if !raw.series.iter().all(|s| span(s).abs() < AFFORDABLE) {
        return;
    }
    if let Ok(g) = on_grid(&m.spec, &sensors, &speed, &raw, "r1") {
        assert_eq!(g.ok.len(), g.len);
        assert_eq!(g.speed.len(), g.len);
        assert!(g.channels.iter().all(|(_, c)| c.len() == g.len));
        assert!(g.speed.iter().all(|v| *v >= 0.0 && v.is_finite()));
        assert!(g.fs > 0.0 && g.fs.is_finite() && g.slowest <= g.fs * (1.0 + 1e-9));
    }
}
