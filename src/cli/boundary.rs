//! `ventrack boundary`: boundary vertices with one-to-one correspondence across times (steps 4-6
//! of Algorithm 1), from the images or masks of one patient at several times.
//!
//! Writes into `--out`: `boundary_TTT.csv` (`id,loop,x,y` in 2D, which `ventrack mesh
//! --boundary` reads; `id,x,y,z` in 3D; world coordinates) and
//! `boundary_TTT.vtp` (the polylines or triangles, for ParaView) for every time `TTT`, and
//! `movement_TTT_UUU.csv` (`id,dx,dy[,dz],distance`) between consecutive times (the paper's
//! Fig. 5/13/19).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::args::{create_out_dir, parse_spacing, write_text, ChanVeseArgs};
use crate::boundary::{self, CarryParams};
use crate::geometry::{Dim, Dimension, FacetShape, Point, Surface};
use crate::image::{self, Connectivity, SegmentParams, Side, Volume};
use crate::io::{self, VolumeReadOptions as ReadOptions};
use crate::levelset::{self, Contour, EvolveParams};
use crate::{Error, Result};

/// How the later times' vertices are found. Not the scenario's
/// [`crate::pipeline::BoundaryMethod`]: its `traced` resamples every time's contour on its own
/// (no stride rule), and its `level-set` also tracks the brain boundary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Method {
    /// Carry the first time's vertices along the level set to each later time (normal
    /// projection with tangential relaxation; constant-speed evolution reports its iterations).
    NormalFlow,
    /// The paper's manual rule: every time's contour sampled from vertex `--start` every
    /// `--stride` vertices (2D only; the counts must agree).
    Stride,
}

/// Arguments of `ventrack boundary`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// One image or mask per time, in time order (PNG, TIFF, NIfTI, folders of slices). A file
    /// whose values are only 0 and 1 (or 0 and 255) is a mask; any other is segmented (threshold
    /// or Otsu, largest component off the border; or Chan-Vese with --chan-vese).
    #[arg(required = true, num_args = 2..)]
    pub inputs: Vec<PathBuf>,
    /// Output folder (created if missing).
    #[arg(short, long)]
    pub out: PathBuf,
    /// Spacing of the boundary vertices along every component, world units (2D; default one
    /// voxel). In 3D the first time's contour vertices are carried.
    #[arg(long, value_name = "LEN")]
    pub vertex_spacing: Option<f64>,
    /// How the later times' vertices are found.
    #[arg(long, value_enum, default_value_t = Method::NormalFlow)]
    pub method: Method,
    /// Stride rule: first contour vertex.
    #[arg(long, default_value_t = 0)]
    pub start: usize,
    /// Stride rule: take every K-th contour vertex.
    #[arg(long, value_name = "K", default_value_t = 1)]
    pub stride: usize,
    /// Voxel size sx,sy[,sz] in mm for formats that carry none (PNG, TIFF); default 1.
    #[arg(long, value_parser = parse_spacing)]
    pub spacing: Option<[f64; 3]>,
    /// Images: mean filter size before thresholding (`--mean K` as in `ventrack filter`).
    #[arg(long, visible_alias = "mean", value_name = "K")]
    pub filter: Option<usize>,
    /// Images: threshold (default Otsu's); ventricles at or below it unless --above.
    #[arg(long)]
    pub threshold: Option<f64>,
    /// Images: ventricles are above the threshold.
    #[arg(long)]
    pub above: bool,
    /// Chan-Vese options (images only).
    #[command(flatten)]
    pub cv: ChanVeseArgs,
    /// Constant-speed evolution: stop after this many iterations without a lower symmetric
    /// difference.
    #[arg(long, default_value_t = EvolveParams::default().patience)]
    pub patience: usize,
    /// Correspondence: largest distance of a vertex to the target boundary, in voxels.
    #[arg(long, default_value_t = CarryParams::default().tolerance)]
    pub tolerance: f64,
    /// `-q`, `--json`: one row per time (vertices, components, the evolution and the
    /// carry's residual, named as in a run's `quality.json`).
    #[command(flatten)]
    pub print: super::args::Print,
    /// Replace the results of an earlier run in the output folder.
    #[arg(long)]
    pub force: bool,
}

