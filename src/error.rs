//! One typed error for the library. Messages name the file (or the object) and the problem, so
//! the command line can print them as they are; [`Error::exit_code`] maps them to the exit codes
//! fixed for every subcommand: 2 for bad input, 1 for a limit or a failure at run time.

use std::path::{Path, PathBuf};

/// Everything that can go wrong in ventrack.
///
/// Each stage has its own cause enum (`ImageError`, `WarpError`, ...) carrying the numbers of
/// the failure; the message is derived from it, and [`Error::exit_code`] follows the cause.
/// Context (the file, the scan time) wraps a cause without turning it into a string.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be parsed, or its content breaks its format (the parser's message).
    #[error("{}: {message}", path.display())]
    BadFile {
        /// The offending file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// A typed cause found in a file (a scan whose segmentation is empty, a mesh that is not
    /// valid): the file names where, the cause says what.
    #[error("{}: {source}", path.display())]
    InFile {
        /// The file concerned.
        path: PathBuf,
        /// The cause.
        source: Box<Error>,
    },
    /// An input that is not a file (an argument, a mesh built in memory) is not acceptable.
    #[error("{0}")]
    BadInput(String),
    /// A mesh fails validation.
    #[error("{0}")]
    Mesh(#[from] MeshError),
    /// The operating system refused a read or a write.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder concerned.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A limit was hit or an algorithm failed at run time (input was fine).
    #[error("{0}")]
    Failed(String),
    /// Reading, filtering, segmenting or registering an image.
    #[error(transparent)]
    Image(#[from] crate::image::ImageError),
    /// Level sets: Chan-Vese, the normal evolution, contours, distances.
    #[error(transparent)]
    LevelSet(#[from] crate::levelset::LevelSetError),
    /// Boundary vertices: resampling and the correspondence across times.
    #[error(transparent)]
    Boundary(#[from] crate::boundary::BoundaryError),
    /// The initial mesh: triangulation, isosurface stuffing, surfaces.
    #[error(transparent)]
    Meshing(#[from] crate::meshing::MeshingError),
    /// FEMWARP: assembly, the interior solve, the step control.
    #[error(transparent)]
    Warp(#[from] crate::warp::WarpError),
    /// Mesh quality improvement.
    #[error(transparent)]
    Quality(#[from] crate::quality::QualityError),
    /// File formats: what a reader or writer refuses.
    #[error(transparent)]
    Format(#[from] crate::io::FormatError),
    /// The pipeline: scenarios and the run.
    #[error(transparent)]
    Track(#[from] crate::pipeline::TrackError),
    /// Cohorts: BIDS datasets and their subjects.
    #[error(transparent)]
    Bids(#[from] crate::bids::BidsError),
    /// A size from the input beyond the memory budget (`--max-memory`).
    #[error(transparent)]
    Budget(#[from] crate::budget::BudgetError),
}

impl Error {
    /// The process exit code for this error: 2 for bad input, 1 for a failure at run time.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::BadFile { .. } | Error::BadInput(_) | Error::Mesh(_) => 2,
            Error::InFile { source, .. } => source.exit_code(),
            Error::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => 2,
            Error::Io { .. } | Error::Failed(_) => 1,
            Error::Image(e) => e.exit_code(),
            Error::LevelSet(e) => e.exit_code(),
            Error::Boundary(e) => e.exit_code(),
            Error::Meshing(e) => e.exit_code(),
            Error::Warp(e) => e.exit_code(),
            Error::Quality(e) => e.exit_code(),
            Error::Format(e) => e.exit_code(),
            Error::Track(e) => e.exit_code(),
            Error::Bids(e) => e.exit_code(),
            Error::Budget(e) => e.exit_code(),
        }
    }

    /// True when the input is at fault (exit code 2), false for a failure at run time.
    pub fn is_bad_input(&self) -> bool {
        self.exit_code() == 2
    }

    /// A [`Error::BadFile`] for `path`.
    pub fn bad_file(path: impl AsRef<Path>, message: impl Into<String>) -> Self {
        Error::BadFile {
            path: path.as_ref().to_path_buf(),
            message: message.into(),
        }
    }

    /// An [`Error::Io`] for `path`.
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.as_ref().to_path_buf(),
            source,
        }
    }

    /// Prefix an input error (exit code 2) with the file it came from; a typed cause keeps its
    /// type inside [`Error::InFile`]. Failures at run time and errors that already name a file
    /// pass through.
    pub fn in_file(self, path: impl AsRef<Path>) -> Self {
        match self {
            Error::Mesh(e) => Error::bad_file(path, e.to_string()),
            Error::BadInput(m) => Error::bad_file(path, m),
            e @ (Error::BadFile { .. } | Error::InFile { .. } | Error::Io { .. }) => e,
            e if e.is_bad_input() => Error::InFile {
                path: path.as_ref().to_path_buf(),
                source: Box::new(e),
            },
            other => other,
        }
    }
}

/// Why a mesh is not valid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// The mesh has no points or no cells.
    #[error("empty mesh: {points} points, {cells} cells")]
    Empty {
        /// Number of points.
        points: usize,
        /// Number of cells.
        cells: usize,
    },
    /// The connectivity array is not a whole number of cells.
    #[error("connectivity length {len} is not a multiple of {stride} (vertices per cell)")]
    Stride {
        /// Length of the flat connectivity.
        len: usize,
        /// Vertices per cell.
        stride: usize,
    },
    /// A point coordinate is NaN or infinite.
    #[error("point {point} has a non-finite coordinate")]
    NonFinite {
        /// Point index.
        point: usize,
    },
    /// A cell refers to a point that does not exist.
    #[error("cell {cell} refers to point {index}, but there are only {points} points")]
    IndexOutOfRange {
        /// Cell index.
        cell: usize,
        /// The bad point index.
        index: u64,
        /// Number of points.
        points: usize,
    },
    /// A cell lists the same vertex twice.
    #[error("cell {cell} repeats vertex {vertex}")]
    RepeatedVertex {
        /// Cell index.
        cell: usize,
        /// The repeated point index.
        vertex: u32,
    },
    /// A cell has zero volume (its vertices are collinear or coplanar).
    #[error("cell {cell} has zero volume (degenerate)")]
    Degenerate {
        /// Cell index.
        cell: usize,
    },
    /// Some cells are positively and some negatively oriented.
    #[error("mixed orientation: {positive} cells positive, {negative} negative (first negative: cell {first_negative}); pass --fix-orientation to flip the negative ones")]
    MixedOrientation {
        /// Positively oriented cells.
        positive: usize,
        /// Negatively oriented cells.
        negative: usize,
        /// The first negative cell.
        first_negative: usize,
    },
    /// A per-point or per-cell array has the wrong length.
    #[error("array '{name}' has {len} values, expected {expected}")]
    ArrayLength {
        /// The array's name.
        name: String,
        /// Its length.
        len: usize,
        /// The expected length.
        expected: usize,
    },
}

/// The library's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
