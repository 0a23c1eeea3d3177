//! `ventrack warp`: FEMWARP with Algorithm 1's step control from a mesh through one or more
//! targets for its prescribed vertices, writing a ParaView series and the step table.

use super::args::{create_out_dir, write_text};
use crate::geometry::{Dim, Dimension, Mesh, Point};
use crate::io::{self, step_table_csv, step_table_markdown, AnyMesh, Fields, ReadOptions};
use crate::quality::{cell_qualities, Improver, Method, StepRecord};
use crate::warp::{
    check_inputs, prescribed_positions, warp, Backend, Mode, Partition, SolverOptions, WarpOptions,
};
use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// Arguments of `ventrack warp`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The mesh to warp (prescribed vertices: boundary and interfaces, or its `fixed` array).
    #[arg(long)]
    pub mesh: PathBuf,
    /// The targets in order: CSV files `id,x,y[,z]` (id = vertex index of a prescribed vertex,
    /// every prescribed vertex listed) or meshes with the same topology whose prescribed
    /// points sit at their targets.
    #[arg(long, num_args = 1.., required = true)]
    pub targets: Vec<PathBuf>,
    /// Time of each target (default 1, 2, ...); give one more value to set the initial mesh's
    /// time (default 0). Space or comma separated, as `series --times`.
    #[arg(long, num_args = 1.., value_delimiter = ',')]
    pub times: Vec<f64>,
    /// Mesh quality improvement after each step. The default is none, unlike a scenario's
    /// (all): a bare warp shows FEMWARP alone.
    #[arg(long, value_enum, default_value_t = Method::None)]
    pub improve: Method,
    /// Small-step (re-assemble at every step) or fixed weights.
    #[arg(long, value_enum, default_value_t = WarpOptions::default().mode)]
    pub mode: Mode,
    /// Back end of the interior solve.
    #[arg(long, value_enum, default_value_t = SolverOptions::default().backend)]
    pub solver: Backend,
    /// Relative residual tolerance of conjugate gradients.
    #[arg(long, default_value_t = SolverOptions::default().rtol)]
    pub rtol: f64,
    /// Most halvings of one step.
    #[arg(long, default_value_t = WarpOptions::default().max_halvings)]
    pub max_halvings: u32,
    /// Most accepted steps.
    #[arg(long, default_value_t = WarpOptions::default().max_steps)]
    pub max_steps: usize,
    /// Output folder.
    #[arg(short, long)]
    pub out: PathBuf,
    /// Replace the results of an earlier run in the output folder.
    #[arg(long)]
    pub force: bool,
    /// Flip negatively oriented cells of a mesh with mixed orientation when reading.
    #[arg(long)]
    pub fix_orientation: bool,
    /// `-q`: no progress output (on standard error); `--json`: the step table (the rows of
    /// `quality.csv`, its column names) on standard output.
    #[command(flatten)]
    pub print: super::args::Print,
}

/// Runs `ventrack warp`.
pub fn run(args: Args) -> Result<()> {
    if !(args.rtol > 0.0 && args.rtol < 1.0) {
        return Err(Error::BadInput(format!(
            "--rtol must be in (0, 1), got {}",
            args.rtol
        )));
    }
    let opts = ReadOptions {
        fix_orientation: args.fix_orientation,
    };
    match read_source(&args.mesh, &opts)? {
        AnyMesh::D2(m) => run_d::<2>(m, &args),
        AnyMesh::D3(m) => run_d::<3>(m, &args),
    }
}

/// Reads the source mesh; a mesh with inverted (mixed-orientation) cells is pointed to
/// untangling rather than to flipping.
fn read_source(path: &Path, opts: &ReadOptions) -> Result<AnyMesh> {
    io::read_mesh(path, opts).map_err(|e| match e {
        Error::BadFile { path, message } if message.contains("mixed orientation") => {
            Error::BadFile {
                path,
                message: format!(
                    "{message}. If these cells are inverted rather than listed in the other \
                     order, untangle the mesh first with `ventrack improve --method untangle`"
                ),
            }
        }
        other => other,
    })
}

