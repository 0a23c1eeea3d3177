//! `ventrack mesh`: the initial mesh of the pre-treatment domain from its boundary. A 2D input
//! (polylines, a single-slice mask) is meshed with triangles by constrained Delaunay refinement;
//! a 3D input (a mask or level-set volume, a closed triangle surface) is filled with tetrahedra
//! by isosurface stuffing. The input decides which, so one command serves both.

use super::args::{check_not_input, lower_name, parse_spacing_one_or_three};
use super::fields::inverse_mean_ratio;
use crate::geometry::{simplex_angles, Dim, Dimension, Mesh, Surface};
use crate::image::Volume;
use crate::io::AnySurface;
use crate::io::{self, VolumeReadOptions as ReadOptions};
use crate::meshing::{
    self, triangulate, Domain, GridLevelSet, RegionMode, SmallAngleCause, StuffingOptions,
    TriangulateOptions, TriangulateReport,
};
use crate::quality::QualityStats;
use crate::{Error, Result};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The name [`run_3d`] gives the meshing's [`RegionMode`] (`--regions`); one type, two names
/// until that function says `RegionMode` itself.
type Regions = RegionMode;

/// Arguments of `ventrack mesh`.
#[derive(Debug, clap::Args)]
#[command(
    after_long_help = "2D OR 3D: the boundary file decides. CSV polylines, VTP/OBJ lines and \
single-slice mask images give a 2D triangle mesh (constrained Delaunay refinement with \
--min-angle, --max-area or --size, --grade). Volumes (NIfTI, .vti, TIFF stacks, folders or \
globs of slices, DICOM series) and closed triangle surfaces (.obj/.vtp/.vtk) give a 3D tetrahedral \
mesh by isosurface stuffing on a body-centred cubic lattice of spacing --size: its dihedral \
angles lie in 10.7..164.8 degrees (the uniform lattice's bound). With --grade G > 0 (the \
default is 0.5 in 3D; --grade 0 gives the uniform lattice) the lattice stays uniform along the surface and coarsens inside by octree levels (cells up to 32 \
times --size) where the size h + G d allows, d the distance to the surface; the boundary is \
then the uniform lattice's and the cells away from it have dihedral angles in 30..144.74 \
degrees (with --regions csf both surfaces lie in the uniform band). A 3D volume is a mask (inside > 0.5) or a level set \
(negative inside, world units); a surface's inside is given by the even-odd rule, so nested \
shells make a cavity. In 3D the ventricles are a second volume or surface (--ventricles); in 2D \
they are the inner loops of the boundary.\n\nSURFACES (3D): triangles only (polygons with \
more vertices are refused: triangulate first): OBJ faces, VTP Polys, legacy VTK (.vtk or \
.vtk.gz, ASCII or binary, file versions up to 5.1) POLYDATA POLYGONS or an UNSTRUCTURED_GRID of \
triangles. A surface must be closed (every edge shared by exactly two triangles) and must not \
intersect itself (exact test; triangles sharing a vertex or an edge may meet only there): \
otherwise exit 2, naming the file and an open edge, or two crossing triangles (counted from 0) \
and a point where they meet.\n\nBOUNDARY FORMAT (CSV): a header line 'loop,x,y', \
then one row per point in loop order; the rows of a loop are consecutive and share its integer \
label; each loop is closed implicitly; '#' lines are comments. Outer boundaries run \
counter-clockwise, ventricles (holes) clockwise (or pass --fix-orientation).\n\nOUTPUT: a VTU \
(or legacy .vtk) with point data 'boundary_id' (0 interior, k >= 1 the boundary component: \
these vertices are prescribed) and cell data 'region' and 'inverse_mean_ratio'. Regions: 0 \
tissue, 1 CSF (2D and 3D). In 2D the input points are the first points of the mesh, in \
input order."
)]
pub struct Args {
    /// The domain. 2D: a CSV polyline file (see below), VTP / OBJ / VTK polylines (lines), or a
    /// mask image (.png, .tif, .nii[.gz], one slice) whose nonzero pixels are the tissue, traced by
    /// marching squares (enclosed zero regions are the ventricles). 3D: a mask or level-set
    /// volume (.nii[.gz], .vti, a TIFF stack, a folder or glob of slices, a DICOM folder), or a
    /// closed triangle surface (.obj, .vtp, legacy .vtk / .vtk.gz).
    #[arg(long)]
    pub boundary: PathBuf,
    /// 3D only: the ventricles as a mask or level-set volume or a closed surface, a cavity in
    /// the domain (--regions holes/cavity) or a CSF region (--regions csf, the domain is then
    /// the union of the boundary's domain and the ventricles).
    #[arg(long)]
    pub ventricles: Option<PathBuf>,
    /// Pixel or voxel size for formats that carry none (PNG, TIFF): one number, or sx,sy,sz
    /// (default 1).
    #[arg(long, value_parser = parse_spacing_one_or_three)]
    pub spacing: Option<[f64; 3]>,
    /// 2D only: minimum angle in degrees (Triangle's q; at most 34; default 30). In 3D the
    /// lattice fixes the angles.
    #[arg(long)]
    pub min_angle: Option<f64>,
    /// 2D only: largest triangle area at the ventricles (Triangle's a). Default: the
    /// equilateral triangle on the median ventricle boundary segment.
    #[arg(long, conflicts_with = "size")]
    pub max_area: Option<f64>,
    /// 2D: target edge length at the ventricles (instead of --max-area). 3D: the finest
    /// lattice spacing in world units (default the smallest voxel size, as a scenario's
    /// `[mesh] size`; a sixteenth of the box's smallest side for a surface).
    #[arg(long)]
    pub size: Option<f64>,
    /// Grading: the edge length grows by G per unit of distance from the boundary (0:
    /// uniform). In 3D the lattice coarsens by octree levels inside the domain. Default: a
    /// scenario's `[mesh] grade`, 0.3 in 2D and 0.5 in 3D.
    #[arg(long, value_name = "G")]
    pub grade: Option<f64>,
    /// Ventricles as holes or as a CSF region (`cavity`, the 3D name, is the same as `holes`).
    #[arg(long, value_enum, default_value_t = TriangulateOptions::default().regions)]
    pub regions: RegionMode,
    /// 2D only: allow Steiner points on boundary segments (their targets are interpolated
    /// along them).
    #[arg(long)]
    pub split_boundary: bool,
    /// 2D only: orient the loops by their nesting instead of requiring CCW outer / CW hole
    /// loops.
    #[arg(long)]
    pub fix_orientation: bool,
    /// 3D only: keep cells with all four vertices on the boundary (by default interior edges of
    /// such cells are split so that every cell has a free vertex for FEMWARP).
    #[arg(long)]
    pub no_split: bool,
    /// 2D only: upper limit on the number of vertices (exit 1 when hit; default 20000000).
    #[arg(long)]
    pub max_vertices: Option<usize>,
    /// Output mesh (.vtu, or legacy .vtk).
    #[arg(short, long)]
    pub out: PathBuf,
    /// Also write the report (counts, quality, time; in 2D the small-angle cells) as JSON.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// `-q`: no summary on standard output; `--json`: the summary as the `--report` JSON.
    #[command(flatten)]
    pub print: super::args::Print,
    /// Replace an existing output.
    #[arg(long)]
    pub force: bool,
}

