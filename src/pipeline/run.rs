//! The run of a scenario: Algorithm 1 end to end over every time point, in 2D or 3D through one
//! code path. Only the initial mesh and the 2D-only figures differ by dimension ([`Stages`]).
//!
//! Data flow: scans -> (registration) -> denoise and segment -> level sets (constant-speed
//! evolution toward each later segmentation, Simulation 3, or the segmentation itself) ->
//! domain level set `max(outer, -ventricles)` -> initial mesh of the first time -> its boundary
//! vertices carried to every later zero level set (one-to-one correspondence) -> FEMWARP with
//! the step control to each later time, the improvement after every accepted step -> files.
//!
//! Output folder (written as the run goes, every file atomically, so a run that fails part way
//! keeps the times it finished): `series.pvd` (improved steps, real times), `deformed.pvd`
//! (FEMWARP alone), `times.pvd` (the mesh at each scan time), `steps/*.vtu`, `scans.pvd` with
//! `scans/scan_T.vti` (image, masks, level sets), `boundary_T.vtp`, `quality.csv`,
//! `quality.json`, `report.md`, `log.txt` and `figures/*.png`.

use std::cell::RefCell;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use super::{BoundaryMethod, Outer, Scan, Scenario};
use crate::boundary::{self, CarryParams};
use crate::geometry::{Dim, Dimension, Mesh, Point, Surface};
use crate::image::{self, Connectivity, SegmentParams, Side, Volume};
use crate::io::{self, Fields, VtiArray};
use crate::levelset::{self, Contour, EvolveParams, GridMap};
use crate::meshing::{self, GridLevelSet, RegionMode, StuffingOptions, TriangulateOptions};
use crate::quality::{cell_qualities, QualityStats};
use crate::warp::{self, Partition, StepInfo, WarpOptions};
use crate::{Error, Result};

/// How a run behaves.
#[derive(Debug, Clone, Copy, Default)]
pub struct RunOptions {
    /// Replace an existing output folder.
    pub force: bool,
    /// No progress output (the log file is still written).
    pub quiet: bool,
}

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

/// One scan after registration, segmentation and level sets.
struct TimeData {
    scan: Scan,
    image: Volume,
    ventricles: Volume,
    outer: Volume,
    /// Level set of the ventricles (ventrack sign, `< 0` inside).
    phi: Volume,
    /// Level set of the outer boundary.
    psi: Volume,
    /// Level set of the meshed domain: its zero set is every boundary and interface.
    domain: Volume,
    threshold: f64,
    evolution: Option<(usize, usize, usize)>,
    registration: Option<String>,
}

/// The run's log: `log.txt` in the output folder, and the progress line unless quiet.
struct Log {
    file: std::fs::File,
    bar: ProgressBar,
    quiet: bool,
}

impl Log {
    fn new(out: &Path, quiet: bool) -> Result<Self> {
        let path = out.join("log.txt");
        let file = std::fs::File::create(&path).map_err(|e| Error::io(&path, e))?;
        let bar = if quiet {
            ProgressBar::hidden()
        } else {
            let b = ProgressBar::new_spinner();
            b.set_style(
                ProgressStyle::with_template("{spinner} [{elapsed_precise}] {msg}")
                    .unwrap_or_else(|_| ProgressStyle::default_spinner()),
            );
            b.enable_steady_tick(std::time::Duration::from_millis(200));
            b
        };
        Ok(Log { file, bar, quiet })
    }

    /// A decision or result: to the log file and above the progress line.
    fn line(&mut self, msg: impl AsRef<str>) {
        let msg = msg.as_ref();
        // The log is a record for the user; a failed write must not stop the run.
        let _ = writeln!(self.file, "{msg}");
        if self.quiet {
            return;
        }
        if self.bar.is_hidden() {
            // Not a terminal (a pipe or a log file): plain lines.
            eprintln!("{msg}");
        } else {
            self.bar.println(msg);
        }
    }

    /// The stage shown on the progress line.
    fn stage(&self, msg: impl Into<String>) {
        self.bar.set_message(msg.into());
    }
}

impl Drop for Log {
    fn drop(&mut self) {
        self.bar.finish_and_clear();
    }
}

/// One accepted FEMWARP step, as written to `quality.csv` and `quality.json`.
#[derive(Debug, Clone, Serialize)]
struct StepRow {
    step: usize,
    time_index: usize,
    time: f64,
    fraction: f64,
    halvings: u32,
    inverted_full_step: usize,
    solve_iterations: usize,
    deformed: QualityStats,
    improved: QualityStats,
    newton_iterations: usize,
    objective_before: Option<f64>,
    objective_after: Option<f64>,
    pattern_search: Option<(f64, f64)>,
}

/// What the hook did at one step: Newton iterations, objective before and after, the pattern
/// search's worst q before and after.
type StepImprovement = (usize, Option<f64>, Option<f64>, Option<(f64, f64)>);

/// One scan time, as written to `quality.json` and `report.md`.
#[derive(Debug, Clone, Serialize)]
struct TimeRow {
    index: usize,
    time: f64,
    file: String,
    threshold: f64,
    ventricles_segmented: f64,
    ventricles_level_set: f64,
    evolution_iterations: Option<usize>,
    carried_max_residual_voxels: Option<f64>,
    carried_spacing_ratio: Option<f64>,
    steps: usize,
    mesh_measure: f64,
    quality: QualityStats,
    deformed: Option<QualityStats>,
    truth: Option<TruthDistance>,
    registration: Option<String>,
}

