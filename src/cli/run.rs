//! `ventrack run SCENARIO.toml`: Algorithm 1 end to end over every time point of a scenario.

use crate::io::record::Provenance;
use crate::pipeline::{self, RunOptions, Scenario, StopAfter};
use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// Arguments of `ventrack run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scenario file (TOML; every field is described in the README).
    pub scenario: PathBuf,
    /// Output folder, instead of the scenario's `output`.
    #[arg(short, long)]
    pub out: Option<PathBuf>,
    /// Replace an existing output folder.
    #[arg(long, conflicts_with = "resume")]
    pub force: bool,
    /// Continue an interrupted run in its output folder after its last complete time (the
    /// same scenario, settings and inputs; refused otherwise).
    #[arg(long)]
    pub resume: bool,
    /// Test-only: stop as if interrupted right after step N or time N (`step:N`, `time:N`),
    /// so that a resume is testable without timing.
    #[arg(long, hide = true, value_name = "step:N|time:N")]
    pub stop_after: Option<StopAfter>,
    /// `-q`: no progress output (the log is still written to log.txt); `--json`: the run's
    /// record (its quality.json) on standard output.
    #[command(flatten)]
    pub print: super::args::Print,
}

/// Runs `ventrack run`.
pub fn run(a: Args) -> Result<()> {
    check_scenario_name(&a.scenario)?;
    let mut s = Scenario::load(&a.scenario)?;
    if let Some(o) = a.out {
        s.output = o;
    }
    let r = pipeline::run(
        &s,
        &RunOptions {
            force: a.force,
            quiet: a.print.quiet,
            provenance: Some(provenance(&a.scenario, &s)?),
            resume: a.resume,
            stop_after: a.stop_after,
        },
    )?;
    if a.print.json {
        let record = super::args::run_record(&r.out)?;
        a.print.json(|| record)?;
    }
    if a.print.text() {
        println!(
            "{}D, {} steps; worst inverse mean ratio {:.4} initially, {:.4} at the last time; \
             wrote {} (open series.pvd in ParaView, read report.md)",
            r.dim,
            r.steps,
            r.initial.max,
            r.last.max,
            r.out.display()
        );
    }
    Ok(())
}

/// The program, the command line, the scenario with every default filled in, and the scenario
/// file's checksum (the output folder adds the scans').
pub(crate) fn provenance(scenario_file: &Path, s: &Scenario) -> Result<Provenance> {
    let settings = serde_json::to_value(s)
        .map_err(|e| Error::Failed(format!("the resolved settings: {e}")))?;
    Ok(Provenance {
        version: format!("ventrack {}", env!("CARGO_PKG_VERSION")),
        command_line: std::env::args().collect(),
        settings,
        inputs: vec![pipeline::checksum(scenario_file)?],
    })
}

/// A scenario is a `.toml` file: anything else (an image given by mistake) is bad input,
/// said before the file is read.
fn check_scenario_name(path: &Path) -> Result<()> {
    let toml = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("toml"));
    if toml {
        return Ok(());
    }
    Err(Error::BadInput(format!(
        "{}: expected a scenario .toml file (see the README's scenario section); to track \
         images, list them in a scenario",
        path.display()
    )))
}
