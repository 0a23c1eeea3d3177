//! `ventrack improve IN OUT`: mesh quality improvement (the paper's Section 4.6) with the
//! paper's quality table before and after.

use super::args::{lower_name, same_file};
use super::fields::inverse_mean_ratio;
use crate::geometry::{Dim, Dimension, Mesh};
use crate::io::{read_mesh, write_legacy_vtk, write_vtu, AnyMesh, ReadOptions};
use crate::quality::{
    objective, objective_all_cells, ImproveOptions, ImproveReport, Improver, Method, QualityStats,
    Termination,
};
use crate::{Error, Result};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `ventrack improve`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Input mesh (.vtu, .vtk, .vtk.gz); vertices flagged `fixed` (or on the boundary) stay
    /// put.
    pub input: PathBuf,
    // Output mesh (.vtu or .vtk); never the input.
    #[command(flatten)]
    pub target: super::args::OutputFile,
    /// The resolved output (`-o` or the positional one).
    #[arg(skip)]
    pub output: PathBuf,
    /// newton (feasible Newton), ps (worst-cell pattern search), untangle, all (untangle if
    /// needed, Newton, then pattern search) or none (write the mesh unchanged).
    #[arg(long, default_value = "newton", value_parser = parse_method)]
    pub method: Method,
    /// Feasible Newton stops at the first iteration with |f_{k-1} - f_k| / f_k < tol.
    #[arg(long, default_value_t = ImproveOptions::default().tol)]
    pub tol: f64,
    /// What --tol applies to: relative, or Mesquite's successive-improvement.
    #[arg(long, value_enum, default_value_t)]
    pub stop: crate::quality::StoppingRule,
    /// Flip negatively oriented cells of a mesh with mixed orientation when reading (as
    /// `mesh`, `warp`, `quality` and `convert` do); inverted cells are untangled instead
    /// (`--method untangle`).
    #[arg(long)]
    pub fix_orientation: bool,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Parses `--method` with the library's message for an unknown name.
fn parse_method(s: &str) -> std::result::Result<Method, String> {
    s.parse::<Method>().map_err(|e| e.to_string())
}

/// Runs `ventrack improve`.
pub fn run(mut args: Args) -> Result<()> {
    args.output = args.target.path()?;
    if !(args.tol.is_finite() && args.tol > 0.0) {
        return Err(Error::BadInput(format!(
            "--tol must be a positive number, got {}",
            args.tol
        )));
    }
    if same_file(&args.input, &args.output) {
        return Err(Error::bad_file(
            &args.output,
            "the output would overwrite the input; choose another name",
        ));
    }
    super::args::refuse_existing(&args.output, args.target.force)?;
    let ext = output_kind(&args.output)?;
    let mut improver = Improver::new(args.method);
    improver.newton.tol = args.tol;
    improver.newton.stop = args.stop;
    let opts = ReadOptions {
        fix_orientation: args.fix_orientation,
    };
    match read_mesh(&args.input, &opts)? {
        AnyMesh::D2(m) => run_d(m, &improver, &args, ext),
        AnyMesh::D3(m) => run_d(m, &improver, &args, ext),
    }
}

#[derive(Clone, Copy)]
enum Kind {
    Vtu,
    Vtk,
}

fn output_kind(path: &Path) -> Result<Kind> {
    let name = lower_name(path);
    if name.ends_with(".vtu") {
        Ok(Kind::Vtu)
    } else if name.ends_with(".vtk") {
        Ok(Kind::Vtk)
    } else {
        Err(Error::bad_file(
            path,
            "unknown output format (expected .vtu or .vtk)",
        ))
    }
}

fn run_d<const D: usize>(
    mut mesh: Mesh<D>,
    improver: &Improver,
    args: &Args,
    kind: Kind,
) -> Result<()>
where
    Dim<D>: Dimension<D>,
{
    let before = QualityStats::of(&mesh);
    let f_before = (objective(&mesh), objective_all_cells(&mesh));
    let free = (0..mesh.n_points())
        .filter(|&p| !mesh.is_prescribed(p))
        .count();
    let t = Instant::now();
    let report = if free == 0 {
        if !args.quiet {
            println!(
                "{}: every vertex is prescribed: nothing to do; the mesh is written unchanged",
                args.input.display()
            );
        }
        ImproveReport::default()
    } else {
        improver
            .improve(&mut mesh)
            .map_err(|e| e.in_file(&args.input))?
    };
    let seconds = t.elapsed().as_secs_f64();
    let after = QualityStats::of(&mesh);
    let fields = inverse_mean_ratio(&mesh);
    match kind {
        Kind::Vtu => write_vtu(&args.output, &mesh, &fields)?,
        Kind::Vtk => write_legacy_vtk(&args.output, &mesh, &fields)?,
    }
    if args.quiet {
        return Ok(());
    }
    println!(
        "{}: {} vertices ({free} free), {} cells, {D}D",
        args.input.display(),
        mesh.n_points(),
        mesh.n_cells()
    );
    println!("| mesh | min | avg | rms | max | std | inverted |");
    println!("|---|---|---|---|---|---|---|");
    println!("| before | {} | {} |", before.table_row(), before.inverted);
    println!("| after | {} | {} |", after.table_row(), after.inverted);
    if let Some(u) = &report.untangle {
        println!(
            "untangle: {} -> {} inverted cells in {} sweeps",
            u.inverted_before, u.inverted_after, u.sweeps
        );
    }
    if let Some(n) = &report.newton {
        let why = match n.termination {
            Termination::Converged => "converged",
            Termination::SmallGradient => "small gradient",
            Termination::IterationLimit => "iteration limit",
            Termination::LineSearchFailed => "no acceptable step",
            Termination::NothingToDo => "nothing to do",
        };
        let f_all = objective_all_cells(&mesh);
        println!(
            "feasible Newton: f (cells with a free vertex, n = {}) {:.7} -> {:.7}; f (all cells) {} -> {} (after every stage); {} iterations ({} CG, {} gradient steps), {why}",
            n.cells,
            n.f_before,
            n.f_after,
            fmt_opt(f_before.1),
            fmt_opt(f_all),
            n.iterations,
            n.cg_iterations,
            n.gradient_steps,
        );
    } else {
        let _ = f_before.0;
    }
    if let Some(p) = &report.pattern_search {
        println!(
            "pattern search: worst q (cells with a free vertex) {:.4} -> {:.4}; avg q {:.5} -> {:.5} ({:+.2e}); {} passes, {} moves",
            p.worst_before,
            p.worst_after,
            p.avg_before,
            p.avg_after,
            p.avg_after - p.avg_before,
            p.passes,
            p.moves
        );
    }
    println!("time: {seconds:.3} s; written {}", args.output.display());
    Ok(())
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or("undefined".into(), |v| format!("{v:.7}"))
}
