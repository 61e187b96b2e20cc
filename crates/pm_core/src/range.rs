//! An interval of allowed numbers (the range of a scenario key), and its notation in error messages and
//! the reference, e.g. `(0, 1e+04]`.

use crate::value::g_format;

/// An interval of allowed numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// Lower bound.
    pub lo: f64,
    /// True if `lo` itself is allowed.
    pub lo_inclusive: bool,
    /// Upper bound.
    pub hi: f64,
    /// True if `hi` itself is allowed.
    pub hi_inclusive: bool,
}

impl Range {
    /// True if `x` is finite and inside.
    pub fn contains(&self, x: f64) -> bool {
        x.is_finite()
            && (if self.lo_inclusive {
                x >= self.lo
            } else {
                x > self.lo
            })
            && (if self.hi_inclusive {
                x <= self.hi
            } else {
                x < self.hi
            })
    }

    /// The interval in the notation of the reference and of every error message, its bounds in
    /// Python's `g` format, e.g. `(0, 1e+04]`, `[0, 1]`.
    pub fn text(&self) -> String {
        format!(
            "{}{}, {}{}",
            if self.lo_inclusive { "[" } else { "(" },
            g_format(self.lo, 6),
            g_format(self.hi, 6),
            if self.hi_inclusive { "]" } else { ")" }
        )
    }
}

/// `(lo, hi)`.
pub const fn open(lo: f64, hi: f64) -> Range {
    Range {
        lo,
        lo_inclusive: false,
        hi,
        hi_inclusive: false,
    }
}

/// `(lo, hi]`.
pub const fn open_closed(lo: f64, hi: f64) -> Range {
    Range {
        lo,
        lo_inclusive: false,
        hi,
        hi_inclusive: true,
    }
}

/// `[lo, hi]`.
pub const fn closed(lo: f64, hi: f64) -> Range {
    Range {
        lo,
        lo_inclusive: true,
        hi,
        hi_inclusive: true,
    }
}
