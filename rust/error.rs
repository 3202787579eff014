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
        // A float's Display writes every digit of its integer part or leading zeros (1e300 as
        // 301 digits, 5e-324 as 325): such a number is shown in exponent form.
        let got = got.to_string();
        let got = match got.parse::<f64>() {
            Ok(x) if got.len() > 21 => format!("{x:e}"),
            _ => got,
        };
        Error::InvalidArgument { name, allowed: allowed.into(), got }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_number_with_many_digits_is_shown_in_exponent_form() {
        let got = |x: f64| match Error::invalid("x", "in [0, 1]", x) {
            Error::InvalidArgument { got, .. } => got,
            _ => unreachable!(),
        };
        assert_eq!(got(1e300), "1e300");
        assert_eq!(got(5e-324), "5e-324");
        assert_eq!(got(-1.2345e-30), "-1.2345e-30");
        assert_eq!(got(0.25), "0.25");
        assert_eq!(got(1000.2154666786142), "1000.2154666786142");
        match Error::invalid("series", "finite", "a damaged table") {
            Error::InvalidArgument { got, .. } => assert_eq!(got, "a damaged table"),
            _ => unreachable!(),
        }
    }
}
