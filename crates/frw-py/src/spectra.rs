//! Spectral estimates with scipy.signal's conventions, band levels and peaks.

use frw_core::spectra::{self, ComplexSpectrum};
use num_complex::Complex64;
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;

use crate::error::Result;
use crate::{Pair, to_py, vec};

type ComplexPair<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<Complex64>>);

/// Welch PSD → (f, Pxx).
#[pyfunction]
fn welch<'py>(
    py: Python<'py>,
    x: PyReadonlyArray1<'py, f64>,
    fs: f64,
    nperseg: usize,
) -> Result<Pair<'py>> {
    let x = vec(&x);
    let s = py.detach(|| spectra::welch(&x, fs, nperseg))?;
    Ok((PyArray1::from_vec(py, s.f), PyArray1::from_vec(py, s.p)))
}

/// A two-signal complex estimate (csd, H1) with the GIL released.
fn complex_estimate<'py>(
    py: Python<'py>,
    x: &PyReadonlyArray1<'py, f64>,
    y: &PyReadonlyArray1<'py, f64>,
    fs: f64,
    nperseg: usize,
    estimate: fn(&[f64], &[f64], f64, usize) -> frw_core::Result<ComplexSpectrum>,
) -> Result<ComplexPair<'py>> {
    let (x, y) = (vec(x), vec(y));
    let s = py.detach(|| estimate(&x, &y, fs, nperseg))?;
    Ok((PyArray1::from_vec(py, s.f), PyArray1::from_vec(py, s.p)))
}

/// Cross-spectral density → (f, Pxy).
#[pyfunction]
fn csd<'py>(
    py: Python<'py>,
    x: PyReadonlyArray1<'py, f64>,
    y: PyReadonlyArray1<'py, f64>,
    fs: f64,
    nperseg: usize,
) -> Result<ComplexPair<'py>> {
    complex_estimate(py, &x, &y, fs, nperseg, spectra::csd)
}

/// H1 frequency response → (f, H).
#[pyfunction]
fn frf_h1<'py>(
    py: Python<'py>,
    x: PyReadonlyArray1<'py, f64>,
    y: PyReadonlyArray1<'py, f64>,
    fs: f64,
    nperseg: usize,
) -> Result<ComplexPair<'py>> {
    complex_estimate(py, &x, &y, fs, nperseg, spectra::frf_h1)
}

/// Magnitude-squared coherence → (f, Cxy).
#[pyfunction]
fn coherence<'py>(
    py: Python<'py>,
    x: PyReadonlyArray1<'py, f64>,
    y: PyReadonlyArray1<'py, f64>,
    fs: f64,
    nperseg: usize,
) -> Result<Pair<'py>> {
    let (x, y) = (vec(&x), vec(&y));
    let s = py.detach(|| spectra::coherence(&x, &y, fs, nperseg))?;
    Ok((PyArray1::from_vec(py, s.f), PyArray1::from_vec(py, s.p)))
}

/// 1/3-octave bands → [{center, lower, upper, power, level_db}].
#[pyfunction]
fn band_levels<'py>(
    py: Python<'py>,
    f: PyReadonlyArray1<'py, f64>,
    p: PyReadonlyArray1<'py, f64>,
    fmin: f64,
    fmax: f64,
) -> Result<Bound<'py, PyAny>> {
    to_py(py, &spectra::band_levels(&vec(&f), &vec(&p), fmin, fmax))
}

/// Spectral peaks → [{index, f, value, prominence_db}].
#[pyfunction]
fn find_peaks<'py>(
    py: Python<'py>,
    f: PyReadonlyArray1<'py, f64>,
    p: PyReadonlyArray1<'py, f64>,
    min_prominence_db: f64,
) -> Result<Bound<'py, PyAny>> {
    to_py(
        py,
        &spectra::find_peaks(&vec(&f), &vec(&p), min_prominence_db),
    )
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(welch, m)?)?;
    m.add_function(wrap_pyfunction!(csd, m)?)?;
    m.add_function(wrap_pyfunction!(frf_h1, m)?)?;
    m.add_function(wrap_pyfunction!(coherence, m)?)?;
    m.add_function(wrap_pyfunction!(band_levels, m)?)?;
    m.add_function(wrap_pyfunction!(find_peaks, m)?)?;
    Ok(())
}
