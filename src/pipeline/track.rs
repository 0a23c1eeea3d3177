//! Algorithm 1 in memory: scans in; meshes, boundaries, statistics and events out, through a
//! [`Sink`]. No file name is known here: the output folder is one sink among others.
//!
//! Data flow: scans -> (registration) -> denoise and segment -> level sets -> initial mesh of
//! the first time -> its boundary vertices carried to every later zero level set (one-to-one
//! correspondence) -> FEMWARP with the step control to each later time, the improvement after
//! every accepted step. At a topology event (a ventricle component splits, merges, vanishes
//! or appears between two times, or the boundary cannot be carried for a geometric reason such
//! as fold-over) the domain is remeshed from the current time's level set by the same mesher
//! and what is tracked is transferred ([`crate::adapt::remesh`]); the run goes on with the
//! next mesh generation.
//!
//! After the warp to a time, the boundary is adapted ([`crate::adapt::boundary`]) where its
//! edges left the spacing bounds: split and collapsed on the boundary and its cells, new
//! points put on this time's front. The adaptation comes after the warp, not before, because
//! only then is the mesh on the front where the new points go, and the next carry starts from
//! the evened boundary; an adapted mesh is one more step at the same time. Every boundary
//! vertex keeps a persistent id over the run ([`VertexIds`]): a kept vertex keeps its id, an
//! inserted one gets the next free id and its two parents, and a remeshed domain's vertices
//! get new ids from the next free one.

use std::cell::RefCell;

use super::enclose;
use super::events::{identities, Identity};
use super::initial::{InitialMesh, Mesher};
use super::reach;
use super::scan::{level_set_measure, segment_all};
use super::sink::{Checkpoint, Reached, Restart, Sink, Start, Step};
use super::truth::truth_distance;
use super::{Level, Scan, Segmented, TrackConfig, TrackError};
use crate::adapt::boundary::{self as adapt, AdaptParams, AdaptReport, VertexIds};
use crate::adapt::remesh::{self, Tracked};
use crate::boundary::{self, BoundaryError, Carried, CarryParams};
use crate::geometry::{Dim, Dimension, Mesh, Point, Surface};
use crate::image::{self, Connectivity};
use crate::io::record::{Record, StepRow, TimeRow};
use crate::levelset::{self, Contour, Topology};
use crate::quality::{ImproveReport, QualityStats, StepRecord};
use crate::report::profile::{self, Stage};
use crate::warp::{self, Partition, StepInfo, WarpOptions};
use crate::{Error, Result};

/// What a tracking run made: the mesh and the tracked boundary at every scan time, and the
/// record of the run (times, steps, quality, and per time the mesh generation and the
/// ventricle components with their ids and areas or volumes).
#[derive(Debug, Clone)]
pub struct Tracking<const D: usize> {
    /// The mesh at each scan time (the first is the initial mesh).
    pub meshes: Vec<Mesh<D>>,
    /// The tracked boundary at each scan time: the same points in the same order within one
    /// mesh generation until the boundary is adapted; [`Tracking::vertex_ids`] maps them.
    pub boundaries: Vec<Surface<D>>,
    /// The mesh generation at each scan time (one more after every remesh).
    pub generations: Vec<usize>,
    /// The persistent id of every point of the tracked boundary at each scan time: a vertex
    /// has the same id at every time it exists.
    pub vertex_ids: Vec<Vec<u64>>,
    /// The times, the steps and their quality.
    pub record: Record,
}

/// Tracks the ventricles through `scans` (Algorithm 1): everything the run makes goes to
/// `sink` as it is made, so a run that fails part way has handed over what it completed; the
/// record then says why it stopped (and the error is returned). After every complete time the
/// sink gets a [`Checkpoint`]; when [`Sink::resume`] hands checkpoints back, the run continues
/// after the last of them instead of starting at the first time.
pub fn track<const D: usize>(
    scans: &[Scan<D>],
    config: &TrackConfig,
    sink: &mut dyn Sink<D>,
) -> Result<Tracking<D>>
where
    Dim<D>: Dimension<D> + Contour<D> + Mesher<D>,
{
    check_scans(scans)?;
    let (segmented, seg_error) =
        reach::refuse_reaching(scans, config, segment_all(scans, config, sink));
    if segmented.is_empty() {
        if let Some(e) = seg_error {
            return Err(e);
        }
    }
    sink.scans(&scans[..segmented.len()], &segmented)?;
    let resumed = sink.resume()?;
    let conn = match config.boundary.topology {
        Topology::Adapt => Connectivity::Face,
        Topology::Preserve => Connectivity::Full,
    };
    let mut run = Run {
        scans,
        segmented: &segmented,
        config,
        record: empty_record(D),
        meshes: Vec::new(),
        boundaries: Vec::new(),
        generations: Vec::new(),
        vertex_ids: Vec::new(),
        identities: identities(&segmented, conn),
    };
    // A scan that could not be segmented ends the run after the times before it.
    let result = run
        .all_times(resumed, sink)
        .and(seg_error.map_or(Ok(()), Err));
    if let Err(e) = &result {
        run.record.failure = Some(e.to_string());
        sink.note(&format!("failed: {e}"));
    }
    sink.finish(&run.record)?;
    result?;
    Ok(Tracking {
        meshes: run.meshes,
        boundaries: run.boundaries,
        generations: run.generations,
        vertex_ids: run.vertex_ids,
        record: run.record,
    })
}

