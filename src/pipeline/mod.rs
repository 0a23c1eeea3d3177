//! The pipeline as a library stage: [`track`] runs Algorithm 1 in memory (scans in; meshes,
//! boundaries, statistics and events out through a [`Sink`]), and [`run`] is a scenario's run:
//! [`prepare`] (read and check its files) -> [`track`] -> the [`OutputFolder`] sink.
//!
//! ```no_run
//! use ventrack::pipeline::{track, MemorySink, Scan, TrackConfig};
//! # fn scans() -> Vec<Scan<2>> { unimplemented!() }
//! let scans: Vec<Scan<2>> = scans();
//! let mut sink = MemorySink::default();
//! let tracking = track(&scans, &TrackConfig::default(), &mut sink).unwrap();
//! println!("{} times, {} steps", tracking.meshes.len(), tracking.record.steps.len());
//! ```

mod config;
mod enclose;
mod error;
mod events;
mod folder;
mod initial;
mod measures;
mod prepare;
mod reach;
mod resume;
mod scan;
mod scenario;
mod seeds;
mod sink;
mod track;
mod truth;

pub use config::{
    BoundaryConfig, BoundaryMethod, Level, MeshConfig, Outer, TrackConfig, DEFAULT_GRADE_2D,
    DEFAULT_GRADE_3D,
};
pub use error::TrackError;
pub use folder::{checksum, Figures, OutputFolder, RunOptions};
pub use initial::{InitialMesh, Mesher};
pub use measures::{
    component_measures, horn_ratios, outward_vertex_normals, signed_normal_displacement,
    ventricle_measures,
};
pub use prepare::{prepare, Scans};
pub use resume::StopAfter;
pub use scan::{Evolution, Scan, Segmented};
pub use scenario::{ScanEntry, Scenario};
pub use sink::{Checkpoint, MemorySink, Reached, Restart, Sink, Start, Step};
pub use track::{track, Tracking};

use crate::geometry::{Dim, Dimension};
use crate::levelset::Contour;
use crate::quality::QualityStats;
use crate::Result;
use std::path::PathBuf;

/// What a finished run did.
#[derive(Debug, Clone)]
pub struct RunSummary {
    /// The output folder.
    pub out: PathBuf,
    /// Dimension of the run (2 or 3).
    pub dim: usize,
    /// Accepted FEMWARP steps over all times.
    pub steps: usize,
    /// Quality of the initial mesh.
    pub initial: QualityStats,
    /// Quality at the last time, after improvement.
    pub last: QualityStats,
}

/// Runs a scenario into its output folder. Every input is read and checked before the folder
/// is touched.
pub fn run(s: &Scenario, opts: &RunOptions) -> Result<RunSummary> {
    crate::report::profile::start();
    crate::report::profile::switch(crate::report::profile::Stage::Read);
    match prepare(s)? {
        Scans::D2(scans) => run_d(s, &scans, opts),
        Scans::D3(scans) => run_d(s, &scans, opts),
    }
}

fn run_d<const D: usize>(s: &Scenario, scans: &[Scan<D>], opts: &RunOptions) -> Result<RunSummary>
where
    Dim<D>: Dimension<D> + Contour<D> + Mesher<D> + Figures<D>,
{
    let mut folder = OutputFolder::create(&s.output, &s.name, &s.description, opts)?;
    Sink::<D>::note(
        &mut folder,
        &format!("ventrack run '{}': {} scans, {D}D", s.name, scans.len()),
    );
    let tracking = track(scans, &s.config(), &mut folder)?;
    if let Some(p) = crate::report::profile::take() {
        let md = crate::report::profile::markdown(&p);
        crate::report::profile::append(&folder.path().join("report.md"), &md)?;
    }
    let rec = tracking.record;
    // A finished run has reached every time, the first included.
    let quality = |r: Option<&crate::io::record::TimeRow>| r.map(|r| r.quality.clone());
    let (Some(initial), Some(last)) = (quality(rec.times.first()), quality(rec.times.last()))
    else {
        return Err(crate::Error::Failed("the run reached no time".into()));
    };
    Ok(RunSummary {
        out: s.output.clone(),
        dim: D,
        steps: rec.steps.len(),
        initial,
        last,
    })
}