/// Everything `report.md` and `quality.json` show.
#[derive(Debug, Clone, Serialize)]
struct Record {
    name: String,
    description: String,
    dim: usize,
    initial_mesh: String,
    initial: Option<QualityStats>,
    times: Vec<TimeRow>,
    steps: Vec<StepRow>,
    failure: Option<String>,
}

/// The parts of the run that depend on the dimension.
pub trait Stages<const D: usize>
where
    Dim<D>: Dimension<D>,
{
    /// The initial mesh of the first time, the boundary surface whose points are carried to
    /// the later times, the mesh vertex of every surface point, and a line for the log.
    fn initial_mesh(
        s: &Scenario,
        t0: &TimeDataRef<'_>,
    ) -> Result<(Mesh<D>, Surface<D>, Vec<u32>, String)>;

    /// Figures only one dimension can draw (the mesh pictures in 2D).
    fn mesh_figure(path: &Path, title: &str, mesh: &Mesh<D>) -> Result<()>;
}

/// What [`Stages::initial_mesh`] sees of the first time.
pub struct TimeDataRef<'a> {
    /// Ventricle level set.
    pub phi: &'a Volume,
    /// Outer boundary level set.
    pub psi: &'a Volume,
    /// Domain level set (`max(psi, -phi)`).
    pub domain: &'a Volume,
}

impl Stages<2> for Dim<2> {
    fn initial_mesh(
        s: &Scenario,
        t0: &TimeDataRef<'_>,
    ) -> Result<(Mesh<2>, Surface<2>, Vec<u32>, String)> {
        let outer = boundary::resample(
            &levelset::contour::<2>(t0.psi, 0.0)?,
            s.boundary.brain_vertices,
        )?;
        let vent = boundary::resample(&levelset::contour::<2>(t0.phi, 0.0)?, s.boundary.vertices)?;
        let mut loops = boundary::loops_of(&outer)?;
        loops.extend(boundary::loops_of(&vent)?);
        // Outer boundaries counter-clockwise, ventricles (holes) clockwise.
        let surface = meshing::Domain::orient_loops(&Surface::from_loops(&loops)?)?;
        let opts = TriangulateOptions {
            min_angle: s.mesh.min_angle,
            max_area: s.mesh.size.map(TriangulateOptions::area_for_size),
            grade: s.mesh.grade(2),
            regions: s.mesh.regions,
            ..TriangulateOptions::default()
        };
        let r = meshing::triangulate(&surface, &opts)?;
        let ids: Vec<u32> = (0..r.input_points as u32).collect();
        let note = format!(
            "initial mesh (constrained Delaunay, min angle {}, size {:.3}): {} vertices, {} \
             triangles; {} cells below the minimum angle (forced by the input), {} cells with \
             only prescribed vertices",
            s.mesh.min_angle,
            r.size,
            r.mesh.n_points(),
            r.mesh.n_cells(),
            r.small_angles.len(),
            r.all_prescribed.len()
        );
        Ok((r.mesh, surface, ids, note))
    }

    fn mesh_figure(path: &Path, title: &str, mesh: &Mesh<2>) -> Result<()> {
        let q: Vec<f64> = cell_qualities(mesh).iter().map(|c| c.q).collect();
        crate::report::mesh_figure(path, title, mesh, &q)
    }
}

impl Stages<3> for Dim<3> {
    fn initial_mesh(
        s: &Scenario,
        t0: &TimeDataRef<'_>,
    ) -> Result<(Mesh<3>, Surface<3>, Vec<u32>, String)> {
        let h = s
            .mesh
            .size
            .unwrap_or_else(|| 2.0 * levelset::min_spacing(t0.domain));
        let opts = StuffingOptions {
            size: h,
            split_prescribed: true,
            grade: s.mesh.grade(3),
            ..StuffingOptions::default()
        };
        let mesh = match s.mesh.regions {
            RegionMode::Holes => meshing::stuff(&GridLevelSet::new(t0.domain)?, &opts)?,
            RegionMode::Csf => {
                let outer = GridLevelSet::new(t0.psi)?;
                if let Some((x, n)) = meshing::region_reaches_outside(&outer, t0.phi) {
                    return Err(Error::bad_file(
                        &s.scans[0].file,
                        format!(
                            "time 0: the ventricles reach the outside of the brain mask ({n} \
                             voxel faces, one near ({:.3}, {:.3}, {:.3})): a CSF region must \
                             be enclosed by tissue; in a crop, bound the domain by a box \
                             ([boundary] outer = \"box\"), or mesh the ventricles as holes \
                             ([mesh] regions = \"holes\")",
                            x.x, x.y, x.z
                        ),
                    ));
                }
                let inner = GridLevelSet::new(t0.phi)?;
                meshing::stuff_regions(&outer, &inner, &opts)?
            }
        };
        let (surface, ids) = boundary::mesh_boundary(&mesh)?;
        let note = format!(
            "initial mesh (isosurface stuffing, lattice {h:.3}): {} vertices, {} tetrahedra, {} \
             boundary and interface vertices",
            mesh.n_points(),
            mesh.n_cells(),
            ids.len()
        );
        Ok((mesh, surface, ids, note))
    }

    fn mesh_figure(_: &Path, _: &str, _: &Mesh<3>) -> Result<()> {
        // A 3D mesh is looked at in ParaView; no picture is drawn.
        Ok(())
    }
}

