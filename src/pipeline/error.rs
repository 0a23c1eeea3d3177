//! The typed causes of the pipeline's errors: a scenario's values, the scans of a run, and the
//! context (which time, which scan) of a stage's error.

use crate::Error;

/// Why a scenario or a tracking run cannot proceed.
#[derive(Debug, thiserror::Error)]
pub enum TrackError {
    /// A scenario lists fewer than two scans.
    #[error("a scenario needs at least two scans, found {found}")]
    TooFewScans {
        /// Scans found.
        found: usize,
    },
    /// A scenario whose output names no folder (it would write into the scenario's own).
    #[error("output must name a folder (it is empty)")]
    EmptyOutput,
    /// A scenario file that is not text.
    #[error("not a scenario: expected a TOML text file (.toml), found bytes that are not UTF-8")]
    NotText,
    /// Scan times that do not increase.
    #[error("scan times must increase: {before} is followed by {after}")]
    TimesNotIncreasing {
        /// The earlier scan's time.
        before: f64,
        /// The time that follows it.
        after: f64,
    },
    /// A per-scan count that must be at least 1.
    #[error("{scan}: {field} must be at least 1")]
    ZeroCount {
        /// The scan's name.
        scan: String,
        /// What is 0 ("filter size", "keep").
        field: &'static str,
    },
    /// A setting out of its range.
    #[error("{field} must be {rule}{}", found_text(*.found))]
    OutOfRange {
        /// The setting, as `section.field`.
        field: &'static str,
        /// The range, in words.
        rule: &'static str,
        /// The value found, where the message shows it.
        found: Option<f64>,
    },
    /// A scenario value out of its range: the field, the line it is on, the rule and the value.
    #[error("{}{field} = {found}: must be {rule}", .line.map_or(String::new(), |l| format!("line {l}: ")))]
    ScenarioValue {
        /// The field, as `section.key` or `scans[i].key`.
        field: String,
        /// Its line in the file (from 1), when known.
        line: Option<usize>,
        /// The range, in words.
        rule: String,
        /// The value found.
        found: String,
    },
    /// Scans of one run with different sizes.
    #[error("size {found:?} differs from the first scan's {first:?}")]
    SizeDiffers {
        /// This scan's voxel counts.
        found: [usize; 3],
        /// The first scan's.
        first: [usize; 3],
    },
    /// A truth mask of another size than its scan.
    #[error("size {found:?} differs from the scan's {scan:?}")]
    TruthSizeDiffers {
        /// The mask's voxel counts.
        found: [usize; 3],
        /// The scan's.
        scan: [usize; 3],
    },
    /// A scan of the wrong dimension for the run.
    #[error("a {found}D scan in a {expected}D run")]
    WrongDimension {
        /// The scan's dimension.
        found: usize,
        /// The run's.
        expected: usize,
    },
    /// A scenario's truth mask that is not there.
    #[error("the truth mask does not exist")]
    TruthMissing,
    /// A truth mask with no boundary.
    #[error("the truth mask is empty or full")]
    TruthEmpty,
    /// An output folder that exists, without `--force`.
    #[error("{}: the output folder exists; pass --force to replace it", .path.display())]
    OutputExists {
        /// The folder.
        path: std::path::PathBuf,
    },
    /// A box margin too large for the image.
    #[error("boundary.box_margin {margin} leaves no box inside a {}x{}x{} image", .dims[0], .dims[1], .dims[2])]
    BoxMarginTooLarge {
        /// The margin, voxels.
        margin: usize,
        /// The image's voxel counts.
        dims: [usize; 3],
    },
    /// A scan whose ventricle segmentation is empty.
    #[error("the ventricle segmentation is empty")]
    EmptySegmentation,
    /// A scan whose outer mask has no boundary.
    #[error("the outer (brain) mask is empty or full")]
    EmptyOuter,
    /// A CSF region that reaches the outside of the brain mask at the first time.
    #[error(
        "time 0: the ventricles reach the outside of the brain mask ({faces} voxel faces, one \
         near ({:.3}, {:.3}, {:.3})): a CSF region must be enclosed by tissue; in a crop, bound \
         the domain by a box ([boundary] outer = \"box\"), or mesh the ventricles as holes \
         ([mesh] regions = \"holes\")",
        .near[0], .near[1], .near[2]
    )]
    CsfReachesOutside {
        /// Voxel faces between the region and the outside.
        faces: usize,
        /// A point near one of them.
        near: [f64; 3],
    },
    /// A ventricle component that touches the outer boundary (the box, the brain mask or the
    /// image border): the mesh would join the two surfaces and lose the ventricle's volume.
    #[error(
        "ventricle component {component} of {components} ({voxels} voxels) touches {outer} at \
         voxel ({}, {}, {}): the ventricles reach the outside of the meshed domain, so the mesh \
         would join their surface to the outer one and lose their volume; {remedy}",
        .voxel[0], .voxel[1], .voxel[2]
    )]
    VentricleTouchesOuter {
        /// The component (1-based, face-connected, numbered in storage order).
        component: usize,
        /// Components of the ventricle segmentation.
        components: usize,
        /// The component's voxel count.
        voxels: usize,
        /// The first voxel of it (storage order) that touches the outside.
        voxel: [usize; 3],
        /// What it touches, in words.
        outer: String,
        /// What to change.
        remedy: String,
    },
    /// An initial mesh that merges or splits the segmentation's thin parts.
    #[error(
        "time {time}: the {} mesh's boundary has {mesh} components but the segmentation's has \
         {segmentation}: the mesh does not resolve the thin parts of the segmentation; use a \
         smaller [mesh] size", if *.time == 0 { "initial" } else { "new" }
    )]
    UnresolvedComponents {
        /// The time meshed (0 for the initial mesh, later for a remesh).
        time: usize,
        /// Boundary components of the mesh.
        mesh: usize,
        /// Boundary components of the segmentation.
        segmentation: usize,
    },
    /// A prescribed vertex of the initial mesh that the tracked boundary does not hold.
    #[error("initial mesh: prescribed vertex {vertex} is not on the tracked boundary")]
    PrescribedOffBoundary {
        /// The mesh vertex.
        vertex: u32,
    },
    /// The input of a time is at fault (its segmentation, a seed, a component on the border).
    #[error("time {time}: {source}")]
    AtTime {
        /// The time's index.
        time: usize,
        /// The cause.
        source: Box<Error>,
    },
    /// A later time failed at run time.
    #[error("time {time} ({scan}): {source}")]
    FailedAtTime {
        /// The time's index.
        time: usize,
        /// The scan's name.
        scan: String,
        /// The cause.
        source: Box<Error>,
    },
}

fn found_text(found: Option<f64>) -> String {
    found.map(|v| format!(", found {v}")).unwrap_or_default()
}

impl TrackError {
    /// 2 when the input is at fault, 1 for a limit or a failure at run time.
    pub fn exit_code(&self) -> i32 {
        match self {
            TrackError::PrescribedOffBoundary { .. } | TrackError::FailedAtTime { .. } => 1,
            TrackError::AtTime { source, .. } => source.exit_code(),
            _ => 2,
        }
    }
}
