//! The one error type of `frw-io`: every variant names the file and, where it can, the line,
//! the key or the column, and says how to fix the input.

use std::path::{Path, PathBuf};

/// Errors reading or writing frw's files.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The operating system refused a read or write.
    #[error("cannot {action} {}: {source}", path.display())]
    Io {
        /// What was attempted ("read", "create", …).
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A scenario file is malformed or holds a non-physical value.
    #[error("{}", scenario_display(path, *line, *column, message, hint.as_deref()))]
    Scenario {
        /// The scenario file.
        path: PathBuf,
        /// 1-based line (0 if unknown).
        line: usize,
        /// 1-based column (0 if unknown).
        column: usize,
        /// What is wrong, naming the key.
        message: String,
        /// How to fix it.
        hint: Option<String>,
    },
    /// A CSV file (run, profile, load–deflection data) is unusable.
    #[error("{}: line {line}: {message}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line of the problem (0 for the whole file).
        line: usize,
        /// What is wrong and how to fix it.
        message: String,
    },
    /// An MCAP log is unreadable, truncated or corrupt.
    #[error("{}: {message}", path.display())]
    Mcap {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A request is invalid; the message names the input and says how to fix it.
    #[error("{0}")]
    Input(String),
    /// A computation refused its input.
    #[error(transparent)]
    Core(#[from] frw_core::Error),
    /// The diagnosis refused its input (a measured run, an option).
    #[error(transparent)]
    Diagnosis(#[from] frw_diagnosis::Error),
}

fn scenario_display(
    path: &Path,
    line: usize,
    column: usize,
    message: &str,
    hint: Option<&str>,
) -> String {
    let at = match (line, column) {
        (0, _) => format!("{}", path.display()),
        (l, 0) => format!("{}:{l}", path.display()),
        (l, c) => format!("{}:{l}:{c}", path.display()),
    };
    let hint = hint.map(|h| format!("\n  hint: {h}")).unwrap_or_default();
    format!("{at}: {message}{hint}")
}

/// `Result` with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An [`Error::Io`] for `path`.
    pub fn io(action: &'static str, path: &Path, source: std::io::Error) -> Self {
        Error::Io {
            action,
            path: path.to_path_buf(),
            source,
        }
    }

    /// An [`Error::Csv`] for `path`.
    pub fn csv(path: &Path, line: usize, message: impl Into<String>) -> Self {
        Error::Csv {
            path: path.to_path_buf(),
            line,
            message: message.into(),
        }
    }

    /// An [`Error::Mcap`] for `path`.
    pub fn mcap(path: &Path, message: impl ToString) -> Self {
        Error::Mcap {
            path: path.to_path_buf(),
            message: message.to_string(),
        }
    }

    /// Whether the error is about a file that could not be opened or written (as opposed to
    /// bad content): front ends map it to an OS error.
    pub fn is_io(&self) -> bool {
        matches!(self, Error::Io { .. })
    }
}
