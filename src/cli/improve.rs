//! `ventrack improve IN OUT`: mesh quality improvement (the paper's Section 4.6) with the
//! paper's quality table before and after.

use super::args::{lower_name, same_file};
use super::fields::inverse_mean_ratio;
use crate::geometry::{Dim, Dimension, Mesh};
use crate::io::{read_mesh, write_legacy_vtk, write_vtu, AnyMesh, ReadOptions};
use crate::quality::{
    objective_all_cells, ImproveOptions, ImproveReport, Improver, Method, QualityStats, Termination,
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
    /// needed, Newton, then pattern search) or none (write the mesh unchanged). The default is
    /// a scenario's `[improve] method`.
    #[arg(long, default_value = "all", value_parser = parse_method)]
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
    /// `-q`, `--json`: the before/after table as JSON.
    #[command(flatten)]
    pub print: super::args::Print,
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
    let f_before = objective_all_cells(&mesh);
    let free = (0..mesh.n_points())
        .filter(|&p| !mesh.is_prescribed(p))
        .count();
    let t = Instant::now();
    let report = if free == 0 {
        if args.print.text() {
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
    let summary = Summary {
        free,
        before,
        after,
        f_before,
        f_after: objective_all_cells(&mesh),
        report,
        seconds,
    };
    args.print.json(|| summary.json(args, &mesh))?;
    if args.print.text() {
        summary.print(args, &mesh);
    }
    Ok(())
}

/// What `improve` did, for the table or its JSON.
struct Summary {
    /// Free vertices.
    free: usize,
    /// Quality before.
    before: QualityStats,
    /// Quality after.
    after: QualityStats,
    /// The objective over all cells before (undefined with an inverted cell).
    f_before: Option<f64>,
    /// The objective over all cells after every stage.
    f_after: Option<f64>,
    /// What each stage did.
    report: ImproveReport,
    /// Time of the improvement.
    seconds: f64,
}

/// Why feasible Newton stopped, in words.
fn termination(t: Termination) -> &'static str {
    match t {
        Termination::Converged => "converged",
        Termination::SmallGradient => "small gradient",
        Termination::IterationLimit => "iteration limit",
        Termination::LineSearchFailed => "no acceptable step",
        Termination::NothingToDo => "nothing to do",
    }
}

impl Summary {
    /// The summary as JSON: `before` and `after` as `quality`'s `stats` (the field names of
    /// `quality.json`), then each stage.
    fn json<const D: usize>(&self, args: &Args, mesh: &Mesh<D>) -> serde_json::Value
    where
        Dim<D>: Dimension<D>,
    {
        let r = &self.report;
        serde_json::json!({
            "file": args.input.display().to_string(),
            "output": args.output.display().to_string(),
            "dimension": D,
            "points": mesh.n_points(),
            "free": self.free,
            "cells": mesh.n_cells(),
            "before": self.before,
            "after": self.after,
            "objective_before": self.f_before,
            "objective_after": self.f_after,
            "untangle": r.untangle.as_ref().map(|u| serde_json::json!({
                "inverted_before": u.inverted_before,
                "inverted_after": u.inverted_after,
                "sweeps": u.sweeps,
            })),
            "newton": r.newton.as_ref().map(|n| serde_json::json!({
                "cells": n.cells,
                "f_before": n.f_before,
                "f_after": n.f_after,
                "iterations": n.iterations,
                "cg_iterations": n.cg_iterations,
                "gradient_steps": n.gradient_steps,
                "termination": termination(n.termination),
            })),
            "pattern_search": r.pattern_search.as_ref().map(|p| serde_json::json!({
                "worst_before": p.worst_before,
                "worst_after": p.worst_after,
                "avg_before": p.avg_before,
                "avg_after": p.avg_after,
                "passes": p.passes,
                "moves": p.moves,
            })),
            "seconds": self.seconds,
        })
    }

    /// The summary as the paper's table and a line per stage.
    fn print<const D: usize>(&self, args: &Args, mesh: &Mesh<D>)
    where
        Dim<D>: Dimension<D>,
    {
        let (before, after, free) = (&self.before, &self.after, self.free);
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
        let report = &self.report;
        if let Some(u) = &report.untangle {
            println!(
                "untangle: {} -> {} inverted cells in {} sweeps",
                u.inverted_before, u.inverted_after, u.sweeps
            );
        }
        if let Some(n) = &report.newton {
            println!(
                "feasible Newton: f (cells with a free vertex, n = {}) {:.7} -> {:.7}; f (all cells) {} -> {} (after every stage); {} iterations ({} CG, {} gradient steps), {}",
                n.cells,
                n.f_before,
                n.f_after,
                fmt_opt(self.f_before),
                fmt_opt(self.f_after),
                n.iterations,
                n.cg_iterations,
                n.gradient_steps,
                termination(n.termination),
            );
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
        println!(
            "time: {:.3} s; written {}",
            self.seconds,
            args.output.display()
        );
    }
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or("undefined".into(), |v| format!("{v:.7}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    /// `improve` alone, for its defaults.
    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    #[test]
    fn defaults_are_the_scenario_s() {
        let a = Cli::parse_from(["improve", "in.vtu", "-o", "out.vtu"]).args;
        let scenario = ImproveOptions::default();
        assert_eq!(a.method, scenario.method);
        assert_eq!(a.tol, scenario.tol);
        assert_eq!(a.stop, scenario.stop);
    }
}