/// Runs a scenario (see the module notes for what is written where).
pub fn run(s: &Scenario, opts: &RunOptions) -> Result<RunSummary> {
    // Every input is read and checked before the output folder is touched.
    let mut volumes = Vec::with_capacity(s.scans.len());
    for scan in &s.scans {
        let ro = image::ReadOptions {
            spacing: scan.spacing.as_ref().map(|v| {
                [
                    v.first().copied().unwrap_or(1.0),
                    v.get(1).copied().unwrap_or(1.0),
                    v.get(2).copied().unwrap_or(1.0),
                ]
            }),
        };
        let v = image::read_volume(&scan.file, &ro)?;
        if let Some(first) = volumes.first() {
            let first: &Volume = first;
            if first.dims != v.dims {
                return Err(Error::bad_file(
                    &scan.file,
                    format!(
                        "size {:?} differs from the first scan's {:?}",
                        v.dims, first.dims
                    ),
                ));
            }
        }
        volumes.push(v);
    }
    for scan in &s.scans {
        if let Some(t) = &scan.truth {
            if !t.exists() {
                return Err(Error::bad_file(t, "the truth mask does not exist"));
            }
        }
    }
    let out = &s.output;
    if out.exists() && !opts.force {
        return Err(Error::BadInput(format!(
            "{}: the output folder exists; pass --force to replace it",
            out.display()
        )));
    }
    for sub in ["", "steps", "scans", "figures"] {
        let d = out.join(sub);
        std::fs::create_dir_all(&d).map_err(|e| Error::io(&d, e))?;
    }
    let mut log = Log::new(out, opts.quiet)?;
    log.line(format!(
        "ventrack run '{}': {} scans, {}D",
        s.name,
        s.scans.len(),
        if volumes[0].is_2d() { 2 } else { 3 }
    ));
    let times = prepare(s, volumes, &mut log)?;
    write_scans(out, &times)?;
    if times[0].image.is_2d() {
        run_d::<2>(s, &times, &mut log)
    } else {
        run_d::<3>(s, &times, &mut log)
    }
}

/// A box mask inset `margin` voxels from the border of `like`.
fn box_mask(like: &Volume, margin: usize) -> Result<Volume> {
    let [nx, ny, nz] = like.dims;
    let mz = if nz > 1 { margin } else { 0 };
    if nx <= 2 * margin + 2 || ny <= 2 * margin + 2 || (nz > 1 && nz <= 2 * margin + 2) {
        return Err(Error::BadInput(format!(
            "boundary.box_margin {margin} leaves no box inside a {nx}x{ny}x{nz} image"
        )));
    }
    let mut m = like.with_data(vec![0.0; like.len()]);
    for k in mz..nz - mz {
        for j in margin..ny - margin {
            for i in margin..nx - margin {
                m.set(i, j, k, 1.0);
            }
        }
    }
    Ok(m)
}

/// Registration, denoising, segmentation and level sets of every scan.
fn prepare(s: &Scenario, volumes: Vec<Volume>, log: &mut Log) -> Result<Vec<TimeData>> {
    let mut out: Vec<TimeData> = Vec::with_capacity(volumes.len());
    let fixed = volumes[0].clone();
    for (t, (scan, mut img)) in s.scans.iter().zip(volumes).enumerate() {
        let file = &scan.file;
        let mut registration = None;
        if s.registration && t > 0 {
            log.stage(format!("registering {}", file.display()));
            let r = image::register(&fixed, &img, &image::RegisterParams::default())
                .map_err(|e| e.in_file(file))?;
            let note = format!(
                "rotation {:.3} deg, mean squared difference {:.4} -> {:.4}",
                r.transform.angle_deg(),
                r.mse_before,
                r.mse_after
            );
            log.line(format!("time {t}: registered to the first scan: {note}"));
            img = image::resample(&img, &fixed, &r.transform, 0.0);
            registration = Some(note);
        }
        log.stage(format!("segmenting {}", file.display()));
        let params = SegmentParams {
            filter: scan.filter,
            threshold: scan.threshold,
            side: if scan.above { Side::Above } else { Side::Below },
            connectivity: Connectivity::Face,
            seeds: scan
                .seeds
                .iter()
                .map(|v| {
                    [
                        v.first().copied().unwrap_or(0),
                        v.get(1).copied().unwrap_or(0),
                        v.get(2).copied().unwrap_or(0),
                    ]
                })
                .collect(),
            keep: scan.keep,
        };
        let (ventricles, threshold) =
            image::segment_ventricles(&img, &params).map_err(|e| e.in_file(file))?;
        let outer = match s.boundary.outer {
            Outer::Brain if s.boundary.track_brain || t == 0 => {
                let bt = match scan.brain_threshold {
                    Some(b) => b,
                    None => image::otsu(&img).map_err(|e| e.in_file(file))?,
                };
                image::brain_mask(&img, bt, Side::Above, Some(1)).map_err(|e| e.in_file(file))?
            }
            Outer::Brain => out[0].outer.clone(),
            Outer::Box => box_mask(&img, s.boundary.box_margin).map_err(|e| e.in_file(file))?,
        };
        let seg_phi = levelset::signed_distance(&ventricles)
            .ok_or_else(|| Error::bad_file(file, "the ventricle segmentation is empty"))?;
        let psi = levelset::signed_distance(&outer)
            .ok_or_else(|| Error::bad_file(file, "the outer (brain) mask is empty or full"))?;
        let (phi, evolution) = match (s.boundary.method, out.last()) {
            (BoundaryMethod::LevelSet, Some(prev)) => {
                log.stage(format!("constant-speed evolution to {}", file.display()));
                let ev = EvolveParams {
                    patience: s.boundary.patience,
                    ..EvolveParams::default()
                };
                let r = levelset::evolve_to_target(&prev.phi, &seg_phi, &ev)
                    .map_err(|e| e.in_file(file))?;
                let first = r.history.first().copied().unwrap_or(0);
                let best = r.history.get(r.iterations).copied().unwrap_or(first);
                log.line(format!(
                    "time {t}: constant-speed evolution from time {}: {} iterations, symmetric \
                     difference {first} -> {best} voxels",
                    t - 1,
                    r.iterations
                ));
                (r.phi, Some((r.iterations, first, best)))
            }
            _ => (seg_phi, None),
        };
        let domain = psi.with_data(
            psi.data
                .iter()
                .zip(&phi.data)
                .map(|(&a, &b)| a.max(-b))
                .collect(),
        );
        log.line(format!(
            "time {t} ({}, t = {}): threshold {threshold:.2}, ventricles {:.1} (segmented), \
             outer {:.1}",
            file.display(),
            scan.time,
            image::mask_measure(&ventricles),
            image::mask_measure(&outer)
        ));
        out.push(TimeData {
            scan: scan.clone(),
            image: img,
            ventricles,
            outer,
            phi,
            psi,
            domain,
            threshold,
            evolution,
            registration,
        });
    }
    Ok(out)
}

