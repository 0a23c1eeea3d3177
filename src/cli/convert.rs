//! `ventrack convert IN OUT`: between mesh formats (.vtu, .vtk, .vtk.gz in; .vtu, .vtk out) and
//! surface formats (.vtp, .obj, legacy .vtk / .vtk.gz POLYDATA); the output keeps the input's
//! kind, except that a mesh written as .vtp or .obj gives its boundary facets.

use super::args::{lower_name, same_existing_file};
use super::fields::quality_fields;
use crate::geometry::{Dim, Dimension, Mesh, Surface};
use crate::io::{self, AnyMesh, AnySurface, Fields, LegacyData, ReadOptions, VtuOptions};
use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// Arguments of `ventrack convert`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Input: a mesh (.vtu, or a legacy .vtk / .vtk.gz unstructured grid) or a surface (.vtp,
    /// .obj, or a legacy .vtk / .vtk.gz POLYDATA).
    pub input: PathBuf,
    // Output, format by extension: .vtu or .vtk for a mesh; .vtp, .obj or .vtk (POLYDATA) for a
    // surface. A mesh written as .vtp or .obj gives its boundary and interface facets.
    #[command(flatten)]
    pub target: super::args::OutputFile,
    /// The resolved output (`-o` or the positional one).
    #[arg(skip)]
    pub output: PathBuf,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
    /// Add the cell arrays `inverse_mean_ratio` and `inverted` to a mesh output.
    #[arg(long)]
    pub quality: bool,
    /// Compress the arrays of a .vtu output with zlib (the default; kept for older scripts).
    #[arg(long, hide = true, conflicts_with = "uncompressed")]
    pub compress: bool,
    /// Write the arrays of a .vtu output uncompressed (the default is zlib).
    #[arg(long)]
    pub uncompressed: bool,
    /// Flip negatively oriented cells of a mesh with mixed orientation instead of failing.
    #[arg(long)]
    pub fix_orientation: bool,
    /// Store this time value in the output (`TimeValue` field array of a .vtu or .vtp; legacy
    /// .vtk and .obj files carry none).
    #[arg(long)]
    pub time: Option<f64>,
}

/// The lower-case extension, `vtk.gz` kept whole.
fn ext(path: &Path) -> String {
    let name = lower_name(path);
    if name.ends_with(".vtk.gz") {
        "vtk.gz".into()
    } else {
        name.rsplit_once('.')
            .map(|(_, e)| e.to_string())
            .unwrap_or_default()
    }
}

/// Runs `ventrack convert`.
pub fn run(mut args: Args) -> Result<()> {
    args.output = args.target.resolve()?;
    let out_ext = ext(&args.output);
    if !["vtu", "vtk", "vtp", "obj"].contains(&out_ext.as_str()) {
        return Err(Error::BadInput(format!(
            "{}: unknown output format (expected .vtu, .vtk, .vtp or .obj)",
            args.output.display()
        )));
    }
    if same_existing_file(&args.input, &args.output) {
        return Err(Error::BadInput(format!(
            "{}: the output would overwrite the input",
            args.output.display()
        )));
    }
    let opts = ReadOptions {
        fix_orientation: args.fix_orientation,
    };
    let input = match ext(&args.input).as_str() {
        "vtp" | "obj" => LegacyData::Surface(io::read_surface(&args.input)?),
        "vtk" | "vtk.gz" => io::read_legacy_vtk_any(&args.input, &opts)?,
        _ => LegacyData::Mesh(io::read_mesh(&args.input, &opts)?),
    };
    match input {
        LegacyData::Surface(s) => {
            if out_ext == "vtu" {
                return Err(Error::BadInput(format!(
                    "{}: a surface cannot be converted to a volume mesh (.{out_ext}); mesh it \
                     with `ventrack mesh --boundary`",
                    args.input.display()
                )));
            }
            let fields = Fields {
                time: args.time,
                ..Fields::default()
            };
            match s {
                AnySurface::D2(s) => io::write_surface(&args.output, &s, &fields),
                AnySurface::D3(s) => io::write_surface(&args.output, &s, &fields),
            }
        }
        LegacyData::Mesh(m) => {
            let surface_out = out_ext == "vtp" || out_ext == "obj";
            match m {
                AnyMesh::D2(m) => write_mesh_as(&args, &m, surface_out),
                AnyMesh::D3(m) => write_mesh_as(&args, &m, surface_out),
            }
        }
    }
}

fn write_mesh_as<const D: usize>(args: &Args, mesh: &Mesh<D>, surface_out: bool) -> Result<()>
where
    Dim<D>: Dimension<D>,
{
    if surface_out {
        let (s, bid) = boundary_surface(mesh)?;
        let mut fields = Fields::default().point("boundary_id", bid, 1);
        fields.time = args.time;
        return io::write_surface(&args.output, &s, &fields);
    }
    let mut fields = if args.quality {
        quality_fields(mesh)
    } else {
        Fields::default()
    };
    fields.time = args.time;
    let opts = VtuOptions {
        compress: !args.uncompressed,
    };
    io::write_mesh(&args.output, mesh, &fields, &opts)
}

/// The boundary and interface facets of a mesh as a surface on the points they use (renumbered
/// in order of first use), with each kept point's `boundary_id`.
pub fn boundary_surface<const D: usize>(mesh: &Mesh<D>) -> Result<(Surface<D>, Vec<f64>)>
where
    Dim<D>: Dimension<D>,
{
    let facets = mesh.boundary_facets();
    let mut new_index = vec![u32::MAX; mesh.n_points()];
    let mut points = Vec::new();
    let mut bid = Vec::new();
    let facets: Vec<u32> = facets
        .iter()
        .map(|&v| {
            let slot = &mut new_index[v as usize];
            if *slot == u32::MAX {
                *slot = points.len() as u32;
                points.push(mesh.points[v as usize]);
                bid.push(f64::from(mesh.boundary_id[v as usize]));
            }
            *slot
        })
        .collect();
    let s = Surface::new(points, facets)?;
    Ok((s, bid))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Point;

    #[test]
    fn boundary_of_two_triangles_is_a_closed_loop() {
        let p = vec![
            Point::<2>::new(0.0, 0.0),
            Point::<2>::new(1.0, 0.0),
            Point::<2>::new(1.0, 1.0),
            Point::<2>::new(0.0, 1.0),
        ];
        let m = Mesh::<2>::new(p, vec![0, 1, 2, 0, 2, 3], None, false).unwrap();
        let (s, bid) = boundary_surface(&m).unwrap();
        assert_eq!(s.n_facets(), 4);
        assert!(s.is_closed_and_oriented());
        assert!((s.enclosed_measure() - 1.0).abs() < 1e-15);
        assert!(bid.iter().all(|&b| b >= 1.0));
        assert_eq!(ext(Path::new("a/B.VTK.GZ")), "vtk.gz");
    }
}