/// A boundary file as read: what it holds decides between 2D and 3D meshing.
enum Input {
    /// Loops in the plane (polylines, or a traced single-slice mask).
    Loops(Surface<2>),
    /// A closed (to be checked) triangle surface.
    Closed(Surface<3>),
    /// A mask or level-set volume with more than one slice.
    Volume(Volume),
}

/// Reads a boundary or ventricle file and tells 2D from 3D: CSV polylines are 2D; VTP/OBJ/legacy
/// VTK files are 2D with lines and 3D with triangles; images and volumes are 2D with one slice.
fn read_input(path: &Path, spacing: Option<[f64; 3]>) -> Result<Input> {
    let name = lower_name(path);
    let ext = if name.ends_with(".vtk.gz") {
        "vtk"
    } else {
        name.rsplit_once('.').map(|(_, e)| e).unwrap_or("")
    };
    let is_pattern = name.contains('*') || name.contains('?');
    if !is_pattern && !path.is_dir() {
        match ext {
            "csv" => return crate::io::read_polyline_csv(path).map(Input::Loops),
            "vtp" | "obj" | "vtk" => {
                return Ok(match crate::io::read_surface(path)? {
                    AnySurface::D2(s) => Input::Loops(s),
                    AnySurface::D3(s) => Input::Closed(s),
                })
            }
            "png" | "tif" | "tiff" | "nii" | "gz" | "vti" | "dcm" => {}
            "" if path.exists() => {}
            _ => {
                return Err(Error::bad_file(
                    path,
                    "unknown boundary format: expected .csv, .vtp, .obj or .vtk polylines (2D), \
                     a closed .obj, .vtp or .vtk triangle surface (3D), or a mask or level-set \
                     image or volume (.png, .tif, .nii, .nii.gz, .vti, .dcm, a folder or a glob)",
                ))
            }
        }
    }
    let vol = io::read_volume(path, &ReadOptions { spacing })?;
    if vol.is_2d() {
        trace_mask(path, &vol).map(Input::Loops)
    } else {
        Ok(Input::Volume(vol))
    }
}

