//! `ventrack quality MESH`: the inverse mean ratio statistics of the paper's tables, as a table
//! or JSON, optionally a PNG histogram and a copy of the mesh carrying the per-cell quality.

use super::args::same_existing_file;
use super::fields::quality_fields;
use crate::geometry::{Dim, Dimension, Mesh};
use crate::io::{self, AnyMesh, ReadOptions, VtuOptions};
use crate::quality::{QualityStats, HISTOGRAM_EDGES};
use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// Arguments of `ventrack quality`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The mesh (.vtu, .vtk or .vtk.gz).
    pub mesh: PathBuf,
    /// Draw the histogram of the inverse mean ratio into this PNG file.
    #[arg(long, value_name = "OUT.png")]
    pub histogram: Option<PathBuf>,
    /// Write the mesh with cell arrays `inverse_mean_ratio` and `inverted` (.vtu or .vtk).
    #[arg(long, value_name = "OUT.vtu")]
    pub write: Option<PathBuf>,
    /// Flip negatively oriented cells of a mesh with mixed orientation instead of failing.
    #[arg(long)]
    pub fix_orientation: bool,
    /// Replace existing outputs (`--write`, `--histogram`).
    #[arg(long)]
    pub force: bool,
    /// `-q`: only write (`--write`, `--histogram`) or only check the mesh; `--json`: the
    /// statistics as JSON.
    #[command(flatten)]
    pub print: super::args::Print,
}

/// Runs `ventrack quality`.
pub fn run(args: Args) -> Result<()> {
    for out in [&args.write, &args.histogram].into_iter().flatten() {
        if same_existing_file(&args.mesh, out) {
            return Err(Error::BadInput(format!(
                "{}: the output would overwrite the input",
                out.display()
            )));
        }
        super::args::refuse_existing(out, args.force)?;
    }
    let opts = ReadOptions {
        fix_orientation: args.fix_orientation,
    };
    match io::read_mesh(&args.mesh, &opts)? {
        AnyMesh::D2(m) => report(&args, &m),
        AnyMesh::D3(m) => report(&args, &m),
    }
}

fn report<const D: usize>(args: &Args, mesh: &Mesh<D>) -> Result<()>
where
    Dim<D>: Dimension<D>,
{
    let s = QualityStats::of(mesh);
    if let Some(out) = &args.write {
        io::write_mesh(out, mesh, &quality_fields(mesh), &VtuOptions::default())?;
    }
    if let Some(png) = &args.histogram {
        let name = args.mesh.file_name().unwrap_or_default().to_string_lossy();
        crate::report::quality_histogram(png, &s.histogram, &name)?;
    }
    if args.print.quiet {
        return Ok(());
    }
    if args.print.json {
        args.print.json(|| {
            serde_json::json!({
                "file": args.mesh.display().to_string(),
                "dimension": D,
                "points": mesh.n_points(),
                "stats": s,
                "histogram_edges": HISTOGRAM_EDGES,
            })
        })
    } else {
        super::args::print_out(&table(&args.mesh, D, mesh.n_points(), &s))
    }
}

/// The statistics as a text table.
fn table(path: &Path, d: usize, points: usize, s: &QualityStats) -> String {
    let angle = if d == 2 { "angle" } else { "dihedral angle" };
    let mut t = format!(
        "{}: {d}D, {} cells, {points} points\n\
         inverse mean ratio over the valid cells (1 = equilateral):\n\
         {:>12} {:>12} {:>12} {:>12} {:>12}\n\
         {:>12.6} {:>12.6} {:>12.6} {:>12.6} {:>12.6}\n\
         inverted cells: {}\n\
         {angle}: min {:.3} deg, max {:.3} deg\n\
         histogram:\n",
        path.display(),
        s.cells,
        "min",
        "avg",
        "rms",
        "max",
        "std",
        s.min,
        s.avg,
        s.rms,
        s.max,
        s.std,
        s.inverted,
        s.min_angle,
        s.max_angle
    );
    for (i, n) in s.histogram.iter().enumerate() {
        let label = if i + 1 < HISTOGRAM_EDGES.len() {
            format!("[{:.1}, {:.1})", HISTOGRAM_EDGES[i], HISTOGRAM_EDGES[i + 1])
        } else {
            format!(">= {:.1}", HISTOGRAM_EDGES[i])
        };
        t.push_str(&format!("  {label:<12} {n}\n"));
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_lists_every_bin() {
        let s = QualityStats::from_qualities(&[crate::quality::CellQuality {
            q: 3.5,
            inverted: false,
        }]);
        let t = table(Path::new("m.vtu"), 3, 4, &s);
        let bin = |label: &str| {
            t.lines()
                .find(|l| l.trim_start().starts_with(label))
                .and_then(|l| l.split_whitespace().last())
                .map(str::to_string)
        };
        assert_eq!(bin(">= 3.0").as_deref(), Some("1"), "{t}");
        assert_eq!(bin("[2.8, 3.0)").as_deref(), Some("0"), "{t}");
        assert_eq!(t.lines().filter(|l| l.starts_with("  [")).count(), 10);
    }
}
