//! The one error type of the core. Every message names the parameter, its value and what is allowed.

/// Errors raised by `rb-core`; the Python bindings map each variant to a `resetband` exception.
#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// A user-supplied value is outside its allowed range (maps to `InvalidParameterError`).
    InvalidParameter {
        /// Parameter name as the user typed it (`q`, `delta`, `A`, ...).
        name: String,
        /// The offending value, formatted.
        value: String,
        /// What is allowed instead.
        allowed: String,
    },
    /// The closed loop left the divergence bound or produced a non-finite signal (maps to `DivergenceError`).
    Divergence {
        /// Time of the first sample that left the bound, in seconds.
        time: f64,
        /// Which signal left the bound (`y` or `u`).
        signal: &'static str,
        /// Its value at that sample.
        value: f64,
        /// The bound in force.
        bound: f64,
    },
    /// A matrix needed by a formula is singular (for example `I - A Ts/2` in Tustin).
    Singular {
        /// The matrix that could not be inverted.
        what: String,
        /// How to avoid it.
        hint: String,
    },
    /// The computation was cancelled from outside (Ctrl-C in Python).
    Interrupted,
    /// An allocation failed (maps to `MemoryError`): what was being allocated and its size.
    OutOfMemory {
        /// What the memory was for (`trajectory of 30000000 samples`, `reference samples`, ...).
        what: String,
        /// Bytes requested.
        bytes: usize,
    },
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Error::InvalidParameter { name, value, allowed } => write!(f, "invalid {name} = {value}: {allowed}"),
            Error::Divergence { time, signal, value, bound } => write!(
                f,
                "the loop diverged at t = {time} s (|{signal}| = {value:e} exceeds {bound:e}); the closed loop is \
                 unstable for these parameters"
            ),
            Error::Singular { what, hint } => write!(f, "{what} is singular: {hint}"),
            Error::Interrupted => f.write_str("interrupted"),
            Error::OutOfMemory { what, bytes } => write!(f, "out of memory allocating {what} ({bytes} bytes)"),
        }
    }
}

impl std::error::Error for Error {}

impl Error {
    /// Shorthand for [`Error::InvalidParameter`].
    pub fn invalid(name: impl Into<String>, value: impl std::fmt::Display, allowed: impl Into<String>) -> Self {
        Error::InvalidParameter { name: name.into(), value: value.to_string(), allowed: allowed.into() }
    }
}

/// A vector with room for `n` elements, or [`Error::OutOfMemory`] naming `what` if the allocation fails (a failed
/// `Vec::with_capacity` aborts the process).
pub fn try_vec<T>(n: usize, what: impl std::fmt::Display) -> Result<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| Error::OutOfMemory {
        what: what.to_string(),
        bytes: n.saturating_mul(std::mem::size_of::<T>()),
    })?;
    Ok(v)
}

/// Result alias of the core.
pub type Result<T> = std::result::Result<T, Error>;

/// Checks that a scalar is finite.
pub fn finite(name: &str, value: f64) -> Result<f64> {
    if value.is_finite() { Ok(value) } else { Err(Error::invalid(name, value, "must be a finite number")) }
}

/// Checks that a scalar is finite and strictly positive.
pub fn positive(name: &str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(Error::invalid(name, value, "must be a finite number > 0"))
    }
}

#[cfg(test)]
mod tests {
    use super::Error;

    #[test]
    fn every_message_names_what_went_wrong() {
        let cases = [
            (Error::invalid("q", -1.0, "must be >= 0"), "invalid q = -1: must be >= 0"),
            (
                Error::Divergence { time: 0.5, signal: "y", value: 1.5e7, bound: 1e6 },
                "the loop diverged at t = 0.5 s (|y| = 1.5e7 exceeds 1e6); the closed loop is unstable for these \
                 parameters",
            ),
            (
                Error::Singular { what: "I - A Ts/2".into(), hint: "lower fs".into() },
                "I - A Ts/2 is singular: lower fs",
            ),
            (Error::Interrupted, "interrupted"),
            (
                Error::OutOfMemory { what: "reference samples".into(), bytes: 80 },
                "out of memory allocating reference samples (80 bytes)",
            ),
        ];
        for (error, text) in cases {
            assert_eq!(error.to_string(), text);
        }
    }
}
