//! The one error type of `frw-ops`.
//!
//! A command fails because its request is invalid ([`Error::Input`]: the message names the
//! option and says how to fix it) or because a file, or a value in it, was refused on the
//! way ([`Error::Io`]: frw-io's error, which names the file, the line and the key, and
//! carries the model's and the diagnosis's refusals located there).

/// Errors of the operations layer.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written, or its content was refused.
    #[error(transparent)]
    Io(#[from] frw_io::Error),
    /// A request is invalid; the message names the input and says how to fix it.
    #[error("{0}")]
    Input(String),
    /// Work on a file failed: "simulating scenario.toml: ...", "diagnosing fit.csv: ...".
    #[error("{doing} {}: {cause}", path.display())]
    During {
        /// What was being done ("simulating", "diagnosing").
        doing: &'static str,
        /// The scenario, the fit run or the measurement description.
        path: std::path::PathBuf,
        /// Why.
        cause: Box<frw_io::Error>,
    },
}

/// `Result` with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl From<frw_core::Error> for Error {
    fn from(e: frw_core::Error) -> Self {
        Error::Io(frw_io::Error::Core(e))
    }
}

impl From<frw_design::Error> for Error {
    fn from(e: frw_design::Error) -> Self {
        match e {
            frw_design::Error::Core(c) => c.into(),
            other => Error::Input(other.to_string()),
        }
    }
}

impl From<frw_diagnosis::Error> for Error {
    fn from(e: frw_diagnosis::Error) -> Self {
        Error::Io(frw_io::Error::Diagnosis(e))
    }
}

impl Error {
    /// `cause` while `doing` something to `path`; an error that already says so is kept.
    pub fn during(doing: &'static str, path: &std::path::Path, cause: Error) -> Error {
        match cause {
            Error::Io(e) => Error::During {
                doing,
                path: path.to_path_buf(),
                cause: Box::new(e),
            },
            other => other,
        }
    }

    /// Whether the error is about a file that could not be opened or written (as opposed to
    /// bad content): front ends map it to an OS error.
    pub fn is_io(&self) -> bool {
        match self {
            Error::Io(e) => e.is_io(),
            Error::During { cause, .. } => cause.is_io(),
            Error::Input(_) => false,
        }
    }
}
