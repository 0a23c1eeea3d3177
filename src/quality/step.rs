//! The mesh quality of a FEMWARP step: the warp reports the step and the two meshes (straight
//! out of FEMWARP and after the per-step hook); this measures them for the step table.

use super::QualityStats;
use crate::geometry::{Dim, Dimension, Mesh};
use crate::warp::StepInfo;

/// One row of the step table: the step and the mesh quality straight out of FEMWARP
/// (`before`) and after the hook (`after`).
#[derive(Debug, Clone, PartialEq)]
pub struct StepRecord {
    /// The step.
    pub info: StepInfo,
    /// Quality of the mesh straight out of FEMWARP.
    pub before: QualityStats,
    /// Quality after the per-step hook.
    pub after: QualityStats,
}

impl StepRecord {
    /// The record of step `info` from what the step control's observer sees: the mesh straight
    /// out of FEMWARP (`raw`) and the mesh after the hook (`improved`).
    pub fn of<const D: usize>(info: &StepInfo, raw: &Mesh<D>, improved: &Mesh<D>) -> Self
    where
        Dim<D>: Dimension<D>,
    {
        StepRecord {
            info: *info,
            before: QualityStats::of(raw),
            after: QualityStats::of(improved),
        }
    }
}
