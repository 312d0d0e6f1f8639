//! `frw._frw`: the compiled core of the `frw` Python package, thin bindings of
//! `frw_ops` and `frw_core`.
//!
//! Scenarios cross the boundary as [`scenario::PyScenario`] objects, which hold the
//! validated Rust scenario; reports cross as Python objects built from the Rust report
//! types (`pythonize`), and arrays as numpy float64/complex128: no JSON text. Long
//! computations run with the GIL released (`py.detach`), so Python threads simulate in
//! parallel. Errors are raised as the Python classes of `frw.errors` ([`error`]).
//!
//! One file per area, as the Python package has: [`scenario`], [`simulate`], [`road`],
//! [`spectra`], [`modal`], [`comfort`], [`diagnose`], [`sweep`]; and [`commands`], the ten
//! commands of `frw` by name, each with the CLI's request and report.

mod comfort;
mod commands;
mod diagnose;
mod error;
mod modal;
mod road;
mod scenario;
mod simulate;
mod spectra;
mod sweep;

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use serde::Serialize;

use crate::error::Result;

/// Rust's allocations in the extension (run buffers, reports; the arrays handed to numpy
/// are freed through it too), as in the `frw` binary: freed pages are kept for reuse.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// A numpy array's values.
fn vec(a: &PyReadonlyArray1<'_, f64>) -> Vec<f64> {
    a.as_array().iter().copied().collect()
}

/// Columns as numpy arrays.
type Columns<'py> = Vec<Bound<'py, PyArray1<f64>>>;

/// Two arrays: (x, z), (f, Pxx).
type Pair<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

fn columns<'py>(py: Python<'py>, ch: Vec<Vec<f64>>) -> Columns<'py> {
    ch.into_iter().map(|c| PyArray1::from_vec(py, c)).collect()
}

/// A report as Python objects (dicts, lists, floats, strings).
fn to_py<'py, T: Serialize>(py: Python<'py>, report: &T) -> Result<Bound<'py, PyAny>> {
    Ok(pythonize::pythonize(py, report)?)
}

/// The compiled module.
#[pymodule]
fn _frw(m: &Bound<'_, PyModule>) -> PyResult<()> {
    frw_core::check_cpu().map_err(pyo3::exceptions::PyImportError::new_err)?;
    m.add("__version__", frw_core::VERSION)?;
    m.add("CHANNELS", frw_core::channels::NAMES.to_vec())?;
    scenario::register(m)?;
    simulate::register(m)?;
    road::register(m)?;
    spectra::register(m)?;
    modal::register(m)?;
    commands::register(m)?;
    comfort::register(m)?;
    diagnose::register(m)?;
    sweep::register(m)?;
    Ok(())
}
