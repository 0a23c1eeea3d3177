//! The typed causes of this stage's errors: each variant carries the numbers of the failure,
//! its message is derived from them, and [`BoundaryError::exit_code`] says whose fault it is.

/// Why boundary vertices cannot be resampled or carried.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BoundaryError {}

impl BoundaryError {
    /// 2 when the input is at fault, 1 for a limit or a failure at run time.
    pub fn exit_code(&self) -> i32 {
        match *self {}
    }
}