/// The record of a run that has reached no time yet.
fn empty_record(dim: usize) -> Record {
    Record {
        name: String::new(),
        description: String::new(),
        dim,
        initial_mesh: String::new(),
        initial: None,
        times: Vec::new(),
        steps: Vec::new(),
        failure: None,
        volumes: Vec::new(),
        provenance: None,
    }
}

/// At least two scans, times increasing, one grid.
fn check_scans<const D: usize>(scans: &[Scan<D>]) -> Result<()> {
    if scans.len() < 2 {
        return Err(TrackError::TooFewScans { found: scans.len() }.into());
    }
    for w in scans.windows(2) {
        if w[1].time.is_nan() || w[1].time <= w[0].time {
            return Err(TrackError::TimesNotIncreasing {
                before: w[0].time,
                after: w[1].time,
            }
            .into());
        }
        if w[1].image.dims != scans[0].image.dims {
            let e = TrackError::SizeDiffers {
                found: w[1].image.dims,
                first: scans[0].image.dims,
            };
            return Err(Error::from(e).in_file(&w[1].name));
        }
    }
    Ok(())
}

/// The state of one run.
struct Run<'a, const D: usize> {
    scans: &'a [Scan<D>],
    segmented: &'a [Segmented],
    config: &'a TrackConfig,
    record: Record,
    meshes: Vec<Mesh<D>>,
    boundaries: Vec<Surface<D>>,
    generations: Vec<usize>,
    vertex_ids: Vec<Vec<u64>>,
    /// The ventricle components of every segmented time, with their ids.
    identities: Vec<Identity>,
}

/// What is carried from one time to the next.
struct Current<const D: usize> {
    mesh: Mesh<D>,
    part: Partition,
    /// The surface point of every prescribed mesh vertex.
    surface_of: Vec<u32>,
    /// The mesh vertex of every surface point.
    vertex_of: Vec<u32>,
    /// The mesh generation: 0 for the initial mesh, one more at every remesh.
    generation: usize,
    initial_points: Vec<Point<D>>,
    boundary: Surface<D>,
    steps: usize,
    /// The persistent id of every mesh vertex.
    ids: VertexIds,
    /// The shortest and longest boundary edge of this generation's first mesh.
    edge_range: [f64; 2],
}

impl<const D: usize> Current<D> {
    /// The id of every boundary point.
    fn boundary_ids(&self) -> Vec<u64> {
        (self.vertex_of.iter())
            .map(|&v| self.ids.id[v as usize])
            .collect()
    }
}

