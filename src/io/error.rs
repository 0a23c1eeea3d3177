//! The typed causes of this stage's errors: each variant carries the numbers of the failure,
//! its message is derived from them, and [`FormatError::exit_code`] says whose fault it is.

/// What a reader or writer refuses.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FormatError {}

impl FormatError {
    /// 2 when the input is at fault, 1 for a limit or a failure at run time.
    pub fn exit_code(&self) -> i32 {
        match *self {}
    }
}
