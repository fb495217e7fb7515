//! Rust errors as Python exceptions, with the CLI's messages.
//!
//! The CLI prints an error with its causes joined by `": "` (anyhow's
//! `{:#}`); the same text becomes the exception's message here, so a user
//! reads the same words in Python and on the command line. Bad values and
//! refused inputs are `ValueError`, files that cannot be read or written
//! `OSError`, arguments of the wrong kind `TypeError`.

use pyo3::exceptions::{PyOSError, PyTypeError, PyValueError};
use pyo3::PyErr;

/// `error` and its causes as one line, outermost first; a cause whose
/// words its parent already ends with (`#[error("…: {0}")]` over a
/// `#[from]` source) is not repeated.
pub fn chain(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut source = error.source();
    while let Some(cause) = source {
        let words = cause.to_string();
        if !text.ends_with(&words) {
            text.push_str(": ");
            text.push_str(&words);
        }
        source = cause.source();
    }
    text
}

/// A `ValueError` carrying `error` and its causes.
pub fn value_error(error: &dyn std::error::Error) -> PyErr {
    PyValueError::new_err(chain(error))
}

/// A `ValueError` with `message`.
pub fn invalid(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// A `TypeError` with `message`.
pub fn wrong_type(message: impl Into<String>) -> PyErr {
    PyTypeError::new_err(message.into())
}

/// An `OSError` for `path`, with the CLI's wording (`what` is e.g. "read").
pub fn os_error(what: &str, path: &str, error: &std::io::Error) -> PyErr {
    PyOSError::new_err(format!("cannot {what} {path}: {error}"))
}

/// Maps any error of the libraries to a `ValueError` (`?` on their results).
pub trait OrValueError<T> {
    /// The value, or the error as a `ValueError`.
    fn or_value_error(self) -> Result<T, PyErr>;
}

impl<T, E: std::error::Error> OrValueError<T> for Result<T, E> {
    fn or_value_error(self) -> Result<T, PyErr> {
        self.map_err(|e| value_error(&e))
    }
}
