//! The one error type of `frw-core`.
//!
//! Every variant says what went wrong, where (the scenario key or the state
//! component), and how to fix it, so a front end can print it as it is.

/// Errors raised by the core computations.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum Error {
    /// A parameter is outside its physical range.
    #[error("invalid value for `{key}`: {value} ({reason}); {hint}")]
    InvalidParameter {
        /// Scenario key, e.g. `vehicle.hull_mass`.
        key: String,
        /// The rejected value, as written.
        value: String,
        /// Why it is rejected.
        reason: String,
        /// How to fix it.
        hint: String,
    },
    /// The integration step exceeds the RK4 stability bound of the linearised model.
    #[error(
        "integration step dt = {dt} s is too large for stability: the fastest mode has |lambda| = \
         {lambda_max:.1} rad/s ({f_max_hz:.2} Hz) and classical RK4 is stable only for \
         |lambda|*dt <= {bound:.3}; use `run.dt` <= {max_stable_dt:.3e} s (a few times smaller \
         for accuracy)"
    )]
    StepTooLarge {
        /// Requested step (s).
        dt: f64,
        /// Largest stable step (s).
        max_stable_dt: f64,
        /// Modulus of the fastest eigenvalue (rad/s).
        lambda_max: f64,
        /// The same as a frequency (Hz).
        f_max_hz: f64,
        /// The RK4 bound on |lambda|*dt used.
        bound: f64,
    },
    /// The state became NaN or infinite during a run.
    #[error(
        "the run diverged at t = {t:.6} s (step {step}): state `{state}` = {value}; reduce `run.dt`, \
         check the wheel law and the road amplitude"
    )]
    Diverged {
        /// Time of the first non-finite state (s).
        t: f64,
        /// Step counter at that time.
        step: u64,
        /// Name of the offending state component.
        state: String,
        /// Its value (NaN or ±inf).
        value: f64,
    },
    /// Newton's method found no static equilibrium.
    #[error("no static equilibrium: {0}")]
    StaticEquilibrium(String),
    /// The road profile does not cover the distance the run needs.
    #[error(
        "the road profile covers x = {have_from:.3}..{have_to:.3} m but the run needs \
         {need_from:.3}..{need_to:.3} m; lengthen the profile or shorten `run.duration`"
    )]
    RoadTooShort {
        /// Profile start (m).
        have_from: f64,
        /// Profile end (m).
        have_to: f64,
        /// First position needed (m).
        need_from: f64,
        /// Last position needed (m).
        need_to: f64,
    },
    /// An argument of an analysis function is unusable (signal too short, …).
    #[error("{0}")]
    InvalidInput(String),
}

/// `Result` with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// Shorthand for [`Error::InvalidParameter`].
    pub fn param(key: &str, value: impl ToString, reason: &str, hint: &str) -> Self {
        Error::InvalidParameter {
            key: key.to_string(),
            value: value.to_string(),
            reason: reason.to_string(),
            hint: hint.to_string(),
        }
    }
}

/// Checks that `value` is finite and strictly positive.
pub fn require_positive(key: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::param(
            key,
            value,
            "must be finite and > 0",
            "give a positive value in SI units",
        ))
    }
}

/// Checks that `value` is finite and not negative.
pub fn require_non_negative(key: &str, value: f64) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(Error::param(
            key,
            value,
            "must be finite and >= 0",
            "give a non-negative value in SI units",
        ))
    }
}
