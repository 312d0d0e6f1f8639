//! Ride criteria of any vertical acceleration record (ISO 2631-1, absorbed power, the
//! shock peak), and the wheel stiffness fit.

use frw_core::comfort;
use num_complex::Complex64;
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;

use crate::error::Result;
use crate::{to_py, vec};

/// ISO 2631-1 evaluation of an acceleration record.
#[pyfunction]
fn comfort_evaluate<'py>(
    py: Python<'py>,
    acc: PyReadonlyArray1<'py, f64>,
    fs: f64,
    filter: &str,
) -> Result<Bound<'py, PyAny>> {
    let a = vec(&acc);
    let power = comfort::PowerFilter::parse(filter)?;
    let c = py.detach(|| comfort::evaluate(&a, fs, power))?;
    to_py(py, &c)
}

/// Absorbed power (W) of a vertical acceleration record (m/s²).
#[pyfunction]
fn comfort_absorbed_power(
    py: Python<'_>,
    acc: PyReadonlyArray1<'_, f64>,
    fs: f64,
    filter: &str,
) -> Result<f64> {
    let a = vec(&acc);
    let power = comfort::PowerFilter::parse(filter)?;
    Ok(py.detach(|| comfort::absorbed_power(&a, fs, power))?)
}

/// The shock criterion (peak g, sample index) of a vertical seat acceleration (m/s²).
#[pyfunction]
fn comfort_shock_peak(
    py: Python<'_>,
    acc: PyReadonlyArray1<'_, f64>,
    fs: f64,
) -> Result<(f64, usize)> {
    let a = vec(&acc);
    Ok(py.detach(|| comfort::shock_peak(&a, fs))?)
}

/// Wk-weighted acceleration.
#[pyfunction]
fn comfort_weight<'py>(
    py: Python<'py>,
    acc: PyReadonlyArray1<'py, f64>,
    fs: f64,
) -> Result<Bound<'py, PyArray1<f64>>> {
    let a = vec(&acc);
    let w = py.detach(|| comfort::weight(&a, fs))?;
    Ok(PyArray1::from_vec(py, w))
}

/// The Wk weighting at frequencies f (Hz).
#[pyfunction]
fn comfort_wk<'py>(
    py: Python<'py>,
    f: PyReadonlyArray1<'py, f64>,
) -> Bound<'py, PyArray1<Complex64>> {
    PyArray1::from_vec(py, vec(&f).into_iter().map(comfort::wk).collect())
}

/// Wheel stiffness fit → {linear, quadratic}.
#[pyfunction]
fn wheel_fit<'py>(
    py: Python<'py>,
    deflection: PyReadonlyArray1<'py, f64>,
    load: PyReadonlyArray1<'py, f64>,
) -> Result<Bound<'py, PyAny>> {
    to_py(py, &frw_core::wheel::fit(&vec(&deflection), &vec(&load))?)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(comfort_evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(comfort_absorbed_power, m)?)?;
    m.add_function(wrap_pyfunction!(comfort_shock_peak, m)?)?;
    m.add_function(wrap_pyfunction!(comfort_weight, m)?)?;
    m.add_function(wrap_pyfunction!(comfort_wk, m)?)?;
    m.add_function(wrap_pyfunction!(wheel_fit, m)?)?;
    Ok(())
}