/// Traces a 2D mask image: nonzero pixels are the domain (tissue), zero regions enclosed by it
/// are the ventricles; the loops are the marching-squares contour of the mask (pixel-edge
/// midpoints), outer boundaries counter-clockwise and holes clockwise, in world coordinates.
fn trace_mask(path: &Path, vol: &Volume) -> Result<Surface<2>> {
    if !vol.data.iter().any(|&v| v > 0.0) {
        return Err(Error::bad_file(
            path,
            "empty mask: no nonzero pixel, nothing to mesh",
        ));
    }
    let phi = vol.with_data(
        vol.data
            .iter()
            .map(|&v| if v > 0.0 { -0.5 } else { 0.5 })
            .collect(),
    );
    crate::levelset::marching_squares(&phi, 0.0).map_err(|e| e.in_file(path))
}

/// Writes the mesh (.vtu or .vtk) with its per-cell inverse mean ratio.
fn write_mesh<const D: usize>(path: &Path, mesh: &Mesh<D>) -> Result<()>
where
    Dim<D>: Dimension<D>,
{
    crate::io::write_mesh(
        path,
        mesh,
        &inverse_mean_ratio(mesh),
        &crate::io::VtuOptions::default(),
    )
}

/// Writes the JSON report atomically.
fn write_report(path: &Path, json: &serde_json::Value) -> Result<()> {
    let text = serde_json::to_string_pretty(json)
        .map_err(|e| Error::Failed(format!("cannot encode the report: {e}")))?;
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, text).map_err(|e| Error::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}

/// The report: written to `--report`, printed with `--json`.
fn summary(args: &Args, json: &serde_json::Value) -> Result<()> {
    if let Some(path) = &args.report {
        write_report(path, json)?;
    }
    args.print.json(|| json.clone())
}

/// The quality statistics with the angle range filled in even when cells are inverted
/// (QualityStats leaves the angles to the caller then).
fn stats_with_angles<const D: usize>(mesh: &Mesh<D>) -> QualityStats
where
    Dim<D>: Dimension<D>,
{
    let mut stats = QualityStats::of(mesh);
    if !stats.min_angle.is_finite() {
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        for c in 0..mesh.n_cells() {
            let (a, b) = simplex_angles(&mesh.cell_points(c)[..D + 1]);
            lo = lo.min(a);
            hi = hi.max(b);
        }
        stats.min_angle = lo;
        stats.max_angle = hi;
    }
    stats
}

/// Fails when a flag of the other dimension was given, naming it and the input.
fn reject_flags(path: &Path, dim: &str, flags: &[(&str, bool)]) -> Result<()> {
    match flags.iter().find(|(_, given)| *given) {
        None => Ok(()),
        Some((flag, _)) => Err(Error::BadInput(format!(
            "{flag} does not apply to {}, a {dim} input",
            path.display()
        ))),
    }
}

