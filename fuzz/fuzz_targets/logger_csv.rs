//! Any bytes as a data logger's run file for a fixed description: a seat accelerometer
//! in g with gravity, a deflection in mm and the speed in km/h, time in s; the first
//! byte picks how dropouts are handled. Reading the columns (empty cells are missing)
//! and putting the run on one grid (dropouts, rates, speed) must give channels as long
//! as the grid and a finite speed >= 0, or a clear error, never a panic.
#![no_main]

use std::path::Path;
use std::sync::LazyLock;

use frw_diagnosis::measurement::on_grid;
use frw_io::measurement::MeasurementFile;
use libfuzzer_sys::fuzz_target;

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

fuzz_target!(|data: &[u8]| {
    let Some((&pick, csv)) = data.split_first() else { return };
    let m = &DESCRIPTIONS[(pick % 3) as usize];
    let Ok(raw) = m.parse_run(csv, Path::new("r1.csv")) else { return };
    let sensors = m.spec.validate(0.5).expect("validated");
    let speed = m.spec.speed_columns().expect("validated");
    let span = |s: &frw_diagnosis::measurement::Series| {
        let (a, b) = (s.t.first().copied().unwrap_or(0.0), s.t.last().copied().unwrap_or(0.0));
        let step = s.t.windows(2).map(|w| w[1] - w[0]).fold(f64::INFINITY, f64::min);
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
});
