//! The one error type of the numerical core. Bad input is an `Error`; an integration or a
//! limit cycle that fails to converge is *not* an error but a result whose status says so.
//! The bindings convert `Error` to a Python exception once (`From<Error> for PyErr`).

use thiserror::Error;

#[derive(Debug, Clone, PartialEq, Error)]
pub enum Error {
    /// An argument outside its allowed range; `name` is the Python keyword.
    #[error("{name} must be {allowed}, got {got}")]
    InvalidArgument { name: &'static str, allowed: String, got: String },
    /// The caller asked to stop (Ctrl-C); the work done so far was handed back already.
    #[error("interrupted")]
    Interrupted,
}

impl Error {
    pub fn invalid(name: &'static str, allowed: impl Into<String>, got: impl std::fmt::Display) -> Self {
        Error::InvalidArgument { name, allowed: allowed.into(), got: got.to_string() }
    }
}

/// Checks `lo < x < hi` (finite), naming the argument on failure.
pub fn check_open(name: &'static str, x: f64, lo: f64, hi: f64, allowed: &str) -> Result<f64, Error> {
    if x.is_finite() && x > lo && x < hi {
        Ok(x)
    } else {
        Err(Error::invalid(name, allowed, x))
    }
}