/// The images, masks and level sets of every time as `.vti`, with `scans.pvd`.
fn write_scans(out: &Path, times: &[TimeData]) -> Result<()> {
    let mut series = Vec::new();
    for (t, d) in times.iter().enumerate() {
        let name = format!("scans/scan_{t:03}.vti");
        image::write_vti_arrays(
            &out.join(&name),
            &d.image,
            &[
                VtiArray {
                    name: "image",
                    components: 1,
                    values: &d.image.data,
                },
                VtiArray {
                    name: "ventricles",
                    components: 1,
                    values: &d.ventricles.data,
                },
                VtiArray {
                    name: "outer",
                    components: 1,
                    values: &d.outer.data,
                },
                VtiArray {
                    name: "level_set",
                    components: 1,
                    values: &d.phi.data,
                },
                VtiArray {
                    name: "domain_level_set",
                    components: 1,
                    values: &d.domain.data,
                },
            ],
        )?;
        series.push((d.scan.time, name));
    }
    io::write_pvd(&out.join("scans.pvd"), &series)
}

/// Point and cell arrays of one step: displacement from the initial mesh, quality.
fn step_fields<const D: usize>(mesh: &Mesh<D>, initial: &[Point<D>], time: f64) -> Fields
where
    Dim<D>: Dimension<D>,
{
    let mut disp = Vec::with_capacity(3 * mesh.n_points());
    for (p, q) in mesh.points.iter().zip(initial) {
        for c in 0..3 {
            disp.push(if c < D { p[c] - q[c] } else { 0.0 });
        }
    }
    let q = cell_qualities(mesh);
    Fields::default()
        .point("displacement", disp, 3)
        .cell("inverse_mean_ratio", q.iter().map(|c| c.q).collect(), 1)
        .cell(
            "inverted",
            q.iter().map(|c| f64::from(u8::from(c.inverted))).collect(),
            1,
        )
        .at_time(time)
}

/// The tracked ventricle boundary against the true one.
#[derive(Debug, Clone, Copy, Serialize)]
struct TruthDistance {
    /// Mean distance of the tracked ventricle vertices to the true boundary (mm).
    mean_mm: f64,
    /// Hausdorff distance (mm): the larger of the farthest tracked vertex from the true
    /// boundary and the farthest true-boundary point from the tracked vertices.
    hausdorff_mm: f64,
    /// The same in pixels (voxels) of the smallest spacing.
    mean_px: f64,
    /// Hausdorff distance in pixels.
    hausdorff_px: f64,
}

/// Distances between the ventricle points of `s` (those nearer the ventricles than the outer
/// boundary) and the zero level set of the signed distance of the `truth` mask.
fn truth_distance<const D: usize>(
    s: &Surface<D>,
    d: &TimeData,
    truth: &Path,
) -> Result<Option<TruthDistance>>
where
    Dim<D>: Dimension<D> + Contour<D>,
{
    let opts = image::ReadOptions {
        spacing: Some([d.image.spacing[0], d.image.spacing[1], d.image.spacing[2]]),
    };
    let m = image::read_volume(truth, &opts)?;
    if m.dims != d.image.dims {
        return Err(Error::bad_file(
            truth,
            format!(
                "size {:?} differs from the scan's {:?}",
                m.dims, d.image.dims
            ),
        ));
    }
    let m = m.with_data(
        m.data
            .iter()
            .map(|&v| f32::from(u8::from(v > 0.0)))
            .collect(),
    );
    let Some(sd) = levelset::signed_distance(&m) else {
        return Err(Error::bad_file(truth, "the truth mask is empty or full"));
    };
    let (Some(map), Some(map_d)) = (GridMap::<D>::of(&sd), GridMap::<D>::of(&d.phi)) else {
        return Ok(None);
    };
    let is_ventricle = |p: &Point<D>| {
        let (phi, _) = levelset::sample(&d.phi, &map_d, p);
        let (psi, _) = levelset::sample(&d.psi, &map_d, p);
        phi.abs() <= psi.abs()
    };
    let tracked: Vec<Point<D>> = s
        .points
        .iter()
        .filter(|p| is_ventricle(p))
        .copied()
        .collect();
    // The tracked boundary between its vertices too: points on every ventricle facet at
    // barycentric weights of denominator 4, for the distance from the true boundary.
    let mut on_facets: Vec<Point<D>> = Vec::new();
    for f in s.facets.chunks_exact(D) {
        let v: Vec<Point<D>> = f.iter().map(|&i| s.points[i as usize]).collect();
        if !v.iter().all(is_ventricle) {
            continue;
        }
        for a in 0..=4usize {
            for b in 0..=(4 - a) {
                let c = 4 - a - b;
                if D == 2 && c != 0 {
                    continue;
                }
                let mut p = v[0] * (a as f64 / 4.0) + v[1] * (b as f64 / 4.0);
                if D == 3 {
                    p += v[2] * (c as f64 / 4.0);
                }
                on_facets.push(p);
            }
        }
    }
    if tracked.is_empty() {
        return Ok(None);
    }
    let (mut far, mut sum) = (0.0f64, 0.0);
    for p in &tracked {
        let v = levelset::sample(&sd, &map, p).0.abs();
        far = far.max(v);
        sum += v;
    }
    let true_boundary = levelset::contour::<D>(&sd, 0.0).map_err(|e| e.in_file(truth))?;
    use rayon::prelude::*;
    let back = true_boundary
        .points
        .par_iter()
        .map(|q| {
            on_facets
                .iter()
                .chain(&tracked)
                .map(|p| (p - q).norm())
                .fold(f64::INFINITY, f64::min)
        })
        .reduce(|| 0.0, f64::max);
    let h = levelset::min_spacing(&sd);
    let mean = sum / tracked.len() as f64;
    let haus = far.max(back);
    Ok(Some(TruthDistance {
        mean_mm: mean,
        hausdorff_mm: haus,
        mean_px: mean / h,
        hausdorff_px: haus / h,
    }))
}

