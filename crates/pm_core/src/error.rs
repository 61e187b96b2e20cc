//! Errors as values. Nothing in a controller step allocates, so an error carries static strings, the
//! offending number and, for a key outside its range, that range; the Python binding turns it into
//! `pm_axis.InvalidInput` / `pm_axis.SolverError`.

use crate::range::Range;
use std::fmt;

/// Every error pm_core returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Error {
    /// A bad argument, configuration value or measurement. `field` names it (scenario key path where
    /// there is one, e.g. `plant.mass`), `reason` says what is wrong, `value` is the offending number.
    InvalidInput {
        /// The field or argument name.
        field: &'static str,
        /// What is wrong with it.
        reason: &'static str,
        /// The offending value (NaN where no single number applies).
        value: f64,
        /// The allowed range, for a value outside it (the message names it).
        range: Option<&'static Range>,
    },
    /// A numerical failure that valid input should not produce.
    Solver {
        /// What failed.
        reason: &'static str,
    },
    /// The run was cancelled ([`crate::cancel::Cancel`]).
    Cancelled,
}

/// `Result` with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// Shorthand for [`Error::InvalidInput`].
    pub const fn invalid(field: &'static str, reason: &'static str, value: f64) -> Self {
        Error::InvalidInput {
            field,
            reason,
            value,
            range: None,
        }
    }

    /// An [`Error::InvalidInput`] for `value` outside `range` of key `field`.
    pub const fn out_of_range(field: &'static str, range: &'static Range, value: f64) -> Self {
        Error::InvalidInput {
            field,
            reason: "is outside its range",
            value,
            range: Some(range),
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::InvalidInput {
                field,
                reason,
                value,
                range,
            } => {
                if let Some(r) = range {
                    return write!(f, "{field}: must be within {} (got {value})", r.text());
                }
                if value.is_nan() {
                    write!(f, "{field}: {reason}")
                } else {
                    write!(f, "{field}: {reason} (got {value})")
                }
            }
            Error::Solver { reason } => write!(f, "solver error: {reason}"),
            Error::Cancelled => write!(f, "cancelled"),
        }
    }
}

impl std::error::Error for Error {}

/// `Ok(x)` if `x` is finite, else an [`Error::InvalidInput`] naming `field`.
#[inline]
pub fn finite(field: &'static str, x: f64) -> Result<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(Error::invalid(field, "must be finite", x))
    }
}

/// True if every value is finite: a branch-free test on the exponent bits (it vectorises), for the
/// per-sample checks of whole input vectors.
#[inline]
pub fn all_finite(values: &[f64]) -> bool {
    const EXP: u64 = 0x7ff0_0000_0000_0000;
    values
        .iter()
        .fold(0u64, |bad, x| bad | u64::from(x.to_bits() & EXP == EXP))
        == 0
}

/// `Ok(x)` if `x` is finite and strictly positive.
#[inline]
pub fn positive(field: &'static str, x: f64) -> Result<f64> {
    finite(field, x)?;
    if x > 0.0 {
        Ok(x)
    } else {
        Err(Error::invalid(field, "must be > 0", x))
    }
}

/// `Ok(x)` if `x` is finite and not negative.
#[inline]
pub fn non_negative(field: &'static str, x: f64) -> Result<f64> {
    finite(field, x)?;
    if x >= 0.0 {
        Ok(x)
    } else {
        Err(Error::invalid(field, "must be >= 0", x))
    }
}
