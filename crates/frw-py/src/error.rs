//! Errors raised in Python: bad input as `frw.errors.InputError` (a `ValueError`), files
//! that cannot be read or written as `frw.errors.FileError` (an `OSError`).

use pyo3::prelude::*;
use pyo3::types::PyType;

/// An error of the bindings, raised in Python as its `frw.errors` class.
#[derive(Debug)]
pub enum Error {
    /// A file could not be read or written.
    File(String),
    /// The input is invalid.
    Input(String),
    /// Already a Python exception.
    Python(PyErr),
}

/// `Result` with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// A file error (`OSError`) where the operating system refused a read or write, an
    /// input error otherwise.
    fn classed(is_io: bool, message: String) -> Self {
        if is_io {
            Error::File(message)
        } else {
            Error::Input(message)
        }
    }
}

impl From<frw_io::Error> for Error {
    fn from(e: frw_io::Error) -> Self {
        Error::classed(e.is_io(), e.to_string())
    }
}

impl From<frw_core::Error> for Error {
    fn from(e: frw_core::Error) -> Self {
        Error::Input(e.to_string())
    }
}

impl From<frw_ops::Error> for Error {
    fn from(e: frw_ops::Error) -> Self {
        Error::classed(e.is_io(), e.to_string())
    }
}

impl From<frw_diagnosis::Error> for Error {
    fn from(e: frw_diagnosis::Error) -> Self {
        Error::Input(e.to_string())
    }
}

impl From<pythonize::PythonizeError> for Error {
    fn from(e: pythonize::PythonizeError) -> Self {
        Error::Input(e.to_string())
    }
}

impl From<PyErr> for Error {
    fn from(e: PyErr) -> Self {
        Error::Python(e)
    }
}

impl From<Error> for PyErr {
    fn from(e: Error) -> Self {
        let (name, msg) = match e {
            Error::File(m) => ("FileError", m),
            Error::Input(m) => ("InputError", m),
            Error::Python(e) => return e,
        };
        Python::attach(|py| {
            match py
                .import("frw.errors")
                .and_then(|m| m.getattr(name))
                .and_then(|c| Ok(c.cast_into::<PyType>()?))
            {
                Ok(cls) => PyErr::from_type(cls, msg),
                Err(e) => e,
            }
        })
    }
}

/// Reads a Python value as `T`; the message names `what`.
pub fn depythonize<'a, T: serde::Deserialize<'a>>(
    value: &'a Bound<'_, PyAny>,
    what: &str,
) -> Result<T> {
    pythonize::depythonize(value).map_err(|e| Error::Input(format!("{what}: {e}")))
}