impl<const D: usize> Run<'_, D>
where
    Dim<D>: Dimension<D> + Contour<D> + Mesher<D>,
{
    fn all_times(&mut self, resumed: Vec<Restart<D>>, sink: &mut dyn Sink<D>) -> Result<()> {
        let mut now = match self.restore(resumed)? {
            Some(now) => now,
            None => self.start(sink)?,
        };
        for t in self.meshes.len()..self.segmented.len() {
            self.reach(t, &mut now, sink)?;
        }
        Ok(())
    }

    /// The state after the last of `resumed` (the checkpoints of every complete time, in
    /// order), the record and the meshes of those times; none to start afresh.
    fn restore(&mut self, resumed: Vec<Restart<D>>) -> Result<Option<Current<D>>> {
        let Some(last) = resumed.last() else {
            return Ok(None);
        };
        let in_order = resumed.iter().enumerate().all(|(i, r)| r.index == i);
        if !in_order
            || last.index >= self.segmented.len()
            || last.record.times.len() != resumed.len()
        {
            return Err(Error::BadInput(format!(
                "the checkpoints to resume from (times 0 to {}) do not fit the {} segmented \
                 scans of this run",
                last.index,
                self.segmented.len()
            )));
        }
        self.record = last.record.clone();
        let mut now = None;
        for r in resumed {
            self.meshes.push(r.mesh.clone());
            self.boundaries.push(r.boundary.clone());
            self.generations.push(r.generation);
            let ids = r.vertex_of.iter().map(|&v| r.ids.id.get(v as usize));
            self.vertex_ids
                .push(ids.map(|i| i.copied().unwrap_or(adapt::NO_ID)).collect());
            now = Some(r);
        }
        let Some(r) = now else { return Ok(None) };
        let init = InitialMesh {
            mesh: r.mesh,
            surface: r.boundary,
            vertex_of: r.vertex_of,
            note: String::new(),
        };
        let mut now = current(init)?;
        if r.initial_points.len() != now.mesh.n_points() {
            return Err(Error::BadInput(format!(
                "the checkpoint of time {} has {} first-scan positions for {} mesh vertices",
                r.index,
                r.initial_points.len(),
                now.mesh.n_points()
            )));
        }
        now.initial_points = r.initial_points;
        now.generation = r.generation;
        now.steps = r.steps;
        now.ids = r.ids;
        now.edge_range = r.edge_range;
        Ok(Some(now))
    }

    /// Hands the state after time `t` to the sink.
    fn checkpoint(&self, t: usize, now: &Current<D>, sink: &mut dyn Sink<D>) -> Result<()> {
        sink.checkpoint(&Checkpoint {
            index: t,
            mesh: &now.mesh,
            initial_points: &now.initial_points,
            boundary: &now.boundary,
            vertex_of: &now.vertex_of,
            generation: now.generation,
            steps: now.steps,
            ids: &now.ids,
            edge_range: now.edge_range,
            record: &self.record,
        })
    }

    /// The initial mesh of the first time, checked against the segmentation.
    fn start(&mut self, sink: &mut dyn Sink<D>) -> Result<Current<D>> {
        sink.stage("initial mesh");
        profile::switch(Stage::Mesh);
        let (scan, t0) = (&self.scans[0], &self.segmented[0]);
        let init = initial_mesh::<D>(self.config, scan, t0, 0)?;
        sink.note(&init.note);
        self.record.initial_mesh = init.note.clone();
        let stats = QualityStats::of(&init.mesh);
        self.record.initial = Some(stats.clone());
        let now = current(init)?;
        sink.initial(&Start {
            time: scan.time,
            mesh: &now.mesh,
            boundary: &now.boundary,
            vertex_of: &now.vertex_of,
            ids: &now.ids,
        })?;
        let truth = match &scan.truth {
            Some(m) => truth_distance(&now.boundary, t0, m)?,
            None => None,
        };
        self.record.times.push(TimeRow {
            truth,
            ..self.time_row(0, &now, stats, None, None)
        });
        self.note_components(0, sink);
        self.meshes.push(now.mesh.clone());
        self.boundaries.push(now.boundary.clone());
        self.generations.push(0);
        self.vertex_ids.push(now.boundary_ids());
        sink.record(&self.record)?;
        self.checkpoint(0, &now, sink)?;
        Ok(now)
    }

    /// Reaches time `t`: carries the boundary there and warps the mesh, or remeshes at a
    /// topology event.
    fn reach(&mut self, t: usize, now: &mut Current<D>, sink: &mut dyn Sink<D>) -> Result<()> {
        let events = self.identities[t].events(&self.identities[t - 1]);
        if !events.is_empty() {
            let why = format!("the ventricles' topology changed: {}", events.join("; "));
            return self.remesh(t, now, &why, sink);
        }
        sink.stage(&format!("correspondence to time {t}"));
        profile::switch(Stage::Correspondence);
        let c = match self.carry(t, &now.boundary) {
            Ok(c) => self.enclosing(t, c, sink),
            Err(Error::Boundary(b)) if is_event(&b) => {
                return self.remesh(t, now, &b.to_string(), sink)
            }
            Err(e) => return Err(at_time(e, t, &self.scans[t].name)),
        };
        sink.note(&format!(
            "time {t}: {} boundary vertices carried, largest residual {:.4} voxels, spacing \
             ratio {:.3}, largest movement {:.3}",
            c.surface.points.len(),
            c.max_residual,
            c.spacing_ratio,
            c.movement.iter().copied().fold(0.0, f64::max)
        ));
        sink.stage(&format!("warp to time {t}"));
        profile::switch(Stage::Warp);
        let (rows, result) = self.warp(t, now, &c.checkpoints, sink);
        for r in rows.iter().filter(|r| r.halvings > 0) {
            sink.note(&format!(
                "time {t}, step {}: the full step inverted {} cells; halved {} times \
                 (fraction {:.4e})",
                r.step, r.inverted_full_step, r.halvings, r.fraction
            ));
        }
        let n_rows = rows.len();
        let last_deformed = rows.last().map(|r| r.deformed.clone());
        self.record.steps.extend(rows);
        now.steps += n_rows;
        result.map_err(|e| failed_at(e, t, &self.scans[t].name))?;
        let previous = std::mem::replace(&mut now.boundary, c.surface);
        let (previous, adapted) = self
            .adapt(t, now, previous, sink)
            .map_err(|e| at_time(e, t, &self.scans[t].name))?;
        let movement = match adapted {
            Some(_) => distances(&previous, &now.boundary),
            None => c.movement,
        };
        let reached = Arrival {
            previous: &previous,
            movement: &movement,
            carried: Some((c.max_residual, c.spacing_ratio)),
            adapted: adapted.as_ref().map(|a| [a.splits, a.collapses]),
            steps: n_rows + usize::from(adapted.is_some()),
            deformed: last_deformed,
        };
        self.arrive(t, now, reached, sink)
    }

    /// Adapts the boundary of the mesh that reached time `t` (on this time's front) where its
    /// edges left the spacing bounds (widened to the generation's first boundary, so that a
    /// boundary that did not move is left alone). An adapted mesh is improved and handed over
    /// as one more step at this time, and `now` follows it (boundary, ids, first-scan
    /// positions). Returns the previous time's boundary point for point with the new boundary
    /// (inserted points between their parents'), and what the adaptation did, if anything.
    fn adapt(
        &mut self,
        t: usize,
        now: &mut Current<D>,
        previous: Surface<D>,
        sink: &mut dyn Sink<D>,
    ) -> Result<(Surface<D>, Option<AdaptReport>)> {
        let d = &self.segmented[t];
        let params = self.adapt_params(now, d);
        let mut before = now.mesh.points.clone();
        for (&v, p) in now.vertex_of.iter().zip(&previous.points) {
            before[v as usize] = *p;
        }
        let old_ids = now.boundary_ids();
        let mut mesh = now.mesh.clone();
        let mut ids = now.ids.clone();
        let mut initial = now.initial_points.clone();
        let tracked = &mut [&mut initial, &mut before];
        let report = adapt::adapt_on_front(&mut mesh, &mut ids, tracked, &d.domain, &params)?;
        if report.splits + report.collapses == 0 {
            return Ok((previous, None));
        }
        let raw = mesh.clone();
        let clock = profile::enter(Stage::Improve);
        let improved = self.config.improve.improver().improve(&mut mesh)?;
        drop(clock);
        let (mut surface, vertex_of) =
            adapt::adapted_boundary(&mesh, &ids, &now.boundary, &old_ids)?;
        // The new points are on the level set, and a collapse takes a chord's measure.
        let enclosed = walls_target(self.config, d).and_then(|(target, limit)| {
            let e = enclose::enclose(&mut mesh, &mut surface, &vertex_of, target, limit)?;
            Some(format!("; {}", enclosed_note(&e, target)))
        });
        let prev = Surface {
            points: vertex_of.iter().map(|&v| before[v as usize]).collect(),
            facets: surface.facets.clone(),
        };
        let init = InitialMesh {
            mesh,
            surface,
            vertex_of,
            note: String::new(),
        };
        let next = Current {
            initial_points: initial,
            generation: now.generation,
            steps: now.steps + 1,
            ids,
            edge_range: now.edge_range,
            ..current(init)?
        };
        sink.note(&format!(
            "time {t}: boundary adapted on this time's front: {} splits, {} collapses ({} \
             refused; edges kept within {:.3} to {:.3}); {} boundary vertices, {} cells{}",
            report.splits,
            report.collapses,
            report.refused,
            params.bounds[0] * params.spacing,
            params.bounds[1] * params.spacing,
            next.vertex_of.len(),
            next.mesh.n_cells(),
            enclosed.unwrap_or_default()
        ));
        self.whole_step(t, &next, &raw, improved, sink)?;
        *now = next;
        Ok((prev, Some(report)))
    }

    /// The adaptation's spacing and bounds at a time of segmentation `d`: the boundary
    /// spacing, the bounds widened to the generation's first boundary edges with a slack of
    /// [`EDGE_SLACK`], so that the mesher's own short or long edges (3D isosurface stuffing
    /// makes both), moved a little by the carry, are left alone.
    fn adapt_params(&self, now: &Current<D>, d: &Segmented) -> AdaptParams {
        let b = &self.config.boundary;
        let h = b.spacing_or(levelset::min_spacing(&d.phi));
        let [lo, hi] = b.spacing_bounds;
        let [e0, e1] = now.edge_range;
        let lo = if e0 > 0.0 {
            lo.min(e0 / (EDGE_SLACK * h))
        } else {
            lo
        };
        AdaptParams {
            spacing: h,
            bounds: [lo, hi.max(EDGE_SLACK * e1 / h)],
            ..AdaptParams::default()
        }
    }

    /// A step made at time `t` as a whole (an adaptation or a remesh, not a warp): the mesh
    /// `raw` as made and `next.mesh` after improvement go to the sink and the record.
    fn whole_step(
        &mut self,
        t: usize,
        next: &Current<D>,
        raw: &Mesh<D>,
        improved: ImproveReport,
        sink: &mut dyn Sink<D>,
    ) -> Result<()> {
        let time = self.scans[t].time;
        sink.step(&Step {
            number: next.steps,
            time,
            deformed: raw,
            improved: &next.mesh,
            initial_points: &next.initial_points,
            generation: next.generation,
            ids: &next.ids,
        })?;
        let quality = (QualityStats::of(raw), QualityStats::of(&next.mesh));
        let row = remesh_row([next.steps, t], time, quality, improved);
        self.record.steps.push(row);
        Ok(())
    }

    /// Remeshes the domain at time `t` from its level set (the initial mesher), transfers
    /// the first-scan positions to the new mesh, and hands it over as one step and as the
    /// mesh of time `t`.
    fn remesh(
        &mut self,
        t: usize,
        now: &mut Current<D>,
        why: &str,
        sink: &mut dyn Sink<D>,
    ) -> Result<()> {
        let (scan, d) = (&self.scans[t], &self.segmented[t]);
        sink.stage(&format!("remesh at time {t}"));
        profile::switch(Stage::Mesh);
        let init =
            initial_mesh::<D>(self.config, scan, d, t).map_err(|e| at_time(e, t, &scan.name))?;
        let old = Tracked {
            mesh: &now.mesh,
            initial_points: &now.initial_points,
            boundary: &now.boundary,
            vertex_of: &now.vertex_of,
        };
        let tr = remesh::transfer(&old, &init.mesh, &init.surface, &init.vertex_of)?;
        let note = init.note.clone();
        let raw = init.mesh.clone();
        let mut next = current(init)?;
        let clock = profile::enter(Stage::Improve);
        let improved = self.config.improve.improver().improve(&mut next.mesh)?;
        drop(clock);
        next.generation = now.generation + 1;
        next.steps = now.steps + 1;
        next.initial_points = tr.initial_points;
        next.ids = VertexIds::of_mesh_from(&next.mesh, &next.vertex_of, now.ids.next);
        sink.note(&format!(
            "time {t}: topology event ({why}); remeshed the domain from this time's level set \
             (mesh generation {}): {note}; first-scan positions transferred ({} vertices \
             located in the old mesh, the boundary and {} others along the old boundary; \
             farthest new boundary point {:.3} from the old boundary)",
            next.generation,
            tr.located,
            next.mesh.n_points() - tr.located - next.vertex_of.len(),
            tr.largest_gap
        ));
        let previous = Surface {
            points: tr.previous,
            facets: next.boundary.facets.clone(),
        };
        let movement: Vec<f64> = previous
            .points
            .iter()
            .zip(&next.boundary.points)
            .map(|(a, b)| (a - b).norm())
            .collect();
        self.whole_step(t, &next, &raw, improved, sink)?;
        *now = next;
        let reached = Arrival {
            previous: &previous,
            movement: &movement,
            carried: None,
            adapted: None,
            steps: 1,
            deformed: None,
        };
        self.arrive(t, now, reached, sink)
    }

    /// Time `t` reached with the mesh and boundary of `now`: hands them to the sink and
    /// records the time.
    fn arrive(
        &mut self,
        t: usize,
        now: &Current<D>,
        a: Arrival<'_, D>,
        sink: &mut dyn Sink<D>,
    ) -> Result<()> {
        let (scan, d) = (&self.scans[t], &self.segmented[t]);
        let stats = QualityStats::of(&now.mesh);
        sink.note(&format!(
            "time {t}: reached in {} steps (mesh generation {}); inverse mean ratio {}",
            a.steps,
            now.generation,
            stats.table_row()
        ));
        sink.time(&Reached {
            index: t,
            time: scan.time,
            mesh: &now.mesh,
            initial_points: &now.initial_points,
            boundary: &now.boundary,
            previous: a.previous,
            movement: a.movement,
            generation: now.generation,
            vertex_of: &now.vertex_of,
            ids: &now.ids,
        })?;
        let truth = match &scan.truth {
            Some(m) => truth_distance(&now.boundary, d, m)?,
            None => None,
        };
        let iterations = d.evolution.map(|e| e.iterations);
        self.record.times.push(TimeRow {
            carried_max_residual_voxels: a.carried.map(|c| c.0),
            carried_spacing_ratio: a.carried.map(|c| c.1),
            adapted: a.adapted,
            steps: a.steps,
            truth,
            ..self.time_row(t, now, stats, a.deformed, iterations)
        });
        self.note_components(t, sink);
        sink.record(&self.record)?;
        self.meshes.push(now.mesh.clone());
        self.boundaries.push(now.boundary.clone());
        self.generations.push(now.generation);
        self.vertex_ids.push(now.boundary_ids());
        self.checkpoint(t, now, sink)
    }

    /// The ventricle components of time `t` (the last time row), for the log.
    fn note_components(&self, t: usize, sink: &mut dyn Sink<D>) {
        let Some(row) = self.record.times.last() else {
            return;
        };
        let parts: Vec<String> = row
            .components
            .iter()
            .map(|c| {
                let mesh = c.mesh.map_or("-".into(), |m| format!("{m:.1}"));
                let from = match c.parents.as_slice() {
                    [] => String::new(),
                    [p] if *p == c.id => String::new(),
                    ps => format!(" from {ps:?}"),
                };
                format!("{}{from}: {:.1} level set, {mesh} mesh", c.id, c.level_set)
            })
            .collect();
        sink.note(&format!(
            "time {t}: ventricle components {}",
            parts.join("; ")
        ));
    }

    /// The boundary of the previous time carried to the zero level set of time `t`: the
    /// per-time carry step (the error is the carry's own; the caller says what it means).
    fn carry(&self, t: usize, from: &Surface<D>) -> Result<Carried<D>> {
        let b = &self.config.boundary;
        let params = CarryParams {
            tolerance: b.tolerance,
            max_spacing_ratio: b.max_spacing_ratio,
            ..CarryParams::default()
        };
        // Along the evolution from the previous time's front, through its checkpoints.
        let path: Vec<&image::Volume> = self.segmented[t].fronts.iter().collect();
        let start = &self.segmented[t - 1].domain;
        boundary::follow(from, start, &path, &params)
    }

    /// The carried boundary `c` with its ventricle walls moved out so that it encloses the
    /// segmented measure of time `t`, when the scenario asks ([`walls_target`]): the warp's
    /// last target.
    fn enclosing(&self, t: usize, mut c: Carried<D>, sink: &mut dyn Sink<D>) -> Carried<D> {
        let d = &self.segmented[t];
        let Some((target, limit)) = walls_target(self.config, d) else {
            return c;
        };
        if let Some(e) = enclose::walls_enclosing(&c.surface, target, limit) {
            sink.note(&format!("time {t}: {}", enclosed_note(&e, target)));
            if let Some(last) = c.checkpoints.last_mut() {
                last.clone_from(&e.points);
            }
            c.surface.points = e.points;
        }
        c
    }

    /// FEMWARP with the step control from the current mesh to the carried boundary, the
    /// improvement after every step; every accepted step goes to the sink. Returns the step
    /// rows made, and how the warp ended.
    fn warp(
        &self,
        t: usize,
        now: &mut Current<D>,
        checkpoints: &[Vec<Point<D>>],
        sink: &mut dyn Sink<D>,
    ) -> (Vec<StepRow>, Result<Vec<StepInfo>>) {
        // The carried boundary's checkpoints are the intermediate targets (the schedule's own
        // between each two); one step per time keeps the last alone.
        let one_step = self.config.warp.schedule == warp::Schedule::OneStep;
        let goals = &checkpoints[if one_step { checkpoints.len() - 1 } else { 0 }..];
        let mut source = warp::prescribed_positions(&now.mesh, &now.part);
        let mut targets = Vec::new();
        for goal_points in goals {
            let goal: Vec<Point<D>> = (now.part.prescribed.iter())
                .map(|&p| goal_points[now.surface_of[p as usize] as usize])
                .collect();
            targets.extend(self.config.warp.targets(&source, goal.clone()));
            source = goal;
        }
        let opts = WarpOptions {
            max_halvings: self.config.warp.halvings_allowed(),
            ..self.config.warp
        };
        let m = targets.len() as f64;
        let (t_prev, t_now) = (self.scans[t - 1].time, self.scans[t].time);
        let improver = self.config.improve.improver();
        // What the improvement did at a step, handed from the hook to the observer.
        let improved: RefCell<Option<ImproveReport>> = RefCell::new(None);
        let mut hook = |mesh: &mut Mesh<D>, _: &StepInfo| -> Result<()> {
            let _clock = profile::enter(Stage::Improve);
            *improved.borrow_mut() = Some(improver.improve(mesh)?);
            Ok(())
        };
        let mut rows: Vec<StepRow> = Vec::new();
        let first = now.steps;
        let (initial_points, generation, ids) = (&now.initial_points, now.generation, &now.ids);
        let mut observer = |info: &StepInfo, raw: &Mesh<D>, better: &Mesh<D>| -> Result<()> {
            let r = &StepRecord::of(info, raw, better);
            let row = step_row(
                first + rows.len() + 1,
                t,
                t_prev + (r.info.to / m) * (t_now - t_prev),
                r,
                improved.borrow_mut().take(),
            );
            sink.stage(&format!(
                "warp to time {t}: step {} (fraction {:.3e}, {} halvings)",
                r.info.step, r.info.fraction, r.info.halvings
            ));
            sink.step(&Step {
                number: row.step,
                time: row.time,
                deformed: raw,
                improved: better,
                initial_points,
                generation,
                ids,
            })?;
            rows.push(row);
            Ok(())
        };
        let result = warp::warp(
            &mut now.mesh,
            &now.part,
            &targets,
            &opts,
            &mut hook,
            &mut observer,
        );
        (rows, result)
    }

    /// The row of time `t` with what every time has.
    fn time_row(
        &self,
        t: usize,
        now: &Current<D>,
        quality: QualityStats,
        deformed: Option<QualityStats>,
        evolution_iterations: Option<usize>,
    ) -> TimeRow {
        let (scan, d) = (&self.scans[t], &self.segmented[t]);
        TimeRow {
            index: t,
            time: scan.time,
            file: scan.name.clone(),
            threshold: d.threshold,
            ventricles_segmented: image::mask_measure(&d.ventricles),
            ventricles_level_set: level_set_measure(&d.phi),
            evolution_iterations,
            carried_max_residual_voxels: None,
            carried_spacing_ratio: None,
            adapted: None,
            steps: 0,
            mesh_measure: now.mesh.measure(None),
            quality,
            deformed,
            truth: None,
            registration: d.registration.clone(),
            generation: now.generation,
            components: self.identities[t].rows(&now.boundary, &d.phi),
        }
    }
}