fn run_d<const D: usize>(mut mesh: Mesh<D>, args: &Args) -> Result<()>
where
    Dim<D>: Dimension<D>,
{
    let part = Partition::of_mesh(&mesh);
    let targets: Vec<Vec<Point<D>>> = args
        .targets
        .iter()
        .map(|t| read_target(t, &mesh, &part, args))
        .collect::<Result<_>>()?;
    let m = targets.len();
    let times = target_times(&args.times, m)?;
    // The per-step hook of Algorithm 1 (line 23): `quality`'s improver (none does nothing).
    let mut hook =
        crate::quality::step_hook::<D, crate::warp::StepInfo>(Improver::new(args.improve));
    check_inputs(&mesh, &part, &targets)?;
    // All input checks done: only now touch the output folder.
    let out = &args.out;
    let inputs: Vec<&std::path::Path> = args
        .targets
        .iter()
        .chain([&args.mesh])
        .map(|p| p.as_path())
        .collect();
    crate::io::check_output_folder(out, &inputs)?;
    if out.join("series.pvd").exists() && !args.force {
        return Err(Error::BadInput(format!(
            "{} already holds a warp result (series.pvd); pass --force to replace it",
            out.display()
        )));
    }
    create_out_dir(out)?;
    crate::io::watch_output_folder(out);
    let mut series = Series::start(out, &mesh, times)?;
    let quiet = args.print.quiet;
    let result = warp(
        &mut mesh,
        &part,
        &targets,
        &warp_options(args),
        &mut hook,
        &mut |info, raw, improved| {
            let rec = StepRecord::of(info, raw, improved);
            series.add(&rec, raw, improved)?;
            if !quiet {
                eprintln!(
                    "step {:4}: target {} at {:.6} (fraction {:.3e}, {} halvings, {} CG \
                     iterations), inverse mean ratio max {:.4e} -> {:.4e}",
                    rec.info.step,
                    rec.info.target,
                    rec.info.to,
                    rec.info.fraction,
                    rec.info.halvings,
                    rec.info.solve.iterations,
                    rec.before.max,
                    rec.after.max
                );
            }
            Ok(())
        },
    );
    match result {
        Ok(records) => {
            if !quiet {
                eprintln!(
                    "reached target {m} in {} steps; wrote {}",
                    records.len(),
                    out.join("series.pvd").display()
                );
            }
            args.print.json(|| {
                serde_json::json!({
                    "mesh": args.mesh.display().to_string(),
                    "output": out.display().to_string(),
                    "targets": m,
                    "steps": super::args::csv_rows_json(&step_table_csv(&series.table)),
                })
            })
        }
        Err(e) => Err(match e {
            Error::Io { .. } => e,
            e if e.exit_code() == 1 => Error::Failed(format!(
                "{e}; the valid steps are in {}",
                out.join("series.pvd").display()
            )),
            other => other,
        }),
    }
}

/// The time of the initial mesh and of each of the `m` targets: `--times` as given (with or
/// without the initial time), or 0, 1, ..., m.
fn target_times(given: &[f64], m: usize) -> Result<Vec<f64>> {
    let times: Vec<f64> = match given.len() {
        0 => (0..=m).map(|k| k as f64).collect(),
        n if n == m => std::iter::once(0.0).chain(given.iter().copied()).collect(),
        n if n == m + 1 => given.to_vec(),
        n => {
            return Err(Error::BadInput(format!(
                "--times has {n} values for {m} targets (give {m}, or {} with the initial \
                 time first)",
                m + 1
            )))
        }
    };
    if times.iter().any(|t| !t.is_finite()) || times.windows(2).any(|w| w[0] >= w[1]) {
        return Err(Error::BadInput(format!(
            "times must be finite and increasing, got {times:?}"
        )));
    }
    Ok(times)
}

/// The warp options of the command line; the rest are the library's defaults.
fn warp_options(args: &Args) -> WarpOptions {
    WarpOptions {
        mode: args.mode,
        solver: SolverOptions {
            backend: args.solver,
            rtol: args.rtol,
            ..Default::default()
        },
        max_halvings: args.max_halvings,
        max_steps: args.max_steps,
        ..WarpOptions::default()
    }
}

/// The output series as it grows: the meshes after each step's improvement (`series.pvd`), the
/// meshes straight out of FEMWARP (`deformed.pvd`) and the step table, rewritten after every
/// step so that a failed run leaves its valid steps.
struct Series<'a, const D: usize> {
    /// The output folder.
    out: &'a Path,
    /// The initial positions, for the displacement.
    initial: Vec<Point<D>>,
    /// The time of the initial mesh and of each target.
    times: Vec<f64>,
    /// `(time, file)` of the improved meshes.
    series: Vec<(f64, String)>,
    /// `(time, file)` of the meshes before improvement.
    deformed: Vec<(f64, String)>,
    /// The accepted steps.
    table: Vec<StepRecord>,
}

