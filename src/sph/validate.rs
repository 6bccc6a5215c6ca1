//! The checks every parameter type shares: one error that names the field, the value and
//! what was expected, and the range tests behind it.

use std::fmt;

/// An invalid parameter: which field, the value given, and what was expected.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamError {
    /// The field's name, as in [`FluidParams`](super::params::FluidParams).
    pub field: &'static str,
    /// The value that was refused, as text.
    pub value: String,
    /// What would have been accepted.
    pub expected: String,
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "invalid fluid parameter `{}` = {}: expected {}",
            self.field, self.value, self.expected
        )
    }
}

impl std::error::Error for ParamError {}

/// `Ok` if `v` is finite and above zero, else the error for `field` in `unit`.
pub(crate) fn positive(field: &'static str, v: f32, unit: &str) -> Result<(), ParamError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ParamError {
            field,
            value: v.to_string(),
            expected: format!("a finite number > 0 (in {unit})"),
        })
    }
}

/// `Ok` if `v` is finite and at least zero, else the error for `field` in `unit`.
pub(crate) fn non_negative(field: &'static str, v: f32, unit: &str) -> Result<(), ParamError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(ParamError {
            field,
            value: v.to_string(),
            expected: format!("a finite number >= 0 (in {unit})"),
        })
    }
}
