//! The one error type of the core: every failure names what, the value and why.
use std::fmt;

/// Result alias of the core.
pub type Result<T> = std::result::Result<T, Error>;

/// Errors raised by the core.
#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// A parameter or input value is not acceptable.
    Invalid {
        /// The key (scenario path or argument name), e.g. `materials[0].density`.
        key: String,
        /// The offending value, printed.
        value: String,
        /// Why it is refused.
        reason: String,
    },
    /// The state became non-finite during a run.
    NonFinite {
        /// Step at which it was detected.
        step: u64,
        /// Stable id of the first particle found non-finite.
        id: u64,
        /// Which quantity.
        what: String,
    },
    /// A checkpoint could not be written or read.
    Checkpoint(String),
}

impl Error {
    /// Build an [`Error::Invalid`].
    pub fn invalid(
        key: impl Into<String>,
        value: impl fmt::Display,
        reason: impl Into<String>,
    ) -> Self {
        Error::Invalid {
            key: key.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Invalid { key, value, reason } => write!(f, "{key} = {value}: {reason}"),
            Error::NonFinite { step, id, what } => {
                write!(f, "non-finite {what} of particle id {id} at step {step}")
            }
            Error::Checkpoint(m) => write!(f, "checkpoint: {m}"),
        }
    }
}

impl std::error::Error for Error {}

/// Check that `v` is finite, else an [`Error::Invalid`] naming `key`.
pub fn check_finite(key: &str, v: f64) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(Error::invalid(key, v, "must be a finite number"))
    }
}

/// Check that `v` is finite and > 0.
pub fn check_positive(key: &str, v: f64) -> Result<f64> {
    check_finite(key, v)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(Error::invalid(key, v, "must be positive"))
    }
}

/// Check that `v` is finite and >= 0.
pub fn check_nonneg(key: &str, v: f64) -> Result<f64> {
    check_finite(key, v)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(Error::invalid(key, v, "must not be negative"))
    }
}
