//! Measured runs for the diagnosis (CSV or MCAP, `docs/model.md` "Measured runs"), and the
//! files `frw twin` writes.

use std::path::{Path, PathBuf};

use frw_core::channels::Columns;
use frw_diagnosis::diagnose::measured::MeasuredRun;
use frw_diagnosis::twin::Answer;

use crate::error::{Error, Result};

/// Reads a measured run: `.mcap` (an frw log) or CSV with a header of dictionary names
/// plus an optional `speed` column; `speed` (m/s, the scenario's) is used when the file
/// has none.
pub fn read_measured(path: &Path, speed: Option<f64>) -> Result<MeasuredRun> {
    let Columns { names, columns } = if crate::mcap_log::is_mcap(path) {
        crate::mcap_log::read_mcap(path)?.channels
    } else {
        crate::csv::read_table(path)?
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
    runs: &[Columns; 2],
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

/// Writes one logger-style twin case: the logger's runs `runs/<id>_fit.csv` and
/// `runs/<id>_holdout.csv`, the course `runs/<id>_course.csv`, their description
/// `runs/<id>_measurement.toml`, the same runs in the ideal layout under `ideal/`, and
/// the answer apart in `answers/<id>.json`. Returns the description's path.
pub fn write_logger_case(
    dir: &Path,
    id: &str,
    answer: &Answer,
    case: &frw_diagnosis::twin::logger::LoggerCase,
) -> Result<PathBuf> {
    let run_dir = dir.join("runs");
    let ideal_dir = dir.join("ideal");
    for d in [&run_dir, &ideal_dir] {
        std::fs::create_dir_all(d).map_err(|source| Error::Io {
            action: "create directory",
            path: d.clone(),
            source,
        })?;
    }
    let table = |p: &Path, run: &Columns| {
        let names: Vec<&str> = run.names.iter().map(String::as_str).collect();
        let cols: Vec<&[f64]> = run.columns.iter().map(Vec::as_slice).collect();
        crate::csv::write_table(p, &names, &cols)
    };
    for (tag, (run, ideal)) in ["fit", "holdout"]
        .iter()
        .zip(case.runs.iter().zip(&case.ideal))
    {
        table(&run_dir.join(format!("{id}_{tag}.csv")), run)?;
        table(&ideal_dir.join(format!("{id}_{tag}.csv")), ideal)?;
    }
    crate::csv::write_table(
        &run_dir.join(format!("{id}_course.csv")),
        &["x", "z"],
        &[&case.course.0, &case.course.1],
    )?;
    let text = format!(
        "# frw twin --layout logger: what the files of case {id} hold (see frw's\n\
         # docs/ride-test-data.md). Diagnose with:\n\
         #   frw diagnose --model <nominal.toml> --measurement {id}_measurement.toml\n{}",
        toml::to_string(&case.spec).expect("descriptions serialise")
    );
    let p = run_dir.join(format!("{id}_measurement.toml"));
    crate::atomic::write_atomic(&p, |w| w.write_all(text.as_bytes()))?;
    let ans_dir = dir.join("answers");
    std::fs::create_dir_all(&ans_dir).map_err(|source| Error::Io {
        action: "create directory",
        path: ans_dir.clone(),
        source,
    })?;
    let mut value = serde_json::to_value(answer).expect("answers serialise");
    // where each run really started on the course (front station, m), for scoring
    value["course_starts"] = serde_json::json!(case.starts);
    let text = serde_json::to_string_pretty(&value).expect("answers serialise");
    crate::atomic::write_atomic(&ans_dir.join(format!("{id}.json")), |w| {
        w.write_all(text.as_bytes())
    })?;
    Ok(p)
}