/// Times the default mesh size is halved when a mesh does not resolve the segmentation's
/// components (a neck thinner than the lattice pinches a part in two).
const RESOLVE_HALVINGS: u32 = 2;

/// The initial mesh, its boundary checked against the segmentation's components: a lattice
/// too coarse for a thin part splits or merges them. With the default size, the size is
/// halved (at most [`RESOLVE_HALVINGS`] times, said in the mesh's note) until the components
/// agree; a size the scenario set is kept, and the mismatch is said here, at the time at
/// fault, rather than as a change of topology at the next time.
pub(super) fn initial_mesh<const D: usize>(
    config: &TrackConfig,
    scan: &Scan<D>,
    t0: &Segmented,
    time: usize,
) -> Result<InitialMesh<D>>
where
    Dim<D>: Dimension<D> + Contour<D> + Mesher<D>,
{
    let n_seg = levelset::contour::<D>(&t0.domain, 0.0)?.components().1;
    let halvings = if config.mesh.size.is_some() {
        0
    } else {
        RESOLVE_HALVINGS
    };
    let voxel = levelset::min_spacing(&t0.domain);
    let mut config = config.clone();
    let mut k = 0;
    loop {
        let mut init =
            <Dim<D> as Mesher<D>>::initial_mesh(&config, t0).map_err(|e| e.in_file(&scan.name))?;
        let n_mesh = init.surface.components().1;
        if n_mesh == n_seg {
            if k > 0 {
                init.note += &format!(
                    "; the default size {voxel:.3} left a thin part unresolved, so it was \
                     halved {k} times"
                );
            }
            if let Some((target, limit)) = walls_target(&config, t0) {
                let (mesh, surface) = (&mut init.mesh, &mut init.surface);
                init.note += &match enclose::enclose(mesh, surface, &init.vertex_of, target, limit)
                {
                    Some(e) => format!("; {}", enclosed_note(&e, target)),
                    None => "; the ventricle walls were left on the level set: moving them \
                             out to the segmented measure inverts a cell"
                        .to_string(),
                };
            }
            return Ok(init);
        }
        if k == halvings {
            let e = TrackError::UnresolvedComponents {
                time,
                mesh: n_mesh,
                segmentation: n_seg,
            };
            return Err(Error::from(e).in_file(&scan.name));
        }
        k += 1;
        config.mesh.size = Some(voxel * 0.5f64.powi(k as i32));
    }
}