/// Whether the volume holds only two values 0 and 1, or 0 and 255.
fn is_mask(v: &Volume) -> bool {
    v.data.iter().all(|&x| x == 0.0 || x == 1.0) || v.data.iter().all(|&x| x == 0.0 || x == 255.0)
}

/// The level set (ventrack sign, a signed distance) of one time's input.
fn level_set(a: &Args, path: &Path, v: &Volume) -> Result<TimeLevelSet> {
    if is_mask(v) {
        let sd = levelset::signed_distance(v)
            .ok_or_else(|| Error::bad_file(path, "the mask is empty (or full)"))?;
        return Ok((sd, "mask"));
    }
    let params = SegmentParams {
        filter: a.filter,
        threshold: a.threshold,
        side: if a.above { Side::Above } else { Side::Below },
        connectivity: Connectivity::Face,
        seeds: Vec::new(),
        keep: 1,
    };
    let seg = || image::segment_ventricles(v, &params).map(|r| r.0);
    if a.cv.chan_vese {
        let r = a.cv.run(v, seg).map_err(|e| e.in_file(path))?;
        let sd = levelset::redistance(&r.phi)
            .ok_or_else(|| Error::bad_file(path, "Chan-Vese left no boundary"))?;
        Ok((sd, "Chan-Vese"))
    } else {
        let m = seg().map_err(|e| e.in_file(path))?;
        let sd = levelset::signed_distance(&m)
            .ok_or_else(|| Error::bad_file(path, "the segmentation is empty"))?;
        Ok((sd, "threshold"))
    }
}

/// Runs `ventrack boundary`.
pub fn run(a: Args) -> Result<()> {
    let opts = ReadOptions { spacing: a.spacing };
    let mut phis = Vec::with_capacity(a.inputs.len());
    for p in &a.inputs {
        let v = io::read_volume(p, &opts)?;
        if let Some(first) = phis.first().map(|x: &TimeLevelSet| &x.0) {
            if first.dims != v.dims {
                return Err(Error::bad_file(
                    p,
                    format!(
                        "size {:?} differs from the first time's {:?} ({})",
                        v.dims,
                        first.dims,
                        a.inputs[0].display()
                    ),
                ));
            }
        }
        phis.push(level_set(&a, p, &v)?);
    }
    super::args::refuse_existing(&a.out.join("boundary_000.vtp"), a.force)?;
    create_out_dir(&a.out)?;
    if phis[0].0.is_2d() {
        run_d::<2>(&a, &phis)
    } else {
        if a.method == Method::Stride {
            return Err(Error::BadInput(
                "boundary: --method stride is for 2D polylines; 3D uses normal-flow".into(),
            ));
        }
        run_d::<3>(&a, &phis)
    }
}

fn from2<const D: usize>(s: &Surface<2>) -> Surface<D> {
    Surface {
        points: s
            .points
            .iter()
            .map(|p| {
                let mut q = Point::<D>::zeros();
                q[0] = p[0];
                q[1] = p[1];
                q
            })
            .collect(),
        facets: s.facets.clone(),
    }
}

