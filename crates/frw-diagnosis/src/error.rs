//! The one error type of `frw-diagnosis`.
//!
//! A diagnosis fails either because the model refused its input (a scenario value, a step,
//! a road too short: [`frw_core::Error`], passed on as it is) or because a measured run is
//! unusable ([`Error::MeasuredData`], naming the run, what is wrong and how to fix it).

/// Errors raised by the diagnosis, the measured-run preparation and the twin generator.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum Error {
    /// The model refused a value: an option, a scenario key or an argument out of range.
    #[error(transparent)]
    Model(#[from] frw_core::Error),
    /// A measured run given to the diagnosis is unusable.
    #[error("measured run `{run}`: {reason}; {hint}")]
    MeasuredData {
        /// Which run (its file name).
        run: String,
        /// What is wrong, and where (column, row).
        reason: String,
        /// How to fix it.
        hint: String,
    },
}

/// `Result` with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// Shorthand for [`Error::MeasuredData`].
    pub fn measured(run: &str, reason: String, hint: &str) -> Self {
        Error::MeasuredData {
            run: run.to_string(),
            reason,
            hint: hint.to_string(),
        }
    }

    /// An option or key outside its range, as the model reports one
    /// ([`frw_core::Error::InvalidParameter`]: front ends locate the key in its file).
    pub fn param(key: &str, value: impl ToString, reason: &str, hint: &str) -> Self {
        Error::Model(frw_core::Error::param(key, value, reason, hint))
    }

    /// An unusable argument ([`frw_core::Error::InvalidInput`]): the message says what and
    /// how to fix it.
    pub fn input(message: String) -> Self {
        Error::Model(frw_core::Error::InvalidInput(message))
    }
}
