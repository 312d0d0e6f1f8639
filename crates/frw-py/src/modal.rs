//! The linearised model: modes, FRFs and analytic response PSDs.

use frw_core::channels::NAMES;
use frw_core::modal::{
    LinearModel, frf as model_frf, response_psd as model_psd, response_rms as model_rms,
};
use frw_ops::analysis;
use num_complex::Complex64;
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;

use crate::error::Result;
use crate::scenario::PyScenario;
use crate::{Columns, columns, to_py, vec};

/// Channel names and complex columns.
type ComplexColumns<'py> = (Vec<String>, Vec<Bound<'py, PyArray1<Complex64>>>);

fn linear(scenario: &PyScenario) -> Result<(LinearModel, f64)> {
    let sc = &scenario.file().scenario;
    let lm = LinearModel::at(&sc.model()?, None)?;
    Ok((lm, sc.run.speed.constant("run.speed")?))
}

fn names() -> Vec<String> {
    NAMES.iter().map(|s| s.to_string()).collect()
}

/// Undamped and damped modes → {scenario, wheel_stiffness, undamped, damped} (as
/// `frw modes --json`).
#[pyfunction]
#[pyo3(signature = (scenario, wheel_stiffness=None))]
fn modes<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    wheel_stiffness: Option<f64>,
) -> Result<Bound<'py, PyAny>> {
    to_py(py, &analysis::modes_of(scenario.file(), wheel_stiffness)?)
}

/// Linear FRFs from the road under station 1 → (names, complex columns over f).
#[pyfunction]
fn frf<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    f: PyReadonlyArray1<'py, f64>,
) -> Result<ComplexColumns<'py>> {
    let (lm, speed) = linear(scenario)?;
    let f = vec(&f);
    let cols = py.detach(|| {
        let mut cols = vec![Vec::with_capacity(f.len()); NAMES.len()];
        for &fi in &f {
            for (c, h) in cols.iter_mut().zip(model_frf(&lm, speed, fi)) {
                c.push(h);
            }
        }
        cols
    });
    Ok((
        names(),
        cols.into_iter()
            .map(|c| PyArray1::from_vec(py, c))
            .collect(),
    ))
}

/// Analytic response PSDs on the scenario's synthetic road (its exact sampled spectrum)
/// → (names, columns over f in Hz).
#[pyfunction]
fn response_psd<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    f: PyReadonlyArray1<'py, f64>,
) -> Result<(Vec<String>, Columns<'py>)> {
    let (lm, speed) = linear(scenario)?;
    let spec = scenario.file().scenario.road.spec();
    let f = vec(&f);
    let cols = py.detach(|| model_psd(&lm, speed, |n| spec.profile_psd(n), &f));
    Ok((names(), columns(py, cols)))
}

/// Analytic RMS of every channel on the scenario's synthetic road: the trapezoidal
/// integral of the response PSDs over `f` (Hz, increasing) → (names, values).
#[pyfunction]
fn response_rms(
    py: Python<'_>,
    scenario: &PyScenario,
    f: PyReadonlyArray1<'_, f64>,
) -> Result<(Vec<String>, Vec<f64>)> {
    let (lm, speed) = linear(scenario)?;
    let spec = scenario.file().scenario.road.spec();
    let f = vec(&f);
    let rms = py.detach(|| model_rms(&lm, speed, |n| spec.profile_psd(n), &f));
    Ok((names(), rms.to_vec()))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(response_rms, m)?)?;
    m.add_function(wrap_pyfunction!(modes, m)?)?;
    m.add_function(wrap_pyfunction!(frf, m)?)?;
    m.add_function(wrap_pyfunction!(response_psd, m)?)?;
    Ok(())
}