impl<'a, const D: usize> Series<'a, D>
where
    Dim<D>: Dimension<D>,
{
    /// Writes the initial mesh as step 0 of both series, and the indexes.
    fn start(out: &'a Path, mesh: &Mesh<D>, times: Vec<f64>) -> Result<Self> {
        let mut s = Series {
            out,
            initial: mesh.points.clone(),
            times,
            series: Vec::new(),
            deformed: Vec::new(),
            table: Vec::new(),
        };
        let first = "step_0000.vtu".to_string();
        let t0 = s.times[0];
        io::write_vtu(&out.join(&first), mesh, &s.fields(mesh, t0))?;
        s.series.push((t0, first.clone()));
        s.deformed.push((t0, first));
        s.write_index()?;
        Ok(s)
    }

    /// The point displacement from the initial mesh and the cell quality, at time `t`.
    fn fields(&self, m: &Mesh<D>, t: f64) -> Fields {
        let mut disp = Vec::with_capacity(3 * m.n_points());
        for (p, q) in m.points.iter().zip(&self.initial) {
            for c in 0..3 {
                disp.push(if c < D { p[c] - q[c] } else { 0.0 });
            }
        }
        let q: Vec<f64> = cell_qualities(m).iter().map(|q| q.q).collect();
        Fields::default()
            .point("displacement", disp, 3)
            .cell("inverse_mean_ratio", q, 1)
            .at_time(t)
    }

    /// Writes an accepted step's two meshes at its time (interpolated between the targets'
    /// times) and the indexes.
    fn add(&mut self, rec: &StepRecord, raw: &Mesh<D>, improved: &Mesh<D>) -> Result<()> {
        let s = rec.info.to;
        let m = self.times.len() - 1;
        let k = (s.floor() as usize).min(m - 1);
        let t = self.times[k] + (s - k as f64) * (self.times[k + 1] - self.times[k]);
        let name = format!("deformed_{:04}.vtu", rec.info.step);
        io::write_vtu(&self.out.join(&name), raw, &self.fields(raw, t))?;
        self.deformed.push((t, name));
        let name = format!("series_{:04}.vtu", rec.info.step);
        io::write_vtu(&self.out.join(&name), improved, &self.fields(improved, t))?;
        self.series.push((t, name));
        self.table.push(rec.clone());
        self.write_index()
    }

    /// Rewrites `series.pvd`, `deformed.pvd` and the step table (`quality.csv`, `quality.md`,
    /// named as `ventrack run`'s).
    fn write_index(&self) -> Result<()> {
        let out = self.out;
        io::write_pvd(&out.join("series.pvd"), &self.series)?;
        io::write_pvd(&out.join("deformed.pvd"), &self.deformed)?;
        write_text(&out.join("quality.csv"), &step_table_csv(&self.table))?;
        write_text(&out.join("quality.md"), &step_table_markdown(&self.table))
    }
}

/// The target positions of the prescribed vertices (partition order) from a CSV table, a
/// surface holding them in order (a run's `boundary_T.vtp`) or a mesh with the same topology.
fn read_target<const D: usize>(
    path: &Path,
    mesh: &Mesh<D>,
    part: &Partition,
    args: &Args,
) -> Result<Vec<Point<D>>>
where
    Dim<D>: Dimension<D>,
{
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    if ext == "vtp" || ext == "obj" {
        return surface_target(path, mesh, part);
    }
    if ext != "csv" {
        return mesh_target(path, mesh, part, args);
    }
    let mut table = io::read_point_table(path)?;
    // A 2D table may carry a z column of zeros (as 3D tools write it): dropped.
    let wide = table.dim;
    if wide == D + 1 && table.coords.chunks(wide).all(|c| c[D] == 0.0) {
        table.coords = table
            .coords
            .chunks(wide)
            .flat_map(|c| c[..D].to_vec())
            .collect();
        table.dim = D;
    }
    if table.dim != D {
        return Err(Error::bad_file(
            path,
            format!("{} coordinates per row for a {D}D mesh", table.dim),
        ));
    }
    let nb = part.prescribed.len();
    let mut out: Vec<Option<Point<D>>> = vec![None; nb];
    for (r, &id) in table.ids.iter().enumerate() {
        if id >= mesh.n_points() {
            return Err(Error::bad_file(
                path,
                format!(
                    "vertex {id} does not exist (the mesh has {} points)",
                    mesh.n_points()
                ),
            ));
        }
        if !part.is_prescribed[id] {
            return Err(Error::bad_file(
                path,
                format!("vertex {id} is not prescribed (it is an interior vertex); only prescribed vertices take targets"),
            ));
        }
        let p = Point::<D>::from_column_slice(&table.coords[r * D..r * D + D]);
        if p.iter().any(|c| !c.is_finite()) {
            return Err(Error::bad_file(
                path,
                format!("vertex {id} has a non-finite target"),
            ));
        }
        let slot = &mut out[part.slot[id] as usize];
        if slot.is_some() {
            return Err(Error::bad_file(
                path,
                format!("vertex {id} is listed twice"),
            ));
        }
        *slot = Some(p);
    }
    let missing: Vec<u32> = out
        .iter()
        .enumerate()
        .filter(|(_, p)| p.is_none())
        .map(|(i, _)| part.prescribed[i])
        .collect();
    if let Some(first) = missing.first() {
        return Err(Error::bad_file(
            path,
            format!(
                "{} of the {nb} prescribed vertices have no target (first: vertex {first}); \
                 list every prescribed vertex (those that stay, with their current position)",
                missing.len()
            ),
        ));
    }
    // Every slot is filled (checked just above).
    Ok(out.into_iter().flatten().collect())
}