fn run_d<const D: usize>(s: &Scenario, times: &[TimeData], log: &mut Log) -> Result<RunSummary>
where
    Dim<D>: Dimension<D> + Contour<D> + Stages<D>,
{
    let out = &s.output;
    let mut rec = Record {
        name: s.name.clone(),
        description: s.description.clone(),
        dim: D,
        initial_mesh: String::new(),
        initial: None,
        times: Vec::new(),
        steps: Vec::new(),
        failure: None,
    };
    let result = run_times::<D>(s, times, log, &mut rec);
    if let Err(e) = &result {
        rec.failure = Some(e.to_string());
        log.line(format!("failed: {e}"));
    }
    // The report of whatever was done, also after a failure.
    write_record(out, &rec)?;
    let (steps, last) = result?;
    log.line(format!(
        "done: {} steps; open {} in ParaView, read {}",
        steps,
        out.join("series.pvd").display(),
        out.join("report.md").display()
    ));
    Ok(RunSummary {
        out: out.clone(),
        dim: D,
        steps,
        initial: rec.initial.clone().unwrap_or_else(|| last.clone()),
        last,
    })
}

/// The per-time loop; fills `rec` as it goes so that a failure keeps what was done.
fn run_times<const D: usize>(
    s: &Scenario,
    times: &[TimeData],
    log: &mut Log,
    rec: &mut Record,
) -> Result<(usize, QualityStats)>
where
    Dim<D>: Dimension<D> + Contour<D> + Stages<D>,
{
    let out = &s.output;
    log.stage("initial mesh");
    let t0 = &times[0];
    let (mut mesh, surface, ids, note) = <Dim<D> as Stages<D>>::initial_mesh(
        s,
        &TimeDataRef {
            phi: &t0.phi,
            psi: &t0.psi,
            domain: &t0.domain,
        },
    )?;
    log.line(&note);
    rec.initial_mesh = note;
    // The correspondence needs the mesh's boundary to have the segmentation's components; a
    // lattice too coarse for a thin part splits or merges them. Said here, at the time at
    // fault, rather than as a change of topology at the next time.
    let (n_mesh, n_seg) = (
        surface.components().1,
        levelset::contour::<D>(&t0.domain, 0.0)?.components().1,
    );
    if n_mesh != n_seg {
        return Err(Error::bad_file(
            &t0.scan.file,
            format!(
                "time 0: the initial mesh's boundary has {n_mesh} components but the \
                 segmentation's has {n_seg}: the mesh does not resolve the thin parts of the \
                 segmentation; use a smaller [mesh] size"
            ),
        ));
    }
    let initial_stats = QualityStats::of(&mesh);
    rec.initial = Some(initial_stats.clone());
    let part = Partition::of_mesh(&mesh);
    // Surface point i is mesh vertex ids[i]; every prescribed vertex needs one.
    let mut surface_of = vec![u32::MAX; mesh.n_points()];
    for (i, &v) in ids.iter().enumerate() {
        surface_of[v as usize] = i as u32;
    }
    if let Some(&p) = part
        .prescribed
        .iter()
        .find(|&&p| surface_of[p as usize] == u32::MAX)
    {
        return Err(Error::Failed(format!(
            "initial mesh: prescribed vertex {p} is not on the tracked boundary"
        )));
    }
    let initial_points = mesh.points.clone();
    let mut series: Vec<(f64, String)> = Vec::new();
    let mut deformed: Vec<(f64, String)> = Vec::new();
    let mut at_times: Vec<(f64, String)> = Vec::new();
    let name = "steps/step_0000.vtu".to_string();
    io::write_vtu(
        &out.join(&name),
        &mesh,
        &step_fields(&mesh, &initial_points, t0.scan.time),
    )?;
    series.push((t0.scan.time, name.clone()));
    deformed.push((t0.scan.time, name.clone()));
    at_times.push((t0.scan.time, name));
    write_series(out, &series, &deformed, &at_times)?;
    io::write_vtp(&out.join("boundary_000.vtp"), &surface, &Fields::default())?;
    <Dim<D> as Stages<D>>::mesh_figure(
        &out.join("figures/mesh_000.png"),
        &format!("initial mesh (t = {})", t0.scan.time),
        &mesh,
    )?;
    let truth0 = match &t0.scan.truth {
        Some(p) => truth_distance(&surface, t0, p)?,
        None => None,
    };
    rec.times.push(TimeRow {
        index: 0,
        time: t0.scan.time,
        file: t0.scan.file.display().to_string(),
        threshold: t0.threshold,
        ventricles_segmented: image::mask_measure(&t0.ventricles),
        ventricles_level_set: level_set_measure(&t0.phi),
        evolution_iterations: None,
        carried_max_residual_voxels: None,
        carried_spacing_ratio: None,
        steps: 0,
        mesh_measure: mesh.measure(None),
        quality: initial_stats.clone(),
        deformed: None,
        truth: truth0,
        registration: None,
    });
    write_record(out, rec)?;

    let carry = CarryParams {
        tolerance: s.boundary.tolerance,
        max_spacing_ratio: s.boundary.max_spacing_ratio,
        ..CarryParams::default()
    };
    let wopts = WarpOptions {
        max_halvings: s.warp.halvings_allowed(),
        ..s.warp
    };
    let improver = s.improve.improver();
    let mut boundary_now = surface.clone();
    let mut step_count = 0usize;
    for (t, d) in times.iter().enumerate().skip(1) {
        log.stage(format!("correspondence to time {t}"));
        // A changed topology is a property of the scan (bad input, exit 2); a carry that fails
        // its checks is a failure at run time (exit 1). Either way the earlier times are kept.
        let c = boundary::carry(&boundary_now, &d.domain, &carry).map_err(|e| match e {
            Error::BadInput(m) => Error::bad_file(&d.scan.file, format!("time {t}: {m}")),
            other => Error::Failed(format!("time {t} ({}): {other}", d.scan.file.display())),
        })?;
        log.line(format!(
            "time {t}: {} boundary vertices carried, largest residual {:.4} voxels, spacing \
             ratio {:.3}, largest movement {:.3}",
            c.surface.points.len(),
            c.max_residual,
            c.spacing_ratio,
            c.movement.iter().copied().fold(0.0, f64::max)
        ));
        let goal: Vec<Point<D>> = part
            .prescribed
            .iter()
            .map(|&p| c.surface.points[surface_of[p as usize] as usize])
            .collect();
        let source = warp::prescribed_positions(&mesh, &part);
        let targets = s.warp.targets(&source, goal);
        let m = targets.len() as f64;
        let (t_prev, t_now) = (times[t - 1].scan.time, d.scan.time);
        let real_time = |to: f64| t_prev + (to / m) * (t_now - t_prev);
        // Improvement figures of each step, filled by the hook, read by the observer.
        let improved: RefCell<StepImprovement> = RefCell::new((0, None, None, None));
        let mut hook = |mesh: &mut Mesh<D>, _: &StepInfo| -> Result<()> {
            let r = improver.improve(mesh)?;
            *improved.borrow_mut() = (
                r.newton.as_ref().map_or(0, |n| n.iterations),
                r.newton.as_ref().map(|n| n.f_before),
                r.newton.as_ref().map(|n| n.f_after),
                r.pattern_search
                    .as_ref()
                    .map(|p| (p.worst_before, p.worst_after)),
            );
            Ok(())
        };
        let mut rows: Vec<StepRow> = Vec::new();
        let mut io_err: Option<Error> = None;
        let bar = log.bar.clone();
        let mut observer = |r: &warp::StepRecord, raw: &Mesh<D>, better: &Mesh<D>| -> Result<()> {
            let g = step_count + rows.len() + 1;
            let time = real_time(r.info.to);
            bar.set_message(format!(
                "warp to time {t}: step {} (fraction {:.3e}, {} halvings)",
                r.info.step, r.info.fraction, r.info.halvings
            ));
            let raw_name = format!("steps/deformed_{g:04}.vtu");
            let name = format!("steps/step_{g:04}.vtu");
            io::write_vtu(
                &out.join(&raw_name),
                raw,
                &step_fields(raw, &initial_points, time),
            )?;
            io::write_vtu(
                &out.join(&name),
                better,
                &step_fields(better, &initial_points, time),
            )?;
            deformed.push((time, raw_name));
            series.push((time, name));
            if let Err(e) = write_series(out, &series, &deformed, &at_times) {
                io_err = Some(e);
            }
            let imp = *improved.borrow();
            rows.push(StepRow {
                step: g,
                time_index: t,
                time,
                fraction: r.info.fraction,
                halvings: r.info.halvings,
                inverted_full_step: r.info.inverted_full_step,
                solve_iterations: r.info.solve.iterations,
                deformed: r.before.clone(),
                improved: r.after.clone(),
                newton_iterations: imp.0,
                objective_before: imp.1,
                objective_after: imp.2,
                pattern_search: imp.3,
            });
            Ok(())
        };
        log.stage(format!("warp to time {t}"));
        let result = warp::warp(&mut mesh, &part, &targets, &wopts, &mut hook, &mut observer);
        if let Some(e) = io_err {
            return Err(e);
        }
        for r in &rows {
            if r.halvings > 0 {
                log.line(format!(
                    "time {t}, step {}: the full step inverted {} cells; halved {} times \
                     (fraction {:.4e})",
                    r.step, r.inverted_full_step, r.halvings, r.fraction
                ));
            }
        }
        let n_rows = rows.len();
        let last_deformed = rows.last().map(|r| r.deformed.clone());
        rec.steps.extend(rows);
        step_count += n_rows;
        if let Err(e) = result {
            return Err(Error::Failed(format!(
                "time {t} ({}): {e}; the steps before are in {}",
                d.scan.file.display(),
                out.join("series.pvd").display()
            )));
        }
        let stats = QualityStats::of(&mesh);
        log.line(format!(
            "time {t}: reached in {n_rows} steps; inverse mean ratio {}",
            stats.table_row()
        ));
        let name = format!("time_{t:03}.vtu");
        io::write_vtu(
            &out.join(&name),
            &mesh,
            &step_fields(&mesh, &initial_points, t_now),
        )?;
        at_times.push((t_now, name));
        write_series(out, &series, &deformed, &at_times)?;
        io::write_vtp(
            &out.join(format!("boundary_{t:03}.vtp")),
            &c.surface,
            &Fields::default().point("movement", c.movement.clone(), 1),
        )?;
        movement_figure(
            &out.join(format!("figures/movement_{:03}_{t:03}.png", t - 1)),
            &format!("time {} -> {t}", t - 1),
            &boundary_now,
            &c.surface,
        )?;
        <Dim<D> as Stages<D>>::mesh_figure(
            &out.join(format!("figures/mesh_{t:03}.png")),
            &format!("mesh at t = {t_now}, improved"),
            &mesh,
        )?;
        let truth = match &d.scan.truth {
            Some(p) => truth_distance(&c.surface, d, p)?,
            None => None,
        };
        rec.times.push(TimeRow {
            index: t,
            time: t_now,
            file: d.scan.file.display().to_string(),
            threshold: d.threshold,
            ventricles_segmented: image::mask_measure(&d.ventricles),
            ventricles_level_set: level_set_measure(&d.phi),
            evolution_iterations: d.evolution.map(|e| e.0),
            carried_max_residual_voxels: Some(c.max_residual),
            carried_spacing_ratio: Some(c.spacing_ratio),
            steps: n_rows,
            mesh_measure: mesh.measure(None),
            quality: stats.clone(),
            deformed: last_deformed,
            truth,
            registration: d.registration.clone(),
        });
        write_record(out, rec)?;
        boundary_now = c.surface;
    }
    let panels: Vec<(String, [usize; 11])> =
        std::iter::once(("initial mesh".to_string(), initial_stats.histogram))
            .chain(rec.times.iter().skip(1).flat_map(|r| {
                let mut v = Vec::new();
                if let Some(dq) = &r.deformed {
                    v.push((format!("t = {}: FEMWARP (last step)", r.time), dq.histogram));
                }
                v.push((format!("t = {}: improved", r.time), r.quality.histogram));
                v
            }))
            .collect();
    crate::report::quality_histograms(&out.join("figures/quality_histograms.png"), &panels)?;
    let last = rec
        .times
        .last()
        .map(|r| r.quality.clone())
        .unwrap_or(initial_stats);
    Ok((step_count, last))
}

