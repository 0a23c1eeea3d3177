//! The typed causes of this stage's errors: each variant carries the numbers of the failure,
//! its message is derived from them, and [`MeshingError::exit_code`] says whose fault it is.

/// Why the initial mesh cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshingError {}

impl MeshingError {
    /// 2 when the input is at fault, 1 for a limit or a failure at run time.
    pub fn exit_code(&self) -> i32 {
        match *self {}
    }
}
