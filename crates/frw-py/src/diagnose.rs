//! The sim-to-real diagnosis, of measured runs or of a measurement description, and the
//! twin cases that check it blind.

use std::path::PathBuf;

use frw_diagnosis::diagnose::Options;
use frw_diagnosis::diagnose::measured::MeasuredRun;
use numpy::PyReadonlyArray1;
use pyo3::prelude::*;

use crate::error::{Result, depythonize};
use crate::scenario::PyScenario;
use crate::{Columns, columns, to_py, vec};

/// A measured run from Python: a file path, or (names, columns).
#[derive(FromPyObject)]
enum RunArg<'py> {
    Columns(Vec<String>, Vec<PyReadonlyArray1<'py, f64>>),
    Path(PathBuf),
}

fn measured(arg: RunArg<'_>, label: &str, speed: Option<f64>) -> Result<MeasuredRun> {
    Ok(match arg {
        RunArg::Path(p) => frw_io::measured::read_measured(&p, speed)?,
        RunArg::Columns(names, cols) => {
            let cols: Vec<Vec<f64>> = cols.iter().map(vec).collect();
            MeasuredRun::new(label, &names, &cols, speed)?
        }
    })
}

fn options(o: &Bound<'_, PyAny>) -> Result<Options> {
    let opt: Options = depythonize(o, "diagnose options")?;
    opt.validate()?;
    Ok(opt)
}

/// The sim-to-real diagnosis (`frw diagnose`) → the diagnosis report.
#[pyfunction]
#[pyo3(signature = (scenario, fit, holdout, options))]
fn diagnose<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    fit: RunArg<'_>,
    holdout: Option<RunArg<'_>>,
    options: &Bound<'py, PyAny>,
) -> Result<Bound<'py, PyAny>> {
    let sc = &scenario.file().scenario;
    let opt = self::options(options)?;
    let speed = sc.run.speed.constant("run.speed").ok();
    let fit = measured(fit, "fit", speed)?;
    let holdout = holdout.map(|h| measured(h, "holdout", speed)).transpose()?;
    let d = py.detach(|| frw_diagnosis::diagnose::diagnose(sc, fit, holdout, &opt))?;
    to_py(py, &d)
}

/// A measurement description from Python: a TOML path, or the description as a dict
/// with the directory its file names are relative to.
#[derive(FromPyObject)]
enum MeasurementArg<'py> {
    Path(PathBuf),
    Spec(Bound<'py, PyAny>, PathBuf),
}

/// The diagnosis of a measurement description (`frw diagnose --measurement`) →
/// {"diagnosis": ..., "runs": [...]}.
#[pyfunction]
#[pyo3(signature = (scenario, measurement, options))]
fn diagnose_measurement<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    measurement: MeasurementArg<'py>,
    options: &Bound<'py, PyAny>,
) -> Result<Bound<'py, PyAny>> {
    let opt = self::options(options)?;
    let mf = match measurement {
        MeasurementArg::Path(p) => frw_io::measurement::MeasurementFile::load(&p)?,
        MeasurementArg::Spec(spec, base) => {
            let spec: frw_diagnosis::measurement::MeasurementSpec =
                depythonize(&spec, "measurement")?;
            frw_io::measurement::MeasurementFile::from_spec(spec, &base)?
        }
    };
    let sc = &scenario.file().scenario;
    let md = py.detach(|| mf.diagnose(sc, &opt))?;
    to_py(py, &md)
}

/// A twin case for Python: the answer, then the fit and held-out runs as (names, columns).
type TwinCase<'py> = (
    Bound<'py, PyAny>,
    (Vec<String>, Columns<'py>),
    (Vec<String>, Columns<'py>),
);

/// One `frw twin` case → (answer, fit (names, columns), held-out (names, columns)).
#[pyfunction]
fn twin_case<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    hidden: &str,
    seed: u64,
    options: &Bound<'py, PyAny>,
) -> Result<TwinCase<'py>> {
    let h = frw_diagnosis::twin::Hidden::parse(hidden)?;
    let opt: frw_diagnosis::twin::TwinOptions = depythonize(options, "twin options")?;
    opt.validate()?;
    let sc = &scenario.file().scenario;
    let (answer, [a, b]) = py.detach(|| frw_diagnosis::twin::make_case(sc, h, seed, &opt))?;
    Ok((
        to_py(py, &answer)?,
        (a.names, columns(py, a.columns)),
        (b.names, columns(py, b.columns)),
    ))
}

/// The next test of a diagnosis (`frw diagnose --plan`), from its report as `--json`
/// writes it → its ranking and best test.
#[pyfunction]
fn next_test<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    report: &Bound<'py, PyAny>,
    plan: &Bound<'py, PyAny>,
) -> Result<Bound<'py, PyAny>> {
    let ev: frw_diagnosis::plan::Evidence = depythonize(report, "diagnosis report")?;
    let plan: frw_diagnosis::plan::Plan = depythonize(plan, "plan")?;
    let sc = &scenario.file().scenario;
    let nt = py.detach(|| frw_diagnosis::plan::next_test(sc, &ev, &plan))?;
    to_py(py, &nt)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(next_test, m)?)?;
    m.add_function(wrap_pyfunction!(diagnose, m)?)?;
    m.add_function(wrap_pyfunction!(diagnose_measurement, m)?)?;
    m.add_function(wrap_pyfunction!(twin_case, m)?)?;
    Ok(())
}
