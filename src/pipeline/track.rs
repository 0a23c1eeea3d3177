//! Algorithm 1 in memory: scans in; meshes, boundaries, statistics and events out, through a
//! [`Sink`]. No file name is known here: the output folder is one sink among others.
//!
//! Data flow: scans -> (registration) -> denoise and segment -> level sets -> initial mesh of
//! the first time -> its boundary vertices carried to every later zero level set (one-to-one
//! correspondence) -> FEMWARP with the step control to each later time, the improvement after
//! every accepted step.

use std::cell::RefCell;

use super::initial::{InitialMesh, Mesher};
use super::scan::{level_set_measure, segment_all};
use super::sink::{Reached, Sink, Start, Step};
use super::truth::truth_distance;
use super::{Scan, Segmented, TrackConfig, TrackError};
use crate::boundary::{self, Carried, CarryParams};
use crate::geometry::{Dim, Dimension, Mesh, Point, Surface};
use crate::image;
use crate::io::record::{Record, StepRow, TimeRow};
use crate::levelset::{self, Contour};
use crate::quality::{ImproveReport, QualityStats, StepRecord};
use crate::warp::{self, Partition, StepInfo, WarpOptions};
use crate::{Error, Result};

/// What a tracking run made: the mesh and the tracked boundary at every scan time, and the
/// record of the run (times, steps, quality).
#[derive(Debug, Clone)]
pub struct Tracking<const D: usize> {
    /// The mesh at each scan time (the first is the initial mesh).
    pub meshes: Vec<Mesh<D>>,
    /// The tracked boundary at each scan time: the same points in the same order.
    pub boundaries: Vec<Surface<D>>,
    /// The times, the steps and their quality.
    pub record: Record,
}

/// Tracks the ventricles through `scans` (Algorithm 1): everything the run makes goes to
/// `sink` as it is made, so a run that fails part way has handed over what it completed; the
/// record then says why it stopped (and the error is returned).
pub fn track<const D: usize>(
    scans: &[Scan<D>],
    config: &TrackConfig,
    sink: &mut dyn Sink<D>,
) -> Result<Tracking<D>>
where
    Dim<D>: Dimension<D> + Contour<D> + Mesher<D>,
{
    check_scans(scans)?;
    let segmented = segment_all(scans, config, sink)?;
    sink.scans(scans, &segmented)?;
    let mut run = Run {
        scans,
        segmented: &segmented,
        config,
        record: Record {
            name: String::new(),
            description: String::new(),
            dim: D,
            initial_mesh: String::new(),
            initial: None,
            times: Vec::new(),
            steps: Vec::new(),
            failure: None,
        },
        meshes: Vec::new(),
        boundaries: Vec::new(),
    };
    let result = run.all_times(sink);
    if let Err(e) = &result {
        run.record.failure = Some(e.to_string());
        sink.note(&format!("failed: {e}"));
    }
    sink.finish(&run.record)?;
    result?;
    Ok(Tracking {
        meshes: run.meshes,
        boundaries: run.boundaries,
        record: run.record,
    })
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
}

/// What is carried from one time to the next.
struct Current<const D: usize> {
    mesh: Mesh<D>,
    part: Partition,
    /// The surface point of every prescribed mesh vertex.
    surface_of: Vec<u32>,
    initial_points: Vec<Point<D>>,
    boundary: Surface<D>,
    steps: usize,
}