/// How far the ventricle walls may move to enclose the segmented measure, in voxels: the
/// chords of a one-voxel lattice lose a few hundredths of a voxel on a thin ventricle, and a
/// larger move would stand in for a part the mesh does not have.
const ENCLOSE_LIMIT: f64 = 0.2;

/// The segmented measure of `d` the ventricle walls are moved to enclose, and the largest
/// move, with `[boundary] level = "measure"`; `None` otherwise.
fn walls_target(config: &TrackConfig, d: &Segmented) -> Option<(f64, f64)> {
    (config.boundary.level == Level::Measure).then(|| {
        let limit = ENCLOSE_LIMIT * levelset::min_spacing(&d.phi);
        (image::mask_measure(&d.ventricles), limit)
    })
}

/// A line for the log: how far the walls moved to enclose `target`.
fn enclosed_note<const D: usize>(e: &enclose::Enclosing<D>, target: f64) -> String {
    format!(
        "ventricle walls moved out {:.4} so that the mesh encloses the segmented {target:.1} \
         (its chords enclosed {:.1}; now {:.1})",
        e.distance, e.measure[0], e.measure[1]
    )
}

/// The state at the first time: every prescribed vertex needs a surface point.
fn current<const D: usize>(init: InitialMesh<D>) -> Result<Current<D>>
where
    Dim<D>: Dimension<D>,
{
    let part = Partition::of_mesh(&init.mesh);
    let mut surface_of = vec![u32::MAX; init.mesh.n_points()];
    for (i, &v) in init.vertex_of.iter().enumerate() {
        surface_of[v as usize] = i as u32;
    }
    if let Some(&p) = part
        .prescribed
        .iter()
        .find(|&&p| surface_of[p as usize] == u32::MAX)
    {
        return Err(TrackError::PrescribedOffBoundary { vertex: p }.into());
    }
    Ok(Current {
        initial_points: init.mesh.points.clone(),
        ids: VertexIds::of_mesh_from(&init.mesh, &init.vertex_of, 0),
        edge_range: adapt::edge_range(&init.mesh),
        mesh: init.mesh,
        part,
        surface_of,
        vertex_of: init.vertex_of,
        generation: 0,
        boundary: init.surface,
        steps: 0,
    })
}

