//! `ventrack series -o OUT.pvd STEP.vtu... --times T...`: a ParaView collection of existing step
//! files with their time values.

use crate::io;
use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// Arguments of `ventrack series`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The collection to write (.pvd).
    #[arg(short, long, value_name = "OUTPUT")]
    pub out: Option<PathBuf>,
    /// The step files (.vtu), in time order (without `-o`, the older form: the collection
    /// first, then the steps).
    #[arg(required = true, value_name = "STEPS")]
    pub paths: Vec<PathBuf>,
    /// The resolved collection.
    #[arg(skip)]
    pub output: PathBuf,
    /// The resolved step files.
    #[arg(skip)]
    pub steps: Vec<PathBuf>,
    /// Replace an existing collection.
    #[arg(long)]
    pub force: bool,
    /// Print nothing but errors (the command prints nothing else).
    #[arg(long, short)]
    pub quiet: bool,
    /// One time value per step, comma separated (default 0, 1, 2, ...).
    #[arg(long, value_delimiter = ',')]
    pub times: Vec<f64>,
}

/// Runs `ventrack series`.
pub fn run(mut args: Args) -> Result<()> {
    (args.output, args.steps) = match args.out.take() {
        Some(o) => (o, std::mem::take(&mut args.paths)),
        None => {
            let mut p = std::mem::take(&mut args.paths);
            let first = p.remove(0);
            (first, p)
        }
    };
    if args.steps.is_empty() {
        return Err(Error::BadInput("give at least one step file".into()));
    }
    super::args::refuse_existing(&args.output, args.force)?;
    if !args
        .output
        .to_string_lossy()
        .to_lowercase()
        .ends_with(".pvd")
    {
        return Err(Error::BadInput(format!(
            "{}: the collection must be a .pvd file",
            args.output.display()
        )));
    }
    let times: Vec<f64> = if args.times.is_empty() {
        (0..args.steps.len()).map(|i| i as f64).collect()
    } else {
        args.times.clone()
    };
    if times.len() != args.steps.len() {
        return Err(Error::BadInput(format!(
            "{} steps but {} time values",
            args.steps.len(),
            times.len()
        )));
    }
    if let Some(t) = times.iter().find(|t| !t.is_finite()) {
        return Err(Error::BadInput(format!("time value {t} is not finite")));
    }
    let base = args
        .output
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    let mut entries = Vec::with_capacity(times.len());
    for (step, &t) in args.steps.iter().zip(&times) {
        if !step.is_file() {
            return Err(Error::bad_file(step, "no such step file"));
        }
        entries.push((t, relative_to(step, &base)));
    }
    io::write_pvd(&args.output, &entries)
}

/// `path` relative to the folder `base` when it lies inside it, else absolute.
fn relative_to(path: &Path, base: &Path) -> String {
    let abs = |p: &Path| p.canonicalize().unwrap_or_else(|_| p.to_path_buf());
    let (p, b) = (
        abs(path),
        abs(if base.as_os_str().is_empty() {
            Path::new(".")
        } else {
            base
        }),
    );
    p.strip_prefix(&b)
        .map(Path::to_path_buf)
        .unwrap_or(p)
        .to_string_lossy()
        .into_owned()
}
