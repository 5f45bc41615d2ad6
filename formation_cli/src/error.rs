//! Typed errors of the `formation` command line, and a failure with its exit status.

use formation_core::FormationError;

/// Why a `--window A:B` value is refused (each names the text given).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WindowError {
    /// No `:` between the two bounds.
    #[error("`{text}`: expected A:B, e.g. 40:45")]
    NotARange { text: String },
    /// A bound that is not a number.
    #[error("`{text}` is not a number")]
    NotANumber { text: String },
    /// A bound that is not finite, or A > B.
    #[error("`{text}`: need finite A <= B")]
    Order { text: String },
}

/// A failure with its exit status.
pub(crate) struct Fail {
    pub(crate) code: u8,
    pub(crate) message: String,
}

impl From<FormationError> for Fail {
    fn from(e: FormationError) -> Self {
        let code = match e {
            FormationError::NotAdmissible { .. } => 1,
            _ => 2,
        };
        Fail { code, message: e.to_string() }
    }
}

impl From<anyhow::Error> for Fail {
    fn from(e: anyhow::Error) -> Self {
        Fail { code: 2, message: format!("{e:#}") }
    }
}

pub(crate) fn fail(message: impl Into<String>) -> Fail {
    Fail { code: 2, message: message.into() }
}