/// The table row of one accepted step.
fn step_row(
    step: usize,
    t: usize,
    time: f64,
    r: &StepRecord,
    improved: Option<ImproveReport>,
) -> StepRow {
    let imp = improved.unwrap_or_default();
    StepRow {
        step,
        time_index: t,
        time,
        fraction: r.info.fraction,
        halvings: r.info.halvings,
        inverted_full_step: r.info.inverted_full_step,
        solve_iterations: r.info.solve.iterations,
        deformed: r.before.clone(),
        improved: r.after.clone(),
        newton_iterations: imp.newton.as_ref().map_or(0, |n| n.iterations),
        objective_before: imp.newton.as_ref().map(|n| n.f_before),
        objective_after: imp.newton.as_ref().map(|n| n.f_after),
        pattern_search: imp.pattern_search.map(|p| (p.worst_before, p.worst_after)),
    }
}

/// How a time was reached, for [`Run::arrive`].
struct Arrival<'a, const D: usize> {
    /// The boundary at the previous time (point for point).
    previous: &'a Surface<D>,
    /// How far each boundary point moved.
    movement: &'a [f64],
    /// The carry's largest residual and spacing ratio (none after a remesh).
    carried: Option<(f64, f64)>,
    /// The boundary adaptation's splits and collapses, if it changed the mesh.
    adapted: Option<[usize; 2]>,
    /// Steps to this time.
    steps: usize,
    /// Quality of the last step straight out of FEMWARP.
    deformed: Option<QualityStats>,
}

