//! The command line: one clap subcommand per task, each a thin layer over the library.

use clap::{Parser, Subcommand};

mod args;
mod bids;
mod boundary;
mod convert;
mod demo;
mod fields;
mod filter;
mod improve;
mod mesh;
mod phantom;
mod quality;
mod register;
mod run;
mod segment;
mod series;
mod warp;

/// ventrack: track the brain ventricles over time with level sets and mesh warping.
#[derive(Debug, Parser)]
#[command(name = "ventrack", version, about, long_about = None)]
pub struct Cli {
    /// Worker threads for every parallel stage (default: one per core).
    #[arg(long, global = true, value_name = "N")]
    pub threads: Option<usize>,
    /// The task to run.
    #[command(subcommand)]
    pub command: Command,
    /// Memory budget for every size read from a file or a flag (suffix K, M, G or T): a size
    /// beyond it is bad input (exit 2). The same default on every machine.
    #[arg(long, global = true, value_name = "BYTES", default_value = "8G", value_parser = crate::budget::parse_size)]
    pub max_memory: u64,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the pipeline on the data shipped in data/ and say where the output is.
    Demo(demo::Args),
    /// Run a scenario file (TOML): Algorithm 1 end to end over every time point.
    Run(run::Args),
    /// A BIDS longitudinal dataset: track each subject (participant) or collect the cohort's
    /// volume table (group), the BIDS-App convention.
    Bids(bids::Args),
    /// Write a phantom series with known truth (images, true masks, true displacement).
    Phantom(phantom::Args),
    /// Register a later scan to the first (rigid or affine) and resample it.
    Register(register::Args),
    /// Denoise an image or volume with a k x k (x k) mean or median filter.
    Filter(filter::Args),
    /// Denoise and threshold an image or volume, keep the ventricles, write the mask.
    Segment(segment::Args),
    /// Boundary vertices with one-to-one correspondence across times, from images or masks.
    Boundary(boundary::Args),
    /// Mesh a domain from its boundary: 2D constrained Delaunay refinement, 3D isosurface
    /// stuffing.
    Mesh(mesh::Args),
    /// Warp a mesh with FEMWARP and Algorithm 1's step control through one or more targets.
    Warp(warp::Args),
    /// Improve a mesh: feasible Newton on the inverse mean ratio, then worst-cell pattern
    /// search (untangling first if needed).
    Improve(improve::Args),
    /// Print the inverse mean ratio statistics of a mesh (table or JSON), optionally a PNG
    /// histogram and the mesh with its per-cell quality.
    Quality(quality::Args),
    /// Convert between mesh formats (.vtu, .vtk) and surface formats (.vtp, .obj); a mesh
    /// written as a surface gives its boundary.
    Convert(convert::Args),
    /// Write a ParaView .pvd collection of step files with their time values.
    Series(series::Args),
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell) to stdout.
    Completions(CompletionsArgs),
}

/// Arguments of `ventrack completions`.
#[derive(Debug, clap::Args)]
pub struct CompletionsArgs {
    /// The shell.
    #[arg(value_enum)]
    pub shell: clap_complete::Shell,
}

/// Parses the command line, runs the subcommand and returns the process exit code.
pub fn main() -> i32 {
    let cli = Cli::parse();
    crate::budget::set_max_memory(cli.max_memory);
    // The stages make many short parallel calls (a CG iteration, a level-set sweep). Made from
    // the main thread, each one is handed to the pool and the caller sleeps until it is done;
    // made from a pool thread, a call too small to split runs in place. So the command runs on
    // a pool thread, with the main thread's stack size.
    if cli.threads == Some(0) {
        eprintln!("error: --threads: give at least 1");
        return 2;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .stack_size(MAIN_STACK_BYTES)
        .num_threads(cli.threads.unwrap_or(0))
        .build_global();
    if let Err(e) = pool {
        eprintln!("warning: {e}; running with rayon's default pool");
    }
    let result = rayon::scope(|_| dispatch(cli.command));
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            e.exit_code()
        }
    }
}

/// Prints the completion script of `shell`; a closed pipe (`| head`) ends it quietly.
fn completions(shell: clap_complete::Shell) -> crate::error::Result<()> {
    use clap::CommandFactory;
    use std::io::Write;
    let mut script = Vec::new();
    clap_complete::generate(shell, &mut Cli::command(), "ventrack", &mut script);
    match std::io::stdout().lock().write_all(&script) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(crate::Error::io("<stdout>", e))
        }
        _ => Ok(()),
    }
}

/// Stack of the pool threads the commands run on: the size Linux gives a main thread.
const MAIN_STACK_BYTES: usize = 8 << 20;

fn dispatch(command: Command) -> crate::error::Result<()> {
    match command {
        Command::Demo(a) => demo::run(a),
        Command::Run(a) => run::run(a),
        Command::Bids(a) => bids::run(a),
        Command::Phantom(a) => phantom::run(a),
        Command::Register(a) => register::run(a),
        Command::Filter(a) => filter::run(a),
        Command::Segment(a) => segment::run(a),
        Command::Boundary(a) => boundary::run(a),
        Command::Mesh(a) => mesh::run(a),
        Command::Warp(a) => warp::run(a),
        Command::Improve(a) => improve::run(a),
        Command::Quality(a) => quality::run(a),
        Command::Convert(a) => convert::run(a),
        Command::Series(a) => series::run(a),
        Command::Completions(a) => completions(a.shell),
    }
}