/// Area or volume inside the zero level set (voxel count times voxel measure).
fn level_set_measure(phi: &Volume) -> f64 {
    phi.data.iter().filter(|&&v| v < 0.0).count() as f64 * phi.voxel_measure()
}

/// The boundary movement figure; in 3D the arrows are drawn projected on the x-y plane.
fn movement_figure<const D: usize>(
    path: &Path,
    title: &str,
    from: &Surface<D>,
    to: &Surface<D>,
) -> Result<()> {
    let p2 = |s: &Surface<D>| -> Vec<Point<2>> {
        s.points
            .iter()
            .map(|p| Point::<2>::new(p[0], p[1]))
            .collect()
    };
    let title = if D == 3 {
        format!("{title} (x-y projection)")
    } else {
        title.to_string()
    };
    crate::report::boundary_movement(path, &title, &p2(from), &p2(to))
}

fn write_series(
    out: &Path,
    series: &[(f64, String)],
    deformed: &[(f64, String)],
    at_times: &[(f64, String)],
) -> Result<()> {
    io::write_pvd(&out.join("series.pvd"), series)?;
    io::write_pvd(&out.join("deformed.pvd"), deformed)?;
    io::write_pvd(&out.join("times.pvd"), at_times)
}

fn write_text(path: &Path, text: &str) -> Result<()> {
    io::write_atomic(path, |w| w.write_all(text.as_bytes()))
}

