//! The design search's errors.

/// What can go wrong in a design search.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// The design description is invalid; the message names the key and says how to fix it.
    #[error("{0}")]
    Input(String),
    /// The model refused a design's scenario, or a run failed.
    #[error(transparent)]
    Core(#[from] frw_core::Error),
    /// The search was interrupted; the designs evaluated so far are kept.
    #[error("the design search was interrupted")]
    Interrupted,
}

/// `Result` with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
