//! Placeholder until the PSWF evaluator lands.

/// The PSWF is not available yet.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PswfError;

/// psi_0 (not yet implemented).
pub struct Pswf0;

impl Pswf0 {
    /// Not yet implemented.
    pub fn new(_c: f64) -> Result<Pswf0, PswfError> {
        Err(PswfError)
    }
    /// Not yet implemented.
    pub fn eval(&self, _x: f64) -> f64 {
        0.0
    }
}
