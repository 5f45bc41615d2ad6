//! Typed errors of the `formation` command line.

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