impl<const D: usize> Run<'_, D>
where
    Dim<D>: Dimension<D> + Contour<D> + Mesher<D>,
{
    fn all_times(&mut self, sink: &mut dyn Sink<D>) -> Result<()> {
        let mut now = self.start(sink)?;
        for t in 1..self.scans.len() {
            self.reach(t, &mut now, sink)?;
        }
        Ok(())
    }

    /// The initial mesh of the first time, checked against the segmentation.
    fn start(&mut self, sink: &mut dyn Sink<D>) -> Result<Current<D>> {
        sink.stage("initial mesh");
        let (scan, t0) = (&self.scans[0], &self.segmented[0]);
        let init = initial_mesh::<D>(self.config, scan, t0)?;
        sink.note(&init.note);
        self.record.initial_mesh = init.note.clone();
        let stats = QualityStats::of(&init.mesh);
        self.record.initial = Some(stats.clone());
        let now = current(init)?;
        sink.initial(&Start {
            time: scan.time,
            mesh: &now.mesh,
            boundary: &now.boundary,
        })?;
        let truth = match &scan.truth {
            Some(m) => truth_distance(&now.boundary, t0, m)?,
            None => None,
        };
        self.record.times.push(TimeRow {
            truth,
            ..self.time_row(0, &now.mesh, stats, None, None)
        });
        self.meshes.push(now.mesh.clone());
        self.boundaries.push(now.boundary.clone());
        sink.record(&self.record)?;
        Ok(now)
    }

    /// Carries the boundary to time `t` and warps the mesh there.
    fn reach(&mut self, t: usize, now: &mut Current<D>, sink: &mut dyn Sink<D>) -> Result<()> {
        let (scan, d) = (&self.scans[t], &self.segmented[t]);
        sink.stage(&format!("correspondence to time {t}"));
        let c = self.carry(t, &now.boundary)?;
        sink.note(&format!(
            "time {t}: {} boundary vertices carried, largest residual {:.4} voxels, spacing \
             ratio {:.3}, largest movement {:.3}",
            c.surface.points.len(),
            c.max_residual,
            c.spacing_ratio,
            c.movement.iter().copied().fold(0.0, f64::max)
        ));
        sink.stage(&format!("warp to time {t}"));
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
        result.map_err(|e| failed_at(e, t, &scan.name))?;
        let stats = QualityStats::of(&now.mesh);
        sink.note(&format!(
            "time {t}: reached in {n_rows} steps; inverse mean ratio {}",
            stats.table_row()
        ));
        sink.time(&Reached {
            index: t,
            time: scan.time,
            mesh: &now.mesh,
            initial_points: &now.initial_points,
            boundary: &c.surface,
            previous: &now.boundary,
            movement: &c.movement,
        })?;
        let truth = match &scan.truth {
            Some(m) => truth_distance(&c.surface, d, m)?,
            None => None,
        };
        self.record.times.push(TimeRow {
            carried_max_residual_voxels: Some(c.max_residual),
            carried_spacing_ratio: Some(c.spacing_ratio),
            steps: n_rows,
            truth,
            ..self.time_row(
                t,
                &now.mesh,
                stats,
                last_deformed,
                d.evolution.map(|e| e.iterations),
            )
        });
        sink.record(&self.record)?;
        self.meshes.push(now.mesh.clone());
        self.boundaries.push(c.surface.clone());
        now.boundary = c.surface;
        Ok(())
    }

    /// The boundary of the previous time carried to the zero level set of time `t`.
    fn carry(&self, t: usize, from: &Surface<D>) -> Result<Carried<D>> {
        let b = &self.config.boundary;
        let params = CarryParams {
            tolerance: b.tolerance,
            max_spacing_ratio: b.max_spacing_ratio,
            ..CarryParams::default()
        };
        // A changed topology is a property of the scan (bad input, exit 2); a carry that fails
        // its checks is a failure at run time (exit 1). Either way the earlier times are kept.
        let path: Vec<&image::Volume> = self.segmented[t].fronts.iter().collect();
        let start = &self.segmented[t - 1].domain;
        boundary::follow(from, start, &path, &params).map_err(|e| {
            if e.is_bad_input() {
                let e = TrackError::AtTime {
                    time: t,
                    source: Box::new(e),
                };
                Error::from(e).in_file(&self.scans[t].name)
            } else {
                failed_at(e, t, &self.scans[t].name)
            }
        })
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
            *improved.borrow_mut() = Some(improver.improve(mesh)?);
            Ok(())
        };
        let mut rows: Vec<StepRow> = Vec::new();
        let first = now.steps;
        let initial_points = &now.initial_points;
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
        mesh: &Mesh<D>,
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
            steps: 0,
            mesh_measure: mesh.measure(None),
            quality,
            deformed,
            truth: None,
            registration: d.registration.clone(),
        }
    }
}

/// The initial mesh, its boundary checked against the segmentation's components: a lattice
/// too coarse for a thin part splits or merges them, which is said here, at the time at
/// fault, rather than as a change of topology at the next time.
fn initial_mesh<const D: usize>(
    config: &TrackConfig,
    scan: &Scan<D>,
    t0: &Segmented,
) -> Result<InitialMesh<D>>
where
    Dim<D>: Dimension<D> + Contour<D> + Mesher<D>,
{
    let init =
        <Dim<D> as Mesher<D>>::initial_mesh(config, t0).map_err(|e| e.in_file(&scan.name))?;
    let n_mesh = init.surface.components().1;
    let n_seg = levelset::contour::<D>(&t0.domain, 0.0)?.components().1;
    if n_mesh != n_seg {
        let e = TrackError::UnresolvedComponents {
            mesh: n_mesh,
            segmentation: n_seg,
        };
        return Err(Error::from(e).in_file(&scan.name));
    }
    Ok(init)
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
        mesh: init.mesh,
        part,
        surface_of,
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

/// A failure at run time at time `t`.
fn failed_at(e: Error, t: usize, scan: &str) -> Error {
    TrackError::FailedAtTime {
        time: t,
        scan: scan.to_string(),
        source: Box::new(e),
    }
    .into()
}
