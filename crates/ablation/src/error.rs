//! The one error type of sweeps: a message that already names the file, line and column (where
//! there is one), what is wrong and the fix.

/// A sweep failure, ready to print.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct SweepError {
    message: String,
}

impl SweepError {
    /// An error with this message.
    pub fn new(message: impl Into<String>) -> SweepError {
        SweepError {
            message: message.into(),
        }
    }

    /// An I/O failure on `path`.
    pub fn io(path: &std::path::Path, what: &str, error: std::io::Error) -> SweepError {
        SweepError::new(format!("{}: {what}: {error}", path.display()))
    }
}
