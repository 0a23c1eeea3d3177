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
    if volumes.first().is_some_and(Volume::is_2d) {
        Ok(Scans::D2(scans_of(s, volumes)?))
    } else {
        Ok(Scans::D3(scans_of(s, volumes)?))
    }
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
