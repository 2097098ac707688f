//! Why a command failed: a one-line message and the exit status it earns.

use std::fmt;

/// Exit status 2: the user's arguments or input are at fault.
pub const EXIT_USAGE: u8 = 2;
/// Exit status 1: the program failed (an I/O error while writing, memory, a bug).
pub const EXIT_INTERNAL: u8 = 1;

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Failure {
    pub code: u8,
    message: String,
}

impl Failure {
    /// Bad usage or input (exit 2).
    pub fn usage(message: impl Into<String>) -> Self {
        Failure::new(EXIT_USAGE, message.into())
    }

    /// An internal failure (exit 1).
    pub fn internal(message: impl Into<String>) -> Self {
        Failure::new(EXIT_INTERNAL, message.into())
    }

    fn new(code: u8, message: String) -> Self {
        // One line whatever it quotes.
        let message = message.replace(['\n', '\r'], " ");
        Failure { code, message }
    }

    pub fn message(&self) -> &str {
        &self.message
    }

    /// An fvr-core error: the caller's parameters (exit 2) or a bug in how this program called
    /// the core (exit 1).
    pub fn core(context: &str, e: fvr_core::Error) -> Self {
        use fvr_core::Error as E;
        let text = match context {
            "" => e.to_string(),
            c => format!("{c}: {e}"),
        };
        match e {
            E::BufferSize { .. } | E::SpectrumMismatch => {
                Failure::internal(format!("internal error: {text}"))
            }
            _ => Failure::usage(text),
        }
    }
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl From<crate::io::LoadError> for Failure {
    fn from(e: crate::io::LoadError) -> Self {
        Failure::usage(e.to_string())
    }
}

/// A zeroed buffer, or a one-line error when memory cannot be had (instead of an abort).
pub fn buffer<T: Clone>(len: usize, zero: T, what: &str) -> Result<Vec<T>, Failure> {
    let mut v = Vec::new();
    v.try_reserve_exact(len).map_err(|_| {
        Failure::internal(format!(
            "cannot allocate {} for the {what}",
            crate::report::bytes(len.saturating_mul(std::mem::size_of::<T>()))
        ))
    })?;
    v.resize(len, zero);
    Ok(v)
}