/// Whether a carry failure is a topology event or a geometric limit of the carry, which a
/// remesh from the current level set resolves.
fn is_event(e: &BoundaryError) -> bool {
    match e {
        BoundaryError::AtCheckpoint { cause, .. } | BoundaryError::AtTime { cause, .. } => {
            is_event(cause)
        }
        _ => matches!(
            e,
            BoundaryError::ComponentCount { .. }
                | BoundaryError::PolylinesCross { .. }
                | BoundaryError::PolylineReversed
                | BoundaryError::TriangleFolded { .. }
                | BoundaryError::Spacing { .. }
                | BoundaryError::Residual { .. }
        ),
    }
}

/// How much shorter than the first mesh's shortest boundary edge (or longer than its longest)
/// an edge must get before the adaptation changes it, where that is beyond the spacing bounds.
const EDGE_SLACK: f64 = 1.5;

/// How far each point of `b` is from the same point of `a`.
fn distances<const D: usize>(a: &Surface<D>, b: &Surface<D>) -> Vec<f64> {
    (a.points.iter().zip(&b.points))
        .map(|(p, q)| (p - q).norm())
        .collect()
}

/// The step row of a remesh or a boundary adaptation (step number and time index
/// `[step, t]`): the new mesh as made and improved, no FEMWARP solve.
fn remesh_row(
    [step, t]: [usize; 2],
    time: f64,
    (made, improved): (QualityStats, QualityStats),
    imp: ImproveReport,
) -> StepRow {
    StepRow {
        step,
        time_index: t,
        time,
        fraction: 1.0,
        halvings: 0,
        inverted_full_step: 0,
        solve_iterations: 0,
        deformed: made,
        improved,
        newton_iterations: imp.newton.as_ref().map_or(0, |n| n.iterations),
        objective_before: imp.newton.as_ref().map(|n| n.f_before),
        objective_after: imp.newton.as_ref().map(|n| n.f_after),
        pattern_search: imp.pattern_search.map(|p| (p.worst_before, p.worst_after)),
    }
}

