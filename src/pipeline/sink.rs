//! Where a tracking run's results go as they are made. [`track`](super::track) calls a
//! [`Sink`] for every decision, stage, prepared scan, accepted step and reached time; the
//! output folder ([`OutputFolder`](super::OutputFolder)) is one sink, [`MemorySink`] (for
//! tests and notebooks) another. Every method but [`Sink::note`] has a default that does
//! nothing. After every complete time the sink gets a [`Checkpoint`], enough to continue the
//! run from that time; a sink that kept one hands it back as a [`Restart`] when the run is
//! resumed.

use super::{Scan, Segmented};
use crate::adapt::boundary::VertexIds;
use crate::geometry::{Mesh, Point, Surface};
use crate::io::record::Record;
use crate::Result;

/// The first time: the initial mesh and its boundary.
pub struct Start<'a, const D: usize> {
    /// The first scan's time.
    pub time: f64,
    /// The initial mesh.
    pub mesh: &'a Mesh<D>,
    /// Its tracked boundary.
    pub boundary: &'a Surface<D>,
    /// The mesh vertex of every boundary point.
    pub vertex_of: &'a [u32],
    /// The persistent id of every mesh vertex.
    pub ids: &'a VertexIds,
}

/// One accepted FEMWARP step.
pub struct Step<'a, const D: usize> {
    /// Step number over the run (1, 2, ...).
    pub number: usize,
    /// The step's time, interpolated between the scans.
    pub time: f64,
    /// The mesh straight out of FEMWARP.
    pub deformed: &'a Mesh<D>,
    /// The mesh after the improvement.
    pub improved: &'a Mesh<D>,
    /// The initial mesh's points (displacements are measured from them).
    pub initial_points: &'a [Point<D>],
    /// The mesh generation (0 for the initial mesh, one more at every remesh).
    pub generation: usize,
    /// The persistent id of every mesh vertex (both meshes have the same vertices).
    pub ids: &'a VertexIds,
}

/// A later scan time reached.
pub struct Reached<'a, const D: usize> {
    /// Index of the time (1, 2, ...).
    pub index: usize,
    /// The scan's time.
    pub time: f64,
    /// The mesh at this time, improved.
    pub mesh: &'a Mesh<D>,
    /// The initial mesh's points.
    pub initial_points: &'a [Point<D>],
    /// The tracked boundary at this time.
    pub boundary: &'a Surface<D>,
    /// The tracked boundary at the previous time (same points, same order; after a remesh,
    /// the nearest points of the previous boundary; after a boundary adaptation, where the
    /// kept points were and, for inserted ones, between their parents').
    pub previous: &'a Surface<D>,
    /// How far each boundary point moved since the previous time (world units).
    pub movement: &'a [f64],
    /// The mesh generation (0 for the initial mesh, one more at every remesh).
    pub generation: usize,
    /// The mesh vertex of every boundary point.
    pub vertex_of: &'a [u32],
    /// The persistent id of every mesh vertex.
    pub ids: &'a VertexIds,
}

/// The state of a run after a complete time (its files written and its record made): what
/// the next time starts from.
pub struct Checkpoint<'a, const D: usize> {
    /// Index of the time (0 is the first scan).
    pub index: usize,
    /// The mesh at this time, improved.
    pub mesh: &'a Mesh<D>,
    /// The first-scan position of every mesh vertex (displacements are measured from them).
    pub initial_points: &'a [Point<D>],
    /// The tracked boundary at this time.
    pub boundary: &'a Surface<D>,
    /// The mesh vertex of every boundary point.
    pub vertex_of: &'a [u32],
    /// The mesh generation (0 for the initial mesh, one more at every remesh).
    pub generation: usize,
    /// Accepted steps so far over the run.
    pub steps: usize,
    /// The persistent id of every mesh vertex.
    pub ids: &'a VertexIds,
    /// The shortest and longest boundary edge of this generation's first mesh (what the
    /// boundary adaptation keeps the edges within, with the spacing bounds).
    pub edge_range: [f64; 2],
    /// The record so far.
    pub record: &'a Record,
}

/// A [`Checkpoint`] handed back by a sink to resume a run from it.
#[derive(Debug, Clone)]
pub struct Restart<const D: usize> {
    /// Index of the time (0 is the first scan).
    pub index: usize,
    /// The mesh at this time, improved.
    pub mesh: Mesh<D>,
    /// The first-scan position of every mesh vertex.
    pub initial_points: Vec<Point<D>>,
    /// The tracked boundary at this time.
    pub boundary: Surface<D>,
    /// The mesh vertex of every boundary point.
    pub vertex_of: Vec<u32>,
    /// The mesh generation.
    pub generation: usize,
    /// Accepted steps so far over the run.
    pub steps: usize,
    /// The persistent id of every mesh vertex.
    pub ids: VertexIds,
    /// See [`Checkpoint::edge_range`].
    pub edge_range: [f64; 2],
    /// The record so far.
    pub record: Record,
}

/// Receives a tracking run's results as they are made; an error stops the run.
pub trait Sink<const D: usize> {
    /// A decision or a result, for the log.
    fn note(&mut self, line: &str);
    /// The stage now running, for a progress display.
    fn stage(&mut self, _what: &str) {}
    /// A scan's segmentation: where its seeds came from and what the leak test left out, for
    /// the log and the report (by default a note).
    fn segmentation(&mut self, line: &str) {
        self.note(line);
    }
    /// Every scan after segmentation and level sets.
    fn scans(&mut self, _scans: &[Scan<D>], _segmented: &[Segmented]) -> Result<()> {
        Ok(())
    }
    /// The initial mesh of the first time.
    fn initial(&mut self, _start: &Start<'_, D>) -> Result<()> {
        Ok(())
    }
    /// An accepted step.
    fn step(&mut self, _step: &Step<'_, D>) -> Result<()> {
        Ok(())
    }
    /// A later time reached.
    fn time(&mut self, _reached: &Reached<'_, D>) -> Result<()> {
        Ok(())
    }
    /// The record so far, after every time.
    fn record(&mut self, _record: &Record) -> Result<()> {
        Ok(())
    }
    /// The state after a complete time, to resume from (after [`Sink::record`]).
    fn checkpoint(&mut self, _checkpoint: &Checkpoint<'_, D>) -> Result<()> {
        Ok(())
    }
    /// Asked once, after [`Sink::scans`]: the checkpoints of the complete times of an
    /// interrupted run to continue (every time from the first, in order), or none to start
    /// afresh.
    fn resume(&mut self) -> Result<Vec<Restart<D>>> {
        Ok(Vec::new())
    }
    /// The end of the run, with the whole record (its `failure` says why a run stopped early).
    fn finish(&mut self, _record: &Record) -> Result<()> {
        Ok(())
    }
}

/// A sink that keeps the log lines and every improved step's mesh in memory.
#[derive(Debug, Clone, Default)]
pub struct MemorySink<const D: usize> {
    /// The log lines, in order.
    pub notes: Vec<String>,
    /// Every accepted step: its time and the improved mesh.
    pub steps: Vec<(f64, Mesh<D>)>,
    /// The record at the end.
    pub record: Option<Record>,
}

impl<const D: usize> Sink<D> for MemorySink<D> {
    fn note(&mut self, line: &str) {
        self.notes.push(line.to_string());
    }

    fn step(&mut self, step: &Step<'_, D>) -> Result<()> {
        self.steps.push((step.time, step.improved.clone()));
        Ok(())
    }

    fn finish(&mut self, record: &Record) -> Result<()> {
        self.record = Some(record.clone());
        Ok(())
    }
}
