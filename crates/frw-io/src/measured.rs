//! Measured runs for the diagnosis (CSV or MCAP, `MODEL.md` "Measured runs"), and the
//! files `frw twin` writes.

use std::path::{Path, PathBuf};

use frw_core::diagnose::measured::MeasuredRun;
use frw_core::twin::{Answer, TwinRun};

use crate::error::{Error, Result};

/// Reads a measured run: `.mcap` (an frw log) or CSV with a header of dictionary names
/// plus an optional `speed` column; `speed` (m/s, the scenario's) is used when the file
/// has none.
pub fn read_measured(path: &Path, speed: Option<f64>) -> Result<MeasuredRun> {
    let is_mcap = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("mcap"));
    let (names, columns) = if is_mcap {
        let log = crate::mcap_log::read_mcap(path)?;
        (log.names, log.columns)
    } else {
        let t = crate::csv::read_table(path)?;
        (t.names, t.columns)
    };
    let label = path.display().to_string();
    Ok(MeasuredRun::new(&label, &names, &columns, speed)?)
}

/// Writes one twin case: `runs/<id>_fit.csv`, `runs/<id>_holdout.csv` and, apart from
/// them, `answers/<id>.json`. Returns the three paths.
pub fn write_twin_case(
    dir: &Path,
    id: &str,
    answer: &Answer,
    runs: &[TwinRun; 2],
) -> Result<[PathBuf; 3]> {
    let run_dir = dir.join("runs");
    let ans_dir = dir.join("answers");
    for d in [&run_dir, &ans_dir] {
        std::fs::create_dir_all(d).map_err(|source| Error::Io {
            action: "create directory",
            path: d.clone(),
            source,
        })?;
    }
    let mut paths = Vec::new();
    for (run, tag) in runs.iter().zip(["fit", "holdout"]) {
        let p = run_dir.join(format!("{id}_{tag}.csv"));
        let names: Vec<&str> = run.names.iter().map(String::as_str).collect();
        let cols: Vec<&[f64]> = run.columns.iter().map(Vec::as_slice).collect();
        crate::csv::write_table(&p, &names, &cols)?;
        paths.push(p);
    }
    let p = ans_dir.join(format!("{id}.json"));
    let text = serde_json::to_string_pretty(answer).expect("answers serialise");
    crate::atomic::write_atomic(&p, |w| w.write_all(text.as_bytes()))?;
    paths.push(p);
    Ok(paths.try_into().expect("three paths"))
}