/// The error of time `t` (scan `scan`): bad input names the scan and the time (exit 2);
/// anything else is a failure at run time there (exit 1).
pub(super) fn at_time(e: Error, t: usize, scan: &str) -> Error {
    if already_at_time(&e) {
        e
    } else if e.is_bad_input() {
        let e = TrackError::AtTime {
            time: t,
            source: Box::new(e),
        };
        Error::from(e).in_file(scan)
    } else {
        failed_at(e, t, scan)
    }
}

/// Whether `e` already names its time (and scan): an error from a step inside the time's own
/// handling, which is not wrapped twice.
fn already_at_time(e: &Error) -> bool {
    let track = match e {
        Error::InFile { source, .. } => source.as_ref(),
        e => e,
    };
    matches!(
        track,
        Error::Track(TrackError::AtTime { .. } | TrackError::FailedAtTime { .. })
    )
}

/// A failure at run time at time `t`.
fn failed_at(e: Error, t: usize, scan: &str) -> Error {
    TrackError::FailedAtTime {
        time: t,
        scan: scan.to_string(),
        source: Box::new(e),
    }
    .into()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An error already placed at its time (a remesh inside the time's handling) is not placed
    /// again: the message names the scan and the time once, bad input or failure alike.
    #[test]
    fn an_error_is_placed_at_its_time_once() {
        let causes = || [TrackError::EmptySegmentation, TrackError::TruthEmpty];
        for (a, b) in causes().into_iter().zip(causes()) {
            let once = at_time(Error::from(a), 1, "scan_t1.png").to_string();
            let twice = at_time(at_time(Error::from(b), 1, "scan_t1.png"), 1, "scan_t1.png");
            let text = twice.to_string();
            assert_eq!(text, once);
            assert_eq!(text.matches("scan_t1.png").count(), 1, "{text}");
            assert_eq!(text.matches("time 1").count(), 1, "{text}");
        }
        let failed = || Error::Failed("halvings exhausted".into());
        let once = at_time(failed(), 2, "s.png").to_string();
        let twice = at_time(at_time(failed(), 2, "s.png"), 2, "s.png");
        assert_eq!(twice.to_string(), once);
        assert_eq!(twice.exit_code(), 1);
    }
}
