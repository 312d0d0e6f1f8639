//! The eleven commands of `frw`, each run by the same library function as the command line:
//! `command(name, request)` takes the request's keys (those of the `frw_ops` request
//! type; the CLI's options under their own names) and returns the report `frw <name>
//! --json` prints. Progress bars and the HTML reports are the command line's alone.

use frw_core::channels::Sample;
use frw_core::channels::Sink;
use pyo3::prelude::*;
use serde::de::DeserializeOwned;

use crate::error::{Error, Result, depythonize};
use crate::to_py;

/// A run's samples watched by no one.
struct Unwatched;

impl Sink for Unwatched {
    fn record(&mut self, _: &Sample) -> std::ops::ControlFlow<()> {
        std::ops::ControlFlow::Continue(())
    }
}

fn request<T: DeserializeOwned>(r: &Bound<'_, PyAny>, name: &str) -> Result<T> {
    depythonize(r, &format!("the `{name}` request"))
}

/// Runs command `name` on `request` (a dict) → its `--json` report.
#[pyfunction]
fn command<'py>(
    py: Python<'py>,
    name: &str,
    request: &Bound<'py, PyAny>,
) -> Result<Bound<'py, PyAny>> {
    use frw_ops::{analysis, diagnose, run, sweep};
    let json = match name {
        "run" => {
            let req: run::RunRequest = self::request(request, name)?;
            to_json(&py.detach(|| run::run(&req, |_, _| Unwatched))?.2)?
        }
        "check" => {
            let req: run::CheckRequest = self::request(request, name)?;
            to_json(&run::check(&req)?.2)?
        }
        "compare" => {
            let req: run::CompareRequest = self::request(request, name)?;
            to_json(&py.detach(|| run::compare(&req, |_, _| Unwatched))?.report)?
        }
        "modes" => to_json(&analysis::modes(&self::request(request, name)?)?.1)?,
        "road" => to_json(&analysis::road(&self::request(request, name)?)?.1)?,
        "fit-wheel" => to_json(&analysis::fit_wheel(&self::request(request, name)?)?)?,
        "spectra" => to_json(&analysis::spectra(&self::request(request, name)?)?)?,
        "sweep" => {
            let req: sweep::SweepRequest = self::request(request, name)?;
            let swept = py.detach(|| -> frw_ops::Result<_> {
                let s = sweep::Sweep::load(&req.sweep)?;
                sweep::sweep(&req, &s, &|| {}, &mut |_| Ok(()))
            })?;
            to_json(&swept.report)?
        }
        "twin" => {
            let req: diagnose::TwinRequest = self::request(request, name)?;
            to_json(&py.detach(|| diagnose::twin(req))?)?
        }
        "design" => {
            let req: frw_ops::design::DesignRequest = self::request(request, name)?;
            let never = std::sync::atomic::AtomicBool::new(false);
            to_json(&py.detach(|| frw_ops::design::design(&req, &|_, _, _| {}, &never))?)?
        }
        "diagnose" => {
            let req: diagnose::DiagnoseRequest = self::request(request, name)?;
            to_json(&py.detach(|| diagnose::diagnose(&req))?.report(None))?
        }
        other => {
            return Err(Error::Input(format!(
                "no command `{other}`: give one of run, check, compare, modes, road, fit-wheel, \
                 spectra, sweep, twin, diagnose, design"
            )));
        }
    };
    to_py(py, &json)
}

/// A report as the JSON value `--json` prints (non-finite numbers as null, as there).
fn to_json<T: serde::Serialize>(r: &T) -> Result<serde_json::Value> {
    serde_json::to_value(r).map_err(|e| Error::Input(format!("the report as JSON: {e}")))
}

/// Evaluates designs of a design file over its mission → their rows (as `frw design`'s).
#[pyfunction]
fn design_evaluate<'py>(
    py: Python<'py>,
    design: std::path::PathBuf,
    designs: Vec<Vec<f64>>,
) -> Result<Bound<'py, PyAny>> {
    let rows = py.detach(|| frw_ops::design::evaluate(&design, &designs))?;
    to_py(py, &to_json(&rows)?)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(command, m)?)?;
    m.add_function(wrap_pyfunction!(design_evaluate, m)?)?;
    Ok(())
}
