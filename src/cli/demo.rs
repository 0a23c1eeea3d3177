//! `ventrack demo`: the whole pipeline on the data shipped in `data/`, with no argument: the
//! paper's Simulation 3 on a phantom series made from a real MNI slice (2D), then on a synthetic
//! head (3D, tetrahedra).

use crate::pipeline::{self, RunOptions, Scenario};
use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// Arguments of `ventrack demo`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output folder (one subfolder per scenario).
    #[arg(short, long, default_value = "ventrack-demo")]
    pub out: PathBuf,
    /// Overwrite an existing output folder.
    #[arg(long)]
    pub force: bool,
    /// The shipped data folder (default: `data/` in the current folder, else in the source tree).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Only the 2D scenario (the 3D one takes a few seconds more).
    #[arg(long)]
    pub only_2d: bool,
    /// `-q`: no progress output; `--json`: each run's record (its quality.json) under its
    /// subfolder's name.
    #[command(flatten)]
    pub print: super::args::Print,
}

/// Finds the shipped data folder.
pub fn data_dir(given: Option<&Path>) -> Result<PathBuf> {
    if let Some(d) = given {
        return Ok(d.to_path_buf());
    }
    let candidates = [
        PathBuf::from("data"),
        Path::new(env!("CARGO_MANIFEST_DIR")).join("data"),
    ];
    candidates
        .into_iter()
        .find(|d| d.join("scenarios").is_dir())
        .ok_or_else(|| {
            Error::BadInput("the shipped data folder was not found; pass --data DIR".into())
        })
}

/// Runs the demo.
pub fn run(args: Args) -> Result<()> {
    let data = data_dir(args.data.as_deref())?;
    if args.out.exists() && !args.force {
        return Err(Error::BadInput(format!(
            "{}: output folder exists; pass --force to overwrite",
            args.out.display()
        )));
    }
    let mut runs = vec![("2d", "phantom2d_sim3.toml")];
    if !args.only_2d {
        runs.push(("3d", "synthetic3d_sim3.toml"));
    }
    let mut lines = Vec::new();
    let mut records = serde_json::Map::new();
    for (sub, file) in runs {
        let scenario = data.join("scenarios").join(file);
        let mut s = Scenario::load(&scenario)?;
        s.output = args.out.join(sub);
        let r = pipeline::run(
            &s,
            &RunOptions {
                force: true,
                quiet: args.print.quiet,
                provenance: Some(super::run::provenance(&scenario, &s)?),
                ..RunOptions::default()
            },
        )?;
        lines.push(format!(
            "{}: {} steps; inverse mean ratio avg/max {:.4}/{:.4} initially, {:.4}/{:.4} at the \
             last time -> {}",
            s.name,
            r.steps,
            r.initial.avg,
            r.initial.max,
            r.last.avg,
            r.last.max,
            r.out.display()
        ));
        if args.print.json {
            records.insert(sub.to_string(), super::args::run_record(&r.out)?);
        }
    }
    args.print.json(|| serde_json::Value::Object(records))?;
    if args.print.text() {
        for l in lines {
            println!("{l}");
        }
        println!(
            "open {}/*/series.pvd in ParaView; read {}/*/report.md",
            args.out.display(),
            args.out.display()
        );
    }
    Ok(())
}
