//! Simulation: every channel of a run as numpy arrays, the figures of a run, logs read
//! back.

use std::path::PathBuf;

use frw_core::channels::NAMES;
use numpy::PyReadonlyArray1;
use pyo3::prelude::*;

use crate::error::Result;
use crate::scenario::PyScenario;
use crate::{Columns, Pair, columns, to_py, vec};

/// Channel names, their columns, and a report.
type Table<'py> = (Vec<String>, Columns<'py>, Bound<'py, PyAny>);

/// A log read back: its table and the static wheel loads and deflections, if logged.
type LogTable<'py> = (
    Vec<String>,
    Columns<'py>,
    Bound<'py, PyAny>,
    Option<(Vec<f64>, Vec<f64>)>,
);

fn names() -> Vec<String> {
    NAMES.iter().map(|s| s.to_string()).collect()
}

/// Simulates → (channel names, columns, run info: static loads, mode, output rate, road).
#[pyfunction]
fn simulate<'py>(py: Python<'py>, scenario: &PyScenario) -> Result<Table<'py>> {
    let sf = scenario.file();
    let (ch, info) = py.detach(|| frw_ops::run::simulate(sf))?;
    Ok((names(), columns(py, ch.columns), to_py(py, &info)?))
}

/// Simulates with streaming statistics only → {metrics, comfort, shock} (a sweep point).
#[pyfunction]
fn run_figures<'py>(py: Python<'py>, scenario: &PyScenario) -> Result<Bound<'py, PyAny>> {
    let sf = scenario.file();
    let f = py.detach(|| frw_ops::run::run_figures(sf))?;
    to_py(py, &f)
}

/// Simulates scenarios with streaming statistics only, those on one road together in
/// an ensemble → one {metrics, comfort, shock} per scenario (a chunk of sweep points).
#[pyfunction]
fn run_figures_batch<'py>(
    py: Python<'py>,
    scenarios: Vec<PyRef<'py, PyScenario>>,
) -> Result<Vec<Bound<'py, PyAny>>> {
    let files: Vec<frw_io::scenario_file::ScenarioFile> =
        scenarios.iter().map(|s| s.file().clone()).collect();
    let batch = py.detach(|| frw_ops::run::run_batch(&files));
    batch.figures.into_iter().map(|f| to_py(py, &f?)).collect()
}

/// The scenario's road profile → (x, z) (synthesised with its fade-in, or read).
#[pyfunction]
fn scenario_road<'py>(py: Python<'py>, scenario: &PyScenario) -> Result<Pair<'py>> {
    let sf = scenario.file();
    let sim = py.detach(|| sf.simulation())?;
    Ok(crate::road::xz(py, &sim.road))
}

/// Reads an frw log (.mcap or .csv) → (names, columns, metadata records, the static
/// wheel loads (N) and deflections (m) or None).
#[pyfunction]
fn read_log<'py>(py: Python<'py>, path: PathBuf) -> Result<LogTable<'py>> {
    let log = py.detach(|| frw_io::mcap_log::read_log(&path))?;
    let md = to_py(py, &log.metadata)?;
    let loads = log
        .static_loads(&path)?
        .map(|(l, d)| (l.to_vec(), d.to_vec()));
    Ok((
        log.channels.names,
        columns(py, log.channels.columns),
        md,
        loads,
    ))
}

/// Tables 5–7 statistics and ISO 2631-1 comfort of named columns at `fs` Hz →
/// {channels, comfort}.
#[pyfunction]
fn channel_figures<'py>(
    py: Python<'py>,
    names: Vec<String>,
    cols: Vec<PyReadonlyArray1<'py, f64>>,
    fs: f64,
    seat_x: Option<f64>,
    filter: &str,
) -> Result<Bound<'py, PyAny>> {
    let data: Vec<Vec<f64>> = cols.iter().map(vec).collect();
    let power = frw_core::comfort::PowerFilter::parse(filter)?;
    let f = py.detach(|| frw_ops::run::channel_figures(&names, data, fs, seat_x, power))?;
    to_py(py, &f)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(run_figures, m)?)?;
    m.add_function(wrap_pyfunction!(run_figures_batch, m)?)?;
    m.add("CHUNK", frw_core::ensemble::WIDE)?;
    m.add_function(wrap_pyfunction!(scenario_road, m)?)?;
    m.add_function(wrap_pyfunction!(read_log, m)?)?;
    m.add_function(wrap_pyfunction!(channel_figures, m)?)?;
    Ok(())
}
