//! `ventrack boundary`: boundary vertices with one-to-one correspondence across times (steps 4-6
//! of Algorithm 1), from the images or masks of one patient at several times.
//!
//! Writes into `--out`: `boundary_TTT.csv` (`id,x,y[,z]`, world coordinates) and
//! `boundary_TTT.vtp` (the polylines or triangles, for ParaView) for every time `TTT`, and
//! `movement_TTT_UUU.csv` (`id,dx,dy[,dz],distance`) between consecutive times (the paper's
//! Fig. 5/13/19).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::segment::parse_spacing;
use crate::boundary::{self, CarryParams};
use crate::geometry::{Dim, Dimension, Point, Surface};
use crate::image::{self, Connectivity, SegmentParams, Side, Volume};
use crate::io::VolumeReadOptions as ReadOptions;
use crate::levelset::{self, ChanVeseParams, ChanVeseResult, Contour, EvolveParams, InitLevelSet};
use crate::{Error, Result};

/// How the later times' vertices are found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Method {
    /// Carry the first time's vertices along the level set to each later time (normal
    /// projection with tangential relaxation; constant-speed evolution reports its iterations).
    NormalFlow,
    /// The paper's manual rule: every time's contour sampled from vertex `--start` every
    /// `--stride` vertices (2D only; the counts must agree).
    Stride,
}

/// Chan-Vese options, shared by `segment` and `boundary`.
#[derive(Debug, Clone, clap::Args)]
pub struct ChanVeseArgs {
    /// Segment with Chan-Vese (eq. (2)-(3), scikit-image's scheme) instead of a threshold.
    #[arg(long)]
    pub chan_vese: bool,
    /// Chan-Vese: weight of the contour length.
    #[arg(long, default_value_t = 0.25)]
    pub mu: f64,
    /// Chan-Vese: weight of the inside area.
    #[arg(long, default_value_t = 0.0)]
    pub nu: f64,
    /// Chan-Vese: weight of the inside fit.
    #[arg(long, default_value_t = 1.0)]
    pub lambda1: f64,
    /// Chan-Vese: weight of the outside fit.
    #[arg(long, default_value_t = 1.0)]
    pub lambda2: f64,
    /// Chan-Vese: width of the regularised delta.
    #[arg(long, default_value_t = 1.0)]
    pub epsilon: f64,
    /// Chan-Vese: time step.
    #[arg(long, default_value_t = 0.5)]
    pub dt: f64,
    /// Chan-Vese: stop when the RMS change per iteration is at most this.
    #[arg(long, default_value_t = 1e-3)]
    pub tol: f64,
    /// Chan-Vese: iteration limit.
    #[arg(long, default_value_t = 500)]
    pub max_iter: usize,
    /// Chan-Vese start: scikit-image's checkerboard, or the threshold segmentation.
    #[arg(long, value_enum, default_value_t = CvInit::Checkerboard)]
    pub init: CvInit,
}

/// Chan-Vese starting level set on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CvInit {
    /// `sin(pi x / 5) sin(pi y / 5) (sin(pi z / 5))`.
    Checkerboard,
    /// The threshold (or Otsu) segmentation's mask.
    Threshold,
}

impl ChanVeseArgs {
    /// The library parameters.
    pub fn params(&self) -> ChanVeseParams {
        ChanVeseParams {
            mu: self.mu,
            nu: self.nu,
            lambda1: self.lambda1,
            lambda2: self.lambda2,
            epsilon: self.epsilon,
            dt: self.dt,
            tol: self.tol,
            max_num_iter: self.max_iter,
        }
    }