/// Runs `ventrack mesh`: reads the boundary and meshes it in 2D or 3D.
pub fn run(args: Args) -> Result<()> {
    let mut inputs = vec![args.boundary.as_path()];
    if let Some(v) = &args.ventricles {
        inputs.push(v.as_path());
    }
    if let Some(r) = &args.report {
        check_not_input(r, &inputs)?;
    }
    check_not_input(&args.out, &inputs)?;
    super::args::refuse_existing(&args.out, args.force)?;
    let name = lower_name(&args.out);
    if !(name.ends_with(".vtu") || name.ends_with(".vtk")) {
        return Err(Error::BadInput(format!(
            "{}: unknown mesh output format (expected .vtu or .vtk)",
            args.out.display()
        )));
    }
    if let Some(h) = args.size {
        if !(h > 0.0 && h.is_finite()) {
            return Err(Error::BadInput(format!("--size {h} must be positive")));
        }
    }
    if let Some(g) = args.grade.filter(|g| !(*g >= 0.0 && g.is_finite())) {
        return Err(Error::BadInput(format!(
            "--grade {g} must be a non-negative number"
        )));
    }
    match read_input(&args.boundary, args.spacing)? {
        Input::Loops(s) => {
            reject_flags(
                &args.boundary,
                "2D",
                &[
                    (
                        "--ventricles (in 2D the ventricles are the inner loops)",
                        args.ventricles.is_some(),
                    ),
                    ("--no-split", args.no_split),
                ],
            )?;
            run_2d(&args, s)
        }
        input => {
            reject_flags(
                &args.boundary,
                "3D",
                &[
                    (
                        "--min-angle (in 3D the lattice bounds the dihedral angles)",
                        args.min_angle.is_some(),
                    ),
                    ("--max-area (in 3D use --size)", args.max_area.is_some()),
                    ("--split-boundary", args.split_boundary),
                    ("--fix-orientation", args.fix_orientation),
                    ("--max-vertices", args.max_vertices.is_some()),
                ],
            )?;
            run_3d(&args, input)
        }
    }
}

/// The grading in dimension `dim`: `--grade`, else the scenario's default for `dim`.
fn grade(args: &Args, dim: usize) -> f64 {
    let config = crate::pipeline::MeshConfig {
        grade: args.grade,
        ..Default::default()
    };
    config.grade(dim)
}

