//! Design sweeps: the grid of `frw_ops::sweep` (one expansion of axes into points for
//! the CLI and Python), and the limited speeds of its rows.

use std::path::Path;

use frw_ops::sweep::{Grid, RideLimit, ShockLimit, SweepPoint, SweepRow, limits, run_rows};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use crate::error::{Error, Result, depythonize};
use crate::scenario::PyScenario;
use crate::to_py;

/// A base scenario and its axes, every point validated (`frw.sweep` runs it).
#[pyclass(module = "frw._frw", name = "Grid", frozen)]
#[derive(Debug)]
struct PyGrid(Grid);

#[pymethods]
impl PyGrid {
    /// `axes` maps axis names (shortcuts or dotted keys, as for `frw sweep`) to lists of
    /// values; the last axis varies fastest.
    #[new]
    fn new(base: &PyScenario, axes: &Bound<'_, PyDict>) -> Result<Self> {
        let mut named = vec![];
        for (k, v) in axes.iter() {
            let name: String = k.extract()?;
            if !(v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>()) {
                return Err(Error::Input(format!(
                    "axis `{name}` must be a list of values, got {}",
                    v.get_type().name()?
                )));
            }
            let values: Vec<toml::Value> = depythonize(&v, &format!("axis `{name}`"))?;
            named.push((name, values));
        }
        Ok(PyGrid(Grid::new(
            Path::new("<sweep>"),
            base.file().clone(),
            named,
        )?))
    }

    fn __len__(&self) -> usize {
        self.0.len()
    }

    /// The dotted keys of the axes, in order.
    #[getter]
    fn keys(&self) -> Vec<String> {
        self.0.axes.iter().map(|a| a.key.clone()).collect()
    }

    /// The scenario of point `i`.
    fn point(&self, i: usize) -> Result<PyScenario> {
        Ok(PyScenario(self.0.point(i)?))
    }

    /// The coordinates of point `i` ({dotted key: value}).
    fn coordinates<'py>(&self, py: Python<'py>, i: usize) -> Result<Bound<'py, PyAny>> {
        let c: std::collections::BTreeMap<String, toml::Value> =
            self.0.coordinates(i).into_iter().collect();
        to_py(py, &c)
    }

    /// Points `indices`, ready to run anywhere (each pickles as its index, coordinates
    /// and scenario TOML): what [`sweep_rows`] takes.
    fn points<'py>(&self, py: Python<'py>, indices: Vec<usize>) -> Result<Vec<PointArg<'py>>> {
        indices
            .into_iter()
            .map(|i| {
                let p = self.0.sweep_point(i)?;
                Ok((p.index, to_py(py, &p.coordinates)?, PyScenario(p.scenario)))
            })
            .collect()
    }
}

/// A sweep point as it crosses to a worker: (index, coordinates, scenario).
type PointArg<'py> = (usize, Bound<'py, PyAny>, PyScenario);

/// Runs sweep points (from `Grid.points`), those on one road together in the ensemble
/// → their rows, as `frw sweep --json` prints them.
#[pyfunction]
fn sweep_rows<'py>(
    py: Python<'py>,
    points: Vec<(usize, Bound<'py, PyAny>, PyRef<'py, PyScenario>)>,
) -> Result<Vec<Bound<'py, PyAny>>> {
    let points: Vec<SweepPoint> = points
        .iter()
        .map(|(index, coordinates, scenario)| {
            Ok(SweepPoint {
                index: *index,
                coordinates: depythonize(coordinates, "sweep point coordinates")?,
                scenario: scenario.file().clone(),
            })
        })
        .collect::<Result<_>>()?;
    let rows = py.detach(|| run_rows(&points));
    rows.into_iter().map(|r| to_py(py, &r?)).collect()
}

/// The limited speeds of sweep rows (as `frw sweep`'s `limits`); `ride_limit` and
/// `shock_limit` are dicts of `[ride_limit]` and `[shock_limit]` keys, or None.
#[pyfunction]
#[pyo3(signature = (rows, ride_limit=None, shock_limit=None))]
fn sweep_limits<'py>(
    py: Python<'py>,
    rows: &Bound<'py, PyAny>,
    ride_limit: Option<&Bound<'py, PyAny>>,
    shock_limit: Option<&Bound<'py, PyAny>>,
) -> Result<Bound<'py, PyAny>> {
    let rows: Vec<SweepRow> = depythonize(rows, "sweep rows")?;
    let ride: Option<RideLimit> = ride_limit
        .map(|r| depythonize(r, "ride_limit"))
        .transpose()?;
    let shock: Option<ShockLimit> = shock_limit
        .map(|s| depythonize(s, "shock_limit"))
        .transpose()?;
    to_py(py, &limits(&rows, ride.as_ref(), shock.as_ref())?)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyGrid>()?;
    m.add_function(wrap_pyfunction!(sweep_limits, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_rows, m)?)?;
    Ok(())
}
