//! Roads: ISO 8608 class profiles and their PSD check.

use frw_core::road::{Method, Profile, RoadClass, RoadSpec, iso_psd as target};
use frw_ops::analysis::psd_report;
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;

use crate::error::{Error, Result};
use crate::{Pair, to_py, vec};

/// A profile as (x, z) arrays (m).
pub fn xz<'py>(py: Python<'py>, p: &Profile) -> Pair<'py> {
    let x: Vec<f64> = (0..p.z().len())
        .map(|k| p.x_start() + k as f64 * p.dx())
        .collect();
    (PyArray1::from_vec(py, x), PyArray1::from_slice(py, p.z()))
}

fn method(name: &str) -> Result<Method> {
    match name {
        "fwn" => Ok(Method::Fwn),
        "harmonic" => Ok(Method::Harmonic),
        other => Err(Error::Input(format!(
            "unknown road method `{other}`: use \"fwn\" or \"harmonic\""
        ))),
    }
}

/// Synthesises a class road → (x, z).
#[pyfunction]
fn road_synthesize<'py>(
    py: Python<'py>,
    class: &str,
    length: f64,
    method_name: &str,
    seed: u64,
    dx: f64,
) -> Result<Pair<'py>> {
    let spec = RoadSpec::class(RoadClass::parse(class)?, method(method_name)?, seed, dx);
    let p = py.detach(|| spec.synthesize(length))?;
    Ok(xz(py, &p))
}

/// The PSD check of a profile against a class → the report `frw road --json` holds.
#[pyfunction]
fn road_psd_check<'py>(
    py: Python<'py>,
    z: PyReadonlyArray1<'py, f64>,
    dx: f64,
    class: &str,
) -> Result<Bound<'py, PyAny>> {
    let class = RoadClass::parse(class)?;
    let p = Profile::new(0.0, dx, vec(&z))?;
    let r = py.detach(|| psd_report(&p, class))?;
    to_py(py, &r)
}

/// The target PSD Gd(n) (m³) of a class at wavenumbers n (cycles/m).
#[pyfunction]
fn road_iso_psd<'py>(
    py: Python<'py>,
    n: PyReadonlyArray1<'py, f64>,
    class: &str,
) -> Result<Bound<'py, PyArray1<f64>>> {
    let gd = RoadClass::parse(class)?.gd_n0();
    Ok(PyArray1::from_vec(
        py,
        vec(&n).into_iter().map(|n| target(gd, n)).collect(),
    ))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let gd: std::collections::BTreeMap<String, f64> = RoadClass::ALL
        .iter()
        .map(|c| (format!("{c:?}"), c.gd_n0()))
        .collect();
    m.add("GD_N0", gd)?;
    m.add_function(wrap_pyfunction!(road_synthesize, m)?)?;
    m.add_function(wrap_pyfunction!(road_psd_check, m)?)?;
    m.add_function(wrap_pyfunction!(road_iso_psd, m)?)?;
    Ok(())
}
