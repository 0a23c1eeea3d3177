//! Reads and checks every file a scenario names, before anything is written: the scans (all
//! of one size and dimension) and their truth masks, as [`Scan`]s for
//! [`track`](super::track).

use super::{Scan, ScanEntry, Scenario, TrackError};
use crate::image::{Connectivity, SegmentParams, Side, Volume};
use crate::io::{self, VolumeReadOptions as ReadOptions};
use crate::{Error, Result};

/// The scans of a scenario, whose dimension is known once the first is read.
#[derive(Debug, Clone)]
pub enum Scans {
    /// Images (depth 1).
    D2(Vec<Scan<2>>),
    /// Volumes.
    D3(Vec<Scan<3>>),
}

/// Reads every scan and truth mask of `s`.
pub fn prepare(s: &Scenario) -> Result<Scans> {
    let mut volumes: Vec<Volume> = Vec::with_capacity(s.scans.len());
    for entry in &s.scans {
        let v = io::read_volume(&entry.file, &read_options(entry))?;
        if let Some(first) = volumes.first() {
            if first.dims != v.dims {
                let e = TrackError::SizeDiffers {
                    found: v.dims,
                    first: first.dims,
                };
                return Err(Error::from(e).in_file(&entry.file));
            }
        }
        volumes.push(v);
    }
    check_output_location(s)?;
    if let Some(first) = volumes.first() {
        check_against_image(s, first)?;
    }
    if volumes.first().is_some_and(Volume::is_2d) {
        Ok(Scans::D2(scans_of(s, volumes)?))
    } else {
        Ok(Scans::D3(scans_of(s, volumes)?))
    }
}

/// The output folder must not be, or hold, a scan or a truth mask (the scenario's own folder
/// usually holds them).
fn check_output_location(s: &Scenario) -> Result<()> {
    let inputs: Vec<&std::path::Path> = s
        .scans
        .iter()
        .flat_map(|e| std::iter::once(e.file.as_path()).chain(e.truth.as_deref()))
        .collect();
    io::check_output_folder(&s.output, &inputs)
}

/// Bytes a mesh vertex costs with its cells, matrices and quality tables (a bound used only
/// to refuse sizes that cannot fit the budget).
const BYTES_PER_MESH_VERTEX: u128 = 1024;

/// The values that the image bounds: filter sizes, the boundary spacing and the mesh size.
fn check_against_image(s: &Scenario, image: &Volume) -> Result<()> {
    let dims = image.dims;
    let largest = dims.iter().copied().max().unwrap_or(1);
    for (i, e) in s.scans.iter().enumerate() {
        if let Some(k) = e.filter.filter(|&k| k > largest) {
            let rule = format!(
                "not larger than the image ({}x{}x{})",
                dims[0], dims[1], dims[2]
            );
            return Err(s.refuse(&format!("scans[{i}].filter"), rule, k));
        }
    }
    // The boundary vertices a loop gets: at most 4 per voxel of its length.
    let voxel = image.spacing.iter().copied().fold(f64::INFINITY, f64::min);
    if let Some(h) = s.boundary.spacing.filter(|&h| h < voxel / 4.0) {
        let rule = format!("at least a quarter of the smallest voxel size ({voxel})");
        return Err(s.refuse("boundary.spacing", rule, h));
    }
    if let Some(h) = s.mesh.size {
        let vertices = (0..3)
            .filter(|&a| dims[a] > 1)
            .map(|a| dims[a] as f64 * image.spacing[a] / h + 1.0)
            .product::<f64>();
        let bytes = vertices * BYTES_PER_MESH_VERTEX as f64;
        if bytes.is_nan() || bytes > crate::budget::max_memory() as f64 {
            let rule = format!(
                "large enough for the memory budget (--max-memory): about {vertices:.3e} mesh vertices on this image"
            );
            return Err(s.refuse("mesh.size", rule, h));
        }
    }
    Ok(())
}

fn read_options(entry: &ScanEntry) -> ReadOptions {
    let at = |v: &Vec<f64>, i: usize| v.get(i).copied().unwrap_or(1.0);
    ReadOptions {
        spacing: entry
            .spacing
            .as_ref()
            .map(|v| [at(v, 0), at(v, 1), at(v, 2)]),
    }
}

/// The scans of dimension `D`, with their segmentation settings and truth masks.
fn scans_of<const D: usize>(s: &Scenario, volumes: Vec<Volume>) -> Result<Vec<Scan<D>>> {
    s.scans
        .iter()
        .zip(volumes)
        .map(|(entry, image)| scan_of(entry, image))
        .collect()
}

fn scan_of<const D: usize>(entry: &ScanEntry, image: Volume) -> Result<Scan<D>> {
    let spacing = image.spacing;
    let mut scan = Scan::<D>::new(entry.file.display().to_string(), entry.time, image)?;
    let at = |v: &Vec<usize>, i: usize| v.get(i).copied().unwrap_or(0);
    scan.segmentation = SegmentParams {
        filter: entry.filter,
        threshold: entry.threshold,
        side: if entry.above {
            Side::Above
        } else {
            Side::Below
        },
        connectivity: Connectivity::Face,
        seeds: entry
            .seeds
            .iter()
            .map(|v| [at(v, 0), at(v, 1), at(v, 2)])
            .collect(),
        keep: entry.keep,
    };
    scan.brain_threshold = entry.brain_threshold;
    scan.follow = entry.follow;
    let Some(path) = &entry.truth else {
        return Ok(scan);
    };
    if !path.exists() {
        return Err(Error::from(TrackError::TruthMissing).in_file(path));
    }
    let opts = ReadOptions {
        spacing: Some([spacing[0], spacing[1], spacing[2]]),
    };
    let truth = io::read_volume(path, &opts)?;
    scan.with_truth(truth).map_err(|e| e.in_file(path))
}
