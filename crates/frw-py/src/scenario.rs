//! Scenarios: `frw._frw.ScenarioFile` holds a validated scenario, the text it came from
//! and its path, so that nothing is parsed or validated again when it runs.

use std::path::{Path, PathBuf};

use frw_core::scenario::Scenario;
use frw_io::edit::{SHORTCUTS, resolve_key};
use frw_io::scenario_file::{ScenarioFile, to_toml};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::error::{Error, Result, depythonize};

/// A validated scenario (`frw.Scenario` wraps it).
#[pyclass(module = "frw._frw", name = "ScenarioFile", frozen)]
#[derive(Debug)]
pub struct PyScenario(pub ScenarioFile);

#[pymethods]
impl PyScenario {
    /// Reads and validates a scenario file.
    #[staticmethod]
    fn load(path: PathBuf) -> Result<Self> {
        Ok(PyScenario(ScenarioFile::load(&path)?))
    }

    /// Parses and validates TOML text; `path` names it in errors and anchors relative
    /// file names.
    #[staticmethod]
    fn parse(text: &str, path: PathBuf) -> Result<Self> {
        Ok(PyScenario(ScenarioFile::parse(text, &path)?))
    }

    /// Validates a scenario given as nested dicts (TOML sections).
    #[staticmethod]
    fn from_dict(data: &Bound<'_, PyAny>, path: PathBuf) -> Result<Self> {
        let sc: Scenario = depythonize(data, "scenario")?;
        Ok(PyScenario(ScenarioFile::parse(&to_toml(&sc), &path)?))
    }

    /// The scenario as nested dicts, every key explicit.
    fn to_dict<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        crate::to_py(py, &self.0.scenario)
    }

    /// The scenario as TOML text, every key explicit.
    fn to_toml(&self) -> String {
        to_toml(&self.0.scenario)
    }

    /// Where it came from (`<string>`, `<scenario>` for ones made in code).
    #[getter]
    fn path(&self) -> String {
        self.0.path.display().to_string()
    }

    /// The dotted key a shortcut or dotted key names (`speed` → `run.speed`).
    fn resolve(&self, key: &str) -> Result<String> {
        resolve_key(key, &self.0.keys()?, "scenario key").map_err(Error::Input)
    }

    /// A copy with some values changed ({shortcut or dotted key: value}), validated like
    /// a file.
    fn with_values(&self, values: &Bound<'_, PyDict>) -> Result<Self> {
        let table = self.0.keys()?;
        let mut set = vec![];
        for (k, v) in values.iter() {
            let name: String = k.extract()?;
            let key = resolve_key(&name, &table, "scenario key").map_err(Error::Input)?;
            set.push((key, depythonize::<toml::Value>(&v, &name)?));
        }
        Ok(PyScenario(self.0.with_values(&set)?))
    }

    /// Pickles as its TOML text and path (for executors in other processes).
    fn __reduce__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let parse = py.get_type::<PyScenario>().getattr("parse")?;
        let text = to_toml(&self.0.scenario);
        Ok((parse, PyTuple::new(py, [text, self.path()])?))
    }
}

impl PyScenario {
    /// The scenario file.
    pub fn file(&self) -> &ScenarioFile {
        &self.0
    }
}

/// The default scenario (every key at its default), named `<scenario>`.
#[pyfunction]
fn default_scenario() -> Result<PyScenario> {
    Ok(PyScenario(ScenarioFile::parse(
        "",
        Path::new("<scenario>"),
    )?))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScenario>()?;
    m.add(
        "SHORTCUTS",
        SHORTCUTS
            .iter()
            .copied()
            .collect::<std::collections::BTreeMap<_, _>>(),
    )?;
    m.add_function(wrap_pyfunction!(default_scenario, m)?)?;
    Ok(())
}