    /// Runs Chan-Vese on `img`, starting from `threshold_mask()` when asked.
    pub fn run(
        &self,
        img: &Volume,
        threshold_mask: impl FnOnce() -> Result<Volume>,
    ) -> Result<ChanVeseResult> {
        let init = match self.init {
            CvInit::Checkerboard => InitLevelSet::Checkerboard,
            CvInit::Threshold => InitLevelSet::Mask(threshold_mask()?),
        };
        levelset::chan_vese(img, &self.params(), &init)
    }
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
    #[arg(long)]
    pub out: PathBuf,
    /// Vertices per boundary component (2D; the paper used 225). In 3D the first time's contour
    /// vertices are carried.
    #[arg(long, default_value_t = 225)]
    pub vertices: usize,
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
    /// Images: mean filter size before thresholding.
    #[arg(long, value_name = "K")]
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
    #[arg(long, default_value_t = 5)]
    pub patience: usize,
    /// Correspondence: largest distance of a vertex to the target boundary, in voxels.
    #[arg(long, default_value_t = 0.1)]
    pub tolerance: f64,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Whether the volume holds only two values 0 and 1, or 0 and 255.
fn is_mask(v: &Volume) -> bool {
    v.data.iter().all(|&x| x == 0.0 || x == 1.0) || v.data.iter().all(|&x| x == 0.0 || x == 255.0)
}

/// The level set (ventrack sign, a signed distance) of one time's input.
fn level_set(a: &Args, path: &Path, v: &Volume) -> Result<(Volume, &'static str)> {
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
        let v = image::read_volume(p, &opts)?;
        if let Some(first) = phis.first().map(|x: &(Volume, &str)| &x.0) {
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
    std::fs::create_dir_all(&a.out).map_err(|e| Error::io(&a.out, e))?;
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

fn to2<const D: usize>(s: &Surface<D>) -> Surface<2> {
    Surface {
        points: s
            .points
            .iter()
            .map(|p| Point::<2>::new(p[0], p[1]))
            .collect(),
        facets: s.facets.clone(),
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

fn run_d<const D: usize>(a: &Args, phis: &[(Volume, &'static str)]) -> Result<()>
where
    Dim<D>: Dimension<D> + Contour<D>,
{
    let contour =
        |t: usize| levelset::contour::<D>(&phis[t].0, 0.0).map_err(|e| e.in_file(&a.inputs[t]));
    let sample = |s: Surface<D>| -> Result<Surface<D>> {
        if D != 2 {
            return Ok(s);
        }
        let s2 = to2(&s);
        let r = match a.method {
            Method::NormalFlow => boundary::resample(&s2, a.vertices)?,
            Method::Stride => boundary::stride(&s2, a.start, a.stride)?,
        };
        Ok(from2(&r))
    };
    let mut surfaces = vec![sample(contour(0)?)?];
    let params = CarryParams {
        tolerance: a.tolerance,
        ..CarryParams::default()
    };
    let mut lines = Vec::new();
    lines.push(format!(
        "time 0 ({}, {}): {} components, {} vertices",
        a.inputs[0].display(),
        phis[0].1,
        surfaces[0].components().1,
        surfaces[0].points.len()
    ));
    for t in 1..phis.len() {
        let name = a.inputs[t].display();
        let s = match a.method {
            Method::NormalFlow => {
                let ev = EvolveParams {
                    patience: a.patience,
                    ..EvolveParams::default()
                };
                let r = levelset::evolve_to_target(&phis[t - 1].0, &phis[t].0, &ev)
                    .map_err(|e| e.in_file(&a.inputs[t]))?;
                let c = boundary::carry(&surfaces[t - 1], &phis[t].0, &params)
                    .map_err(|e| e.in_file(&a.inputs[t]))?;
                lines.push(format!(
                    "time {t} ({name}, {}): evolution {} iterations (symmetric difference {} -> \
                     {} voxels); {} vertices carried, max residual {:.4} voxels, spacing ratio \
                     {:.3}",
                    phis[t].1,
                    r.iterations,
                    r.history[0],
                    r.history[r.iterations],
                    c.surface.points.len(),
                    c.max_residual,
                    c.spacing_ratio
                ));
                c.surface
            }
            Method::Stride => {
                let s = sample(contour(t)?)?;
                if s.points.len() != surfaces[0].points.len()
                    || s.components().1 != surfaces[0].components().1
                {
                    return Err(Error::bad_file(
                        &a.inputs[t],
                        format!(
                            "the stride rule gives {} vertices in {} components here but {} in \
                             {} at time 0",
                            s.points.len(),
                            s.components().1,
                            surfaces[0].points.len(),
                            surfaces[0].components().1
                        ),
                    ));
                }
                lines.push(format!("time {t} ({name}): {} vertices", s.points.len()));
                s
            }
        };
        surfaces.push(s);
    }
    for (t, s) in surfaces.iter().enumerate() {
        write_atomic(&a.out.join(format!("boundary_{t:03}.csv")), &points_csv(s))?;
        let ids: Vec<f64> = (0..s.points.len()).map(|i| i as f64).collect();
        crate::io::write_vtp(
            &a.out.join(format!("boundary_{t:03}.vtp")),
            s,
            &crate::io::Fields::default().point("id", ids, 1),
        )?;
        if t > 0 {
            let csv = movement_csv(&surfaces[t - 1], s);
            write_atomic(
                &a.out.join(format!("movement_{:03}_{t:03}.csv", t - 1)),
                &csv,
            )?;
        }
    }
    if !a.quiet {
        for l in lines {
            println!("{l}");
        }
        println!("-> {}", a.out.display());
    }
    Ok(())
}

fn points_csv<const D: usize>(s: &Surface<D>) -> String {
    let mut out = String::from(if D == 2 { "id,x,y\n" } else { "id,x,y,z\n" });
    for (i, p) in s.points.iter().enumerate() {
        let _ = write!(out, "{i}");
        for c in p.iter() {
            let _ = write!(out, ",{c}");
        }
        out.push('\n');
    }
    out
}

fn movement_csv<const D: usize>(a: &Surface<D>, b: &Surface<D>) -> String {
    let mut out = String::from(if D == 2 {
        "id,dx,dy,distance\n"
    } else {
        "id,dx,dy,dz,distance\n"
    });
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

/// Writes `text` atomically (temporary name, then rename).
fn write_atomic(path: &Path, text: &str) -> Result<()> {
    crate::io::write_atomic(path, |w| w.write_all(text.as_bytes()))
}