/// Counts of small-angle cells by cause, for the summary.
fn cause_counts(r: &TriangulateReport) -> [(&'static str, usize); 5] {
    let mut c = [
        ("input_corner", 0),
        ("narrow_gap", 0),
        ("boundary_segment", 0),
        ("near_boundary", 0),
        ("interior", 0),
    ];
    for a in &r.small_angles {
        let k = match a.cause {
            SmallAngleCause::InputCorner { .. } => 0,
            SmallAngleCause::NarrowGap => 1,
            SmallAngleCause::BoundarySegment => 2,
            SmallAngleCause::NearBoundary => 3,
            SmallAngleCause::Interior => 4,
        };
        c[k].1 += 1;
    }
    c
}

/// Peak bytes per triangle of a uniform 2D refinement (spade's triangulation with its edges,
/// the mesh and its quality table; about 110 were measured on a 10,000-point circle).
const BYTES_PER_TRIANGLE: u128 = 100;

/// A uniform mesh of the loops `s` has at least (domain area) / (largest triangle area)
/// triangles: refused before refinement when that many do not fit the memory budget. The
/// default area is bounded below by the equilateral triangle on the longest segment.
fn check_uniform_budget(path: &Path, s: &Surface<2>, max_area: Option<f64>) -> Result<()> {
    let (mut twice_area, mut longest) = (0.0f64, 0.0f64);
    for f in s.facets.chunks_exact(2) {
        let (a, b) = (s.points[f[0] as usize], s.points[f[1] as usize]);
        twice_area += a.x * b.y - a.y * b.x;
        longest = longest.max((b - a).norm());
    }
    let cell = max_area.unwrap_or(TriangulateOptions::area_for_size(longest));
    let at_least = 0.5 * twice_area.abs() / cell;
    if !(at_least.is_finite() && cell > 0.0) {
        return Ok(());
    }
    crate::budget::check(
        || {
            format!(
                "{}: a uniform mesh of area {:.4e} with triangles of at most {cell:.4e} \
                 (at least {at_least:.3e} triangles; give a larger --size or --max-area, or \
                 --grade)",
                path.display(),
                0.5 * twice_area.abs()
            )
        },
        at_least as u128,
        BYTES_PER_TRIANGLE,
    )?;
    Ok(())
}

/// Meshes 2D loops with triangles (constrained Delaunay refinement).
fn run_2d(args: &Args, mut surface: Surface<2>) -> Result<()> {
    if args.fix_orientation {
        surface = Domain::orient_loops(&surface).map_err(|e| e.in_file(&args.boundary))?;
    }
    let defaults = TriangulateOptions::default();
    let min_angle = args.min_angle.unwrap_or(defaults.min_angle);
    let max_area = (args.max_area).or(args.size.map(TriangulateOptions::area_for_size));
    let grade = grade(args, 2);
    if grade == 0.0 {
        check_uniform_budget(&args.boundary, &surface, max_area)?;
    }
    let opts = TriangulateOptions {
        min_angle,
        max_area,
        grade,
        regions: args.regions,
        split_boundary: args.split_boundary,
        max_vertices: args.max_vertices.unwrap_or(defaults.max_vertices),
    };
    let t0 = Instant::now();
    let report = triangulate(&surface, &opts).map_err(|e| e.in_file(&args.boundary))?;
    let seconds = t0.elapsed().as_secs_f64();
    let mesh = &report.mesh;
    let stats = stats_with_angles(mesh);
    write_mesh(&args.out, mesh)?;
    let causes = cause_counts(&report);
    let json = serde_json::json!({
        "dimension": 2,
        "vertices": mesh.n_points(),
        "cells": mesh.n_cells(),
        "input_points": report.input_points,
        "boundary_steiner": report.boundary_steiner.len(),
        "splits": report.splits,
        "passes": report.passes,
        "all_prescribed": report.all_prescribed.len(),
        "size": report.size,
        "seconds": seconds,
        "quality": stats,
        "small_angles": causes.iter().map(|(k, v)| (k.to_string(), *v)).collect::<std::collections::BTreeMap<_, _>>(),
    });
    summary(args, &json)?;
    if args.print.text() {
        let mut out = std::io::stdout().lock();
        let _ = writeln!(
            out,
            "{}: {} vertices ({} input, {} on boundary segments), {} triangles in {:.3} s",
            args.out.display(),
            mesh.n_points(),
            report.input_points,
            report.boundary_steiner.len(),
            mesh.n_cells(),
            seconds
        );
        let _ = writeln!(
            out,
            "angles {:.2}..{:.2} deg; inverse mean ratio min {:.5} avg {:.5} max {:.4}",
            stats.min_angle, stats.max_angle, stats.min, stats.avg, stats.max
        );
        if !report.small_angles.is_empty() {
            let list: Vec<String> = causes
                .iter()
                .filter(|(_, v)| *v > 0)
                .map(|(k, v)| format!("{v} {k}"))
                .collect();
            let _ = writeln!(
                out,
                "{} cells below {} deg, forced by the input: {}",
                report.small_angles.len(),
                min_angle,
                list.join(", ")
            );
        }
        if !report.all_prescribed.is_empty() {
            let _ = writeln!(
                out,
                "{} cells have only prescribed vertices (all edges on the boundary)",
                report.all_prescribed.len()
            );
        }
    }
    Ok(())
}

/// The default lattice spacing for a surface: a sixteenth of its box's smallest side.
fn default_surface_size(s: &Surface<3>) -> f64 {
    let mut lo = s.points.first().copied().unwrap_or_default();
    let mut hi = lo;
    for p in &s.points {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    (hi - lo).min() / 16.0
}

/// The grid level set of a closed surface for lattice spacing `size`: voxels of `size / 2`,
/// exact distances within `2 size` (longer than every lattice edge), padded beyond the band.
fn surface_grid(path: &Path, s: &Surface<3>, size: f64) -> Result<Volume> {
    meshing::surface_level_set(s, 0.5 * size, 2.0 * size, 6).map_err(|e| e.in_file(path))
}

/// The level set of a 3D input on its grid (a mask becomes a signed distance) and the lattice
/// spacing: `size` if given, else the input's default.
fn level_set_3d(path: &Path, input: Input, size: Option<f64>) -> Result<(Volume, f64)> {
    match input {
        Input::Loops(_) => Err(Error::bad_file(
            path,
            "a 2D boundary (loops) where a 3D volume or closed surface is needed",
        )),
        Input::Closed(s) => {
            let h = size.unwrap_or_else(|| default_surface_size(&s));
            Ok((surface_grid(path, &s, h)?, h))
        }
        Input::Volume(v) => {
            let voxel = v.spacing.iter().cloned().fold(f64::INFINITY, f64::min);
            let h = size.unwrap_or_else(|| crate::pipeline::MeshConfig::default().size_3d(voxel));
            let phi = match meshing::volume_level_set(&v).map_err(|e| e.in_file(path))? {
                std::borrow::Cow::Borrowed(_) => None,
                std::borrow::Cow::Owned(phi) => Some(phi),
            };
            Ok((phi.unwrap_or(v), h))
        }
    }
}

/// Fills a 3D domain with tetrahedra by isosurface stuffing.
fn run_3d(args: &Args, input: Input) -> Result<()> {
    let b = &args.boundary;
    let (bphi, size) = level_set_3d(b, input, args.size)?;
    let outer = GridLevelSet::new(&bphi).map_err(|e| e.in_file(b))?;
    let opts = StuffingOptions {
        size,
        split_prescribed: !args.no_split,
        grade: grade(args, 3),
        ..Default::default()
    };
    let t0 = Instant::now();
    // The ventricles are sampled with the boundary's lattice spacing.
    let vphi = match &args.ventricles {
        Some(vp) => Some(level_set_3d(vp, read_input(vp, args.spacing)?, Some(size))?.0),
        None => None,
    };
    let inner = match (&args.ventricles, &vphi) {
        (Some(vp), Some(v)) => Some(GridLevelSet::new(v).map_err(|e| e.in_file(vp))?),
        _ => None,
    };
    let regions = match args.regions {
        Regions::Holes => RegionMode::Holes,
        Regions::Csf => RegionMode::Csf,
    };
    let ventricles = inner.as_ref().zip(vphi.as_ref());
    let mesh: Mesh<3> = meshing::stuff_with_ventricles(&outer, ventricles, regions, &opts)
        .map_err(|e| match (e, &args.ventricles) {
            (Error::Meshing(c @ meshing::MeshingError::CsfReachesOutside { .. }), Some(vp)) => {
                Error::bad_file(
                    vp,
                    format!(
                        "{c}, at any size. Close the brain mask (`ventrack segment \
                         --brain-closing R`) or mesh the ventricles as a cavity (`--regions \
                         cavity`)"
                    ),
                )
            }
            (e, _) => e.in_file(b),
        })?;
    let seconds = t0.elapsed().as_secs_f64();
    let stats = stats_with_angles(&mesh);
    write_mesh(&args.out, &mesh)?;
    let all_prescribed = meshing::count_all_prescribed(&mesh);
    let json = serde_json::json!({
        "dimension": 3,
        "vertices": mesh.n_points(),
        "cells": mesh.n_cells(),
        "boundary_vertices": mesh.prescribed().len(),
        "all_prescribed": all_prescribed,
        "size": size,
        "seconds": seconds,
        "quality": stats,
    });
    summary(args, &json)?;
    if args.print.text() {
        // The crosscheck script reads the stuffing time from "..., T s;".
        println!(
            "{}: {} tetrahedra, {} points ({} on the boundary), size {size}, {seconds:.2} s; \
             dihedral {:.2}..{:.2} deg, inverse mean ratio min {:.3} avg {:.3} max {:.3}; \
             {all_prescribed} cells with all vertices prescribed -> {}",
            b.display(),
            mesh.n_cells(),
            mesh.n_points(),
            mesh.prescribed().len(),
            stats.min_angle,
            stats.max_angle,
            stats.min,
            stats.avg,
            stats.max,
            args.out.display()
        );
    }
    Ok(())
}