fn stats_cells(q: &QualityStats) -> String {
    format!(
        "{:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {}",
        q.min, q.avg, q.rms, q.max, q.std, q.inverted
    )
}

/// `quality.csv`, `quality.json` and `report.md` from the record.
fn write_record(out: &Path, rec: &Record) -> Result<()> {
    let mut csv = String::from(
        "step,time_index,time,fraction,halvings,inverted_full_step,solve_iterations,\
         deformed_min,deformed_avg,deformed_rms,deformed_max,deformed_std,improved_min,\
         improved_avg,improved_rms,improved_max,improved_std,newton_iterations,\
         objective_before,objective_after,ps_worst_before,ps_worst_after\n",
    );
    let opt = |x: Option<f64>| x.map(|v| v.to_string()).unwrap_or_default();
    for r in &rec.steps {
        let (a, b) = (&r.deformed, &r.improved);
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.step,
            r.time_index,
            r.time,
            r.fraction,
            r.halvings,
            r.inverted_full_step,
            r.solve_iterations,
            a.min,
            a.avg,
            a.rms,
            a.max,
            a.std,
            b.min,
            b.avg,
            b.rms,
            b.max,
            b.std,
            r.newton_iterations,
            opt(r.objective_before),
            opt(r.objective_after),
            opt(r.pattern_search.map(|p| p.0)),
            opt(r.pattern_search.map(|p| p.1)),
        );
    }
    write_text(&out.join("quality.csv"), &csv)?;
    let json = serde_json::to_string_pretty(rec)
        .map_err(|e| Error::Failed(format!("quality.json: {e}")))?;
    write_text(&out.join("quality.json"), &json)?;

    let mut md = String::new();
    let _ = writeln!(md, "# {}\n", rec.name);
    if !rec.description.is_empty() {
        let _ = writeln!(md, "{}\n", rec.description);
    }
    if let Some(f) = &rec.failure {
        let _ = writeln!(
            md,
            "**The run failed:** {f}\n\nEverything below was completed before the failure.\n"
        );
    }
    let _ = writeln!(md, "{}D. {}\n", rec.dim, rec.initial_mesh);
    let unit = if rec.dim == 2 { "mm^2" } else { "mm^3" };
    let _ = writeln!(
        md,
        "## Times\n\n| # | time | threshold | ventricles, segmented ({unit}) | ventricles, level \
         set ({unit}) | evolution iterations | carried: residual (voxels) / spacing ratio | \
         steps | distance to truth: mean / Hausdorff, mm (pixels) |\n|---|---|---|---|---|---|---|---|---|"
    );
    for r in &rec.times {
        let carried = match (r.carried_max_residual_voxels, r.carried_spacing_ratio) {
            (Some(a), Some(b)) => format!("{a:.4} / {b:.3}"),
            _ => "-".into(),
        };
        let truth = match r.truth {
            Some(t) => format!(
                "{:.3} / {:.3} ({:.2} / {:.2})",
                t.mean_mm, t.hausdorff_mm, t.mean_px, t.hausdorff_px
            ),
            None => "-".into(),
        };
        let _ = writeln!(
            md,
            "| {} | {} | {:.2} | {:.1} | {:.1} | {} | {} | {} | {} |",
            r.index,
            r.time,
            r.threshold,
            r.ventricles_segmented,
            r.ventricles_level_set,
            r.evolution_iterations
                .map(|i| i.to_string())
                .unwrap_or_else(|| "-".into()),
            carried,
            r.steps,
            truth
        );
    }
    let _ = writeln!(
        md,
        "\n## Mesh quality (inverse mean ratio; 1 is ideal)\n\nAt each time: the mesh straight \
         out of FEMWARP at its last step and after the improvement (feasible Newton, then the \
         worst-cell pattern search where the worst cell is above the threshold). Inverted \
         cells are counted and left out of the figures.\n\n| time | mesh | min | avg | rms | \
         max | std | inverted |\n|---|---|---|---|---|---|---|---|"
    );
    for r in &rec.times {
        if let Some(dq) = &r.deformed {
            let _ = writeln!(md, "| {} | FEMWARP | {} |", r.time, stats_cells(dq));
            let _ = writeln!(
                md,
                "| {} | improved | {} |",
                r.time,
                stats_cells(&r.quality)
            );
        } else {
            let _ = writeln!(md, "| {} | initial | {} |", r.time, stats_cells(&r.quality));
        }
    }
    let inverted: usize = rec
        .steps
        .iter()
        .map(|r| r.deformed.inverted + r.improved.inverted)
        .sum();
    if let Some(last) = rec.times.last().filter(|_| rec.times.len() > 1) {
        let _ = writeln!(
            md,
            "\nInverted cells over all {} written steps: {inverted}. This run ends at avg {:.4}, \
             worst {:.4}. For comparison, the paper's 2D runs end at avg 1.14, worst 3.86 \
             (Table 1), worst 4.34 after the pattern search (Table 3) and worst 8.93 after it \
             (Table 4).",
            rec.steps.len(),
            last.quality.avg,
            last.quality.max
        );
    }
    let _ = writeln!(
        md,
        "\n## Steps\n\n| step | time | fraction | halvings | worst q, FEMWARP | worst q, \
         Newton + PS | avg q, FEMWARP | avg q, improved | Newton iterations |\n\
         |---|---|---|---|---|---|---|---|---|"
    );
    for r in &rec.steps {
        let _ = writeln!(
            md,
            "| {} | {:.4} | {:.4e} | {} | {:.4} | {:.4} | {:.4} | {:.4} | {} |",
            r.step,
            r.time,
            r.fraction,
            r.halvings,
            r.deformed.max,
            r.improved.max,
            r.deformed.avg,
            r.improved.avg,
            r.newton_iterations
        );
    }
    let _ = writeln!(
        md,
        "\n## Files\n\n- `series.pvd`: every step after improvement (real times); \
         `deformed.pvd`: the same steps straight out of FEMWARP; `times.pvd`: the mesh at each \
         scan time. Point array `displacement` (from the initial mesh), `boundary_id`; cell \
         arrays `inverse_mean_ratio`, `inverted`, `region`.\n- `scans.pvd`: images, masks and \
         level sets.\n- `boundary_T.vtp`: the tracked boundary vertices (same index at every \
         time).\n- `quality.csv`, `quality.json`: the step table.\n- `figures/`: quality \
         histograms, boundary movement per vertex, meshes (2D).\n- `log.txt`: the decisions \
         of the run."
    );
    write_text(&out.join("report.md"), &md)
}