/// Targets from a surface file: one point per prescribed vertex, in the order of the mesh's
/// prescribed vertices (as a run's `boundary_T.vtp` holds them, in 2D and 3D). The surface's
/// facets, read through that order, must be the mesh's boundary and interface facets: a
/// surface in another order (another mesh generation) is refused rather than warped to.
fn surface_target<const D: usize>(
    path: &Path,
    mesh: &Mesh<D>,
    part: &Partition,
) -> Result<Vec<Point<D>>>
where
    Dim<D>: Dimension<D>,
{
    let (points, facets): (Option<Vec<Point<D>>>, Vec<u32>) = match io::read_surface(path)? {
        io::AnySurface::D2(s) => (same_dimension(&s.points), s.facets),
        io::AnySurface::D3(s) => (same_dimension(&s.points), s.facets),
    };
    let points = points.ok_or_else(|| {
        Error::bad_file(
            path,
            format!("a surface of another dimension than the {D}D mesh"),
        )
    })?;
    if points.len() != part.prescribed.len() {
        return Err(Error::bad_file(
            path,
            format!(
                "{} points, but the mesh has {} prescribed vertices: a surface target holds \
                 one point per prescribed vertex, in order",
                points.len(),
                part.prescribed.len()
            ),
        ));
    }
    check_facets_in_order(path, mesh, part, &facets)?;
    Ok(points)
}

/// Refuses a surface target whose facets, with point `i` read as the `i`-th prescribed
/// vertex, are not facets of the mesh's boundary and interfaces.
fn check_facets_in_order<const D: usize>(
    path: &Path,
    mesh: &Mesh<D>,
    part: &Partition,
    facets: &[u32],
) -> Result<()>
where
    Dim<D>: Dimension<D>,
{
    let key = |f: &[u32]| {
        let mut k = f.to_vec();
        k.sort_unstable();
        k
    };
    let boundary: std::collections::HashSet<Vec<u32>> =
        mesh.boundary_facets().chunks_exact(D).map(key).collect();
    for (k, f) in facets.chunks_exact(D).enumerate() {
        let vertices: Vec<u32> = (f.iter())
            .filter_map(|&i| part.prescribed.get(i as usize).copied())
            .collect();
        if vertices.len() != D || !boundary.contains(&key(&vertices)) {
            return Err(Error::bad_file(
                path,
                format!(
                    "facet {k} (points {f:?}, read as vertices {vertices:?}) is not a boundary \
                     facet of the mesh: the points are not its prescribed vertices in order \
                     (a boundary of another mesh generation?)"
                ),
            ));
        }
    }
    Ok(())
}

/// Targets from a mesh with the same points and cells: only its prescribed points are used,
/// so inverted interior cells are accepted (read with their orientation fixed, compared as
/// vertex sets).
fn mesh_target<const D: usize>(
    path: &Path,
    mesh: &Mesh<D>,
    part: &Partition,
    args: &Args,
) -> Result<Vec<Point<D>>>
where
    Dim<D>: Dimension<D>,
{
    let opts = ReadOptions {
        fix_orientation: true,
    };
    let other = io::read_mesh_d::<D>(path, &opts)?;
    let sorted = |c: &[u32]| {
        let mut v = c.to_vec();
        v.sort_unstable();
        v
    };
    let same = other.n_points() == mesh.n_points()
        && other.n_cells() == mesh.n_cells()
        && (0..mesh.n_cells()).all(|c| sorted(other.cell(c)) == sorted(mesh.cell(c)));
    if !same {
        return Err(Error::bad_file(
            path,
            format!(
                "not the same topology as {} ({} points, {} cells here; {} points, {} cells \
                 there, or different connectivity)",
                args.mesh.display(),
                other.n_points(),
                other.n_cells(),
                mesh.n_points(),
                mesh.n_cells()
            ),
        ));
    }
    Ok(prescribed_positions(&other, part))
}

/// The points as `D`-dimensional ones, if they are.
fn same_dimension<const E: usize, const D: usize>(points: &[Point<E>]) -> Option<Vec<Point<D>>> {
    (E == D).then(|| {
        points
            .iter()
            .map(|p| Point::<D>::from_fn(|k, _| p[k]))
            .collect()
    })
}
