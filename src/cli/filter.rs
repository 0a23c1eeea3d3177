//! `ventrack filter`: the denoising step alone (mean "mask" filter or median).

use std::path::PathBuf;

use crate::image;
use crate::io::VolumeReadOptions as ReadOptions;
use crate::io::{self};
use crate::{Error, Result};

/// Arguments of `ventrack filter`. The output format follows its name (`.png` for 2D,
/// `.nii`, `.nii.gz`, `.vti`); values are written as float32 except in PNG.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Input image or volume (any format `segment` reads).
    pub input: PathBuf,
    /// Output file.
    #[arg(short, long)]
    pub out: PathBuf,
    /// Mean filter of size K x K (x K).
    #[arg(long, value_name = "K", conflicts_with = "median")]
    pub mean: Option<usize>,
    /// Median filter of size K x K (x K).
    #[arg(long, value_name = "K")]
    pub median: Option<usize>,
    /// Replace an existing output.
    #[arg(long)]
    pub force: bool,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Runs `ventrack filter`.
pub fn run(a: Args) -> Result<()> {
    super::args::check_not_input(&a.out, &[&a.input])?;
    super::args::refuse_existing(&a.out, a.force)?;
    let vol = io::read_volume(&a.input, &ReadOptions::default())?;
    let out = match (a.mean, a.median) {
        (Some(k), None) => image::mean_filter(&vol, k).map_err(|e| e.in_file(&a.input))?,
        (None, Some(k)) => image::median_filter(&vol, k).map_err(|e| e.in_file(&a.input))?,
        _ => return Err(Error::BadInput("give --mean K or --median K".into())),
    };
    io::write_volume(&a.out, &out, "image")?;
    if !a.quiet {
        println!("-> {}", a.out.display());
    }
    Ok(())
}