/// One time's level set, and how it was obtained (mask, threshold or Chan-Vese).
type TimeLevelSet = (Volume, &'static str);

fn run_d<const D: usize>(a: &Args, phis: &[TimeLevelSet]) -> Result<()>
where
    Dim<D>: Dimension<D> + Contour<D>,
{
    let first = sample::<D>(a, contour(a, phis, 0)?, &phis[0].0)?;
    let mut rows = vec![TimeSummary::new(a, phis, 0, &first)];
    let mut surfaces = vec![first];
    for t in 1..phis.len() {
        let (s, row) = match a.method {
            Method::NormalFlow => carry_to(a, phis, &surfaces[t - 1], t)?,
            Method::Stride => stride_at(a, phis, &surfaces[0], t)?,
        };
        rows.push(row);
        surfaces.push(s);
    }
    write_surfaces(&a.out, &surfaces)?;
    a.print.json(|| {
        serde_json::json!({
            "dimension": D,
            "output": a.out.display().to_string(),
            "times": rows,
        })
    })?;
    if a.print.text() {
        for r in &rows {
            println!("{}", r.line());
        }
        println!("-> {}", a.out.display());
    }
    Ok(())
}

/// What one time gave: its boundary's size and, for a carried time, the evolution and the
/// carry (the names of a run's `quality.json` time rows where they mean the same).
#[derive(Debug, serde::Serialize)]
struct TimeSummary {
    /// Index of the time (0 is the first).
    index: usize,
    /// The input of this time.
    file: String,
    /// How its level set was made: mask, threshold or Chan-Vese.
    source: &'static str,
    /// Connected components of the boundary.
    components: usize,
    /// Boundary vertices.
    vertices: usize,
    /// Iterations of the constant-speed evolution from the previous time.
    evolution_iterations: Option<usize>,
    /// Symmetric difference (voxels) at the start and the end of the evolution.
    symmetric_difference: Option<[usize; 2]>,
    /// Largest distance of a carried vertex to this time's boundary (voxels).
    carried_max_residual_voxels: Option<f64>,
    /// How much less even the carried spacing became.
    carried_spacing_ratio: Option<f64>,
}

impl TimeSummary {
    /// The row of time `t` with boundary `s`, before any evolution figures.
    fn new<const D: usize>(a: &Args, phis: &[TimeLevelSet], t: usize, s: &Surface<D>) -> Self
    where
        Dim<D>: Dimension<D>,
    {
        TimeSummary {
            index: t,
            file: a.inputs[t].display().to_string(),
            source: phis[t].1,
            components: s.components().1,
            vertices: s.points.len(),
            evolution_iterations: None,
            symmetric_difference: None,
            carried_max_residual_voxels: None,
            carried_spacing_ratio: None,
        }
    }

    /// The row as a line of text.
    fn line(&self) -> String {
        let mut l = format!(
            "time {} ({}, {}): {} components, {} vertices",
            self.index, self.file, self.source, self.components, self.vertices
        );
        if let (Some(n), Some([d0, d1])) = (self.evolution_iterations, self.symmetric_difference) {
            let _ = write!(
                l,
                "; evolution {n} iterations (symmetric difference {d0} -> {d1} voxels)"
            );
        }
        if let (Some(r), Some(q)) = (self.carried_max_residual_voxels, self.carried_spacing_ratio) {
            let _ = write!(
                l,
                "; carried, max residual {r:.4} voxels, spacing ratio {q:.3}"
            );
        }
        l
    }
}

/// The zero contour of time `t`'s level set.
fn contour<const D: usize>(a: &Args, phis: &[TimeLevelSet], t: usize) -> Result<Surface<D>>
where
    Dim<D>: Contour<D>,
{
    levelset::contour::<D>(&phis[t].0, 0.0).map_err(|e| e.in_file(&a.inputs[t]))
}

/// A contour's vertices as the method takes them: in 2D resampled to `--vertex-spacing` along
/// each component (normal flow) or every `--stride`-th from `--start` (stride); in 3D all of them.
fn sample<const D: usize>(a: &Args, s: Surface<D>, phi: &Volume) -> Result<Surface<D>>
where
    Dim<D>: Dimension<D>,
{
    if <Dim<D>>::FACET_SHAPE != FacetShape::Segment {
        return Ok(s);
    }
    let s2 = s.project_xy();
    let r = match a.method {
        Method::NormalFlow => {
            let h = a.vertex_spacing.unwrap_or(levelset::min_spacing(phi));
            boundary::resample_spaced(&s2, h)?
        }
        Method::Stride => boundary::stride(&s2, a.start, a.stride)?,
    };
    Ok(from2(&r))
}

/// Normal flow: evolves the previous time's level set to time `t`'s (for the iteration count)
/// and carries the previous vertices onto time `t`'s boundary; with its summary row.
fn carry_to<const D: usize>(
    a: &Args,
    phis: &[TimeLevelSet],
    prev: &Surface<D>,
    t: usize,
) -> Result<(Surface<D>, TimeSummary)>
where
    Dim<D>: Dimension<D> + Contour<D>,
{
    let ev = EvolveParams {
        patience: a.patience,
        ..EvolveParams::default()
    };
    let params = CarryParams {
        tolerance: a.tolerance,
        ..CarryParams::default()
    };
    let r = levelset::evolve_to_target(&phis[t - 1].0, &phis[t].0, &ev)
        .map_err(|e| e.in_file(&a.inputs[t]))?;
    // Along the evolution's fronts, then onto time t's own level set.
    let mut path: Vec<&Volume> = r.fronts.iter().map(|f| &f.1).collect();
    path.push(&phis[t].0);
    let c = boundary::follow(prev, &phis[t - 1].0, &path, &params)
        .map_err(|e| e.in_file(&a.inputs[t]))?;
    let mut row = TimeSummary::new(a, phis, t, &c.surface);
    row.evolution_iterations = Some(r.iterations);
    row.symmetric_difference = Some([r.history[0], r.history[r.iterations]]);
    row.carried_max_residual_voxels = Some(c.max_residual);
    row.carried_spacing_ratio = Some(c.spacing_ratio);
    Ok((c.surface, row))
}

/// The stride rule at time `t`: its contour sampled like time 0's, which it must match in
/// vertex and component counts; with its summary row.
fn stride_at<const D: usize>(
    a: &Args,
    phis: &[TimeLevelSet],
    first: &Surface<D>,
    t: usize,
) -> Result<(Surface<D>, TimeSummary)>
where
    Dim<D>: Dimension<D> + Contour<D>,
{
    let s = sample(a, contour(a, phis, t)?, &phis[t].0)?;
    if s.points.len() != first.points.len() || s.components().1 != first.components().1 {
        return Err(Error::bad_file(
            &a.inputs[t],
            format!(
                "the stride rule gives {} vertices in {} components here but {} in {} at time 0",
                s.points.len(),
                s.components().1,
                first.points.len(),
                first.components().1
            ),
        ));
    }
    let row = TimeSummary::new(a, phis, t, &s);
    Ok((s, row))
}

/// Writes every time's `boundary_TTT.csv` and `.vtp`, and the movement between consecutive
/// times.
fn write_surfaces<const D: usize>(out: &Path, surfaces: &[Surface<D>]) -> Result<()>
where
    Dim<D>: Dimension<D>,
{
    for (t, s) in surfaces.iter().enumerate() {
        write_text(&out.join(format!("boundary_{t:03}.csv")), &points_csv(s))?;
        let ids: Vec<f64> = (0..s.points.len()).map(|i| i as f64).collect();
        crate::io::write_vtp(
            &out.join(format!("boundary_{t:03}.vtp")),
            s,
            &crate::io::Fields::default().point("id", ids, 1),
        )?;
        if t > 0 {
            let csv = movement_csv(&surfaces[t - 1], s);
            write_text(&out.join(format!("movement_{:03}_{t:03}.csv", t - 1)), &csv)?;
        }
    }
    Ok(())
}

/// The vertices in index order; in 2D with the loop (component) of each, so that the file is
/// also a polyline CSV (the tracked loops hold consecutive indices).
fn points_csv<const D: usize>(s: &Surface<D>) -> String
where
    Dim<D>: Dimension<D>,
{
    let loops = <Dim<D>>::FACET_SHAPE == FacetShape::Segment;
    let mut loop_of = vec![0u32; s.points.len()];
    let (label, _) = s.components();
    for (f, &c) in s.facets.chunks_exact(D).zip(&label) {
        for &v in f {
            loop_of[v as usize] = c;
        }
    }
    let lead = if loops { "id,loop" } else { "id" };
    let mut out = format!("{lead},{}\n", ["x", "y", "z"][..D].join(","));
    for (i, p) in s.points.iter().enumerate() {
        let _ = write!(out, "{i}");
        if loops {
            let _ = write!(out, ",{}", loop_of[i]);
        }
        for c in p.iter() {
            let _ = write!(out, ",{c}");
        }
        out.push('\n');
    }
    out
}

fn movement_csv<const D: usize>(a: &Surface<D>, b: &Surface<D>) -> String {
    let mut out = format!("id,{},distance\n", ["dx", "dy", "dz"][..D].join(","));
    for (i, (p, q)) in a.points.iter().zip(&b.points).enumerate() {
        let d = q - p;
        let _ = write!(out, "{i}");
        for c in d.iter() {
            let _ = write!(out, ",{c}");
        }
        let _ = writeln!(out, ",{}", d.norm());
    }
    out
}
