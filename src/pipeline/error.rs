//! The typed causes of this stage's errors: each variant carries the numbers of the failure,
//! its message is derived from them, and [`TrackError::exit_code`] says whose fault it is.

/// Why a scenario or a tracking run cannot proceed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrackError {}

impl TrackError {
    /// 2 when the input is at fault, 1 for a limit or a failure at run time.
    pub fn exit_code(&self) -> i32 {
        match *self {}
    }
}
