//! `ventrack segment`: denoise and threshold an image, keep the ventricles, write the mask.

use std::path::PathBuf;

use super::args::{check_not_input, parse_seed, parse_spacing, ChanVeseArgs};
use crate::image::{self, Connectivity, SegmentParams, Side, Volume};
use crate::io::{self, VolumeReadOptions as ReadOptions};
use crate::Result;

/// Arguments of `ventrack segment`.
///
/// The mask is written as the output name asks: `.png` (2D only; 255 inside, 0 outside),
/// `.nii` / `.nii.gz` (float32 0/1, with the input's geometry) or `.vti` (VTK image data, 0/1,
/// for ParaView).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Input: a PNG or TIFF image, a multi-page TIFF, a folder or glob of slices, a NIfTI file
    /// (.nii, .nii.gz) or a DICOM series folder.
    pub input: PathBuf,
    /// Output mask (.png for 2D, .nii.gz, .nii or .vti).
    #[arg(short, long)]
    pub out: PathBuf,
    /// Voxel size sx,sy[,sz] in mm for formats that carry none (PNG, TIFF); default 1.
    #[arg(long, value_parser = parse_spacing)]
    pub spacing: Option<[f64; 3]>,
    /// Mean ("mask") filter of size K x K (x K) before thresholding (the paper used 3, 4, 6);
    /// `--mean K` as in `ventrack filter`, `filter` as in a scenario.
    #[arg(long, visible_alias = "mean", value_name = "K")]
    pub filter: Option<usize>,
    /// Median filter of size K x K (x K), applied before the mean filter if both are given.
    #[arg(long, value_name = "K")]
    pub median: Option<usize>,
    /// Threshold value (the paper used 20, 77, 45); ventricles are at or below it unless --above.
    #[arg(long, conflicts_with = "otsu")]
    pub threshold: Option<f64>,
    /// Ventricles are the voxels above the threshold (default: at or below; CSF is dark on CT
    /// and T1 MRI).
    #[arg(long)]
    pub above: bool,
    /// Use Otsu's threshold (also the default when --threshold is not given).
    #[arg(long)]
    pub otsu: bool,
    /// Seed voxel i,j or i,j,k (column, row, slice as stored in the file): keep the components
    /// holding the seeds. Repeat for several. Without seeds, the largest components that do not
    /// touch the image border are kept. (`--seed` is `phantom`'s random seed: one name per
    /// meaning.)
    #[arg(long = "seed-voxel", value_name = "I,J[,K]", value_parser = parse_seed)]
    pub seed: Vec<[usize; 3]>,
    /// Without seeds: how many of the largest components off the border to keep.
    #[arg(long, default_value_t = 1)]
    pub keep: usize,
    /// Connectivity of the components: 4 or 8 (2D), 6 or 26 (3D); default 4 / 6.
    #[arg(long)]
    pub connectivity: Option<usize>,
    /// Also write the brain mask (threshold, hole filling, largest component) here.
    #[arg(long)]
    pub brain_out: Option<PathBuf>,
    /// Brain threshold (brain is above it); default Otsu's.
    #[arg(long)]
    pub brain_threshold: Option<f64>,
    /// Closing radius (voxels) applied to the brain mask.
    #[arg(long, default_value_t = 0)]
    pub brain_closing: usize,
    /// Chan-Vese instead of the threshold: the mask is Chan-Vese's segmentation as it comes
    /// (the region of mean c1, scikit-image's `True`), without component selection.
    #[command(flatten)]
    pub cv: ChanVeseArgs,
    /// Replace an existing output.
    #[arg(long)]
    pub force: bool,
    /// `-q`, `--json`: the threshold and the sizes as JSON (`threshold` and
    /// `ventricles_segmented` as in a run's `quality.json`).
    #[command(flatten)]
    pub print: super::args::Print,
}

/// Runs `ventrack segment`.
pub fn run(a: Args) -> Result<()> {
    check_not_input(&a.out, &[&a.input])?;
    super::args::refuse_existing(&a.out, a.force)?;
    if let Some(b) = &a.brain_out {
        check_not_input(b, &[&a.input])?;
        super::args::refuse_existing(b, a.force)?;
    }
    let opts = ReadOptions { spacing: a.spacing };
    let vol = io::read_volume(&a.input, &opts)?;
    let conn = match a.connectivity {
        Some(n) => Connectivity::from_count(n, vol.is_2d())?,
        None => Connectivity::Face,
    };
    let mut img = vol.clone();
    if let Some(k) = a.median {
        img = image::median_filter(&img, k)?;
    }
    let params = SegmentParams {
        filter: a.filter,
        threshold: a.threshold,
        side: if a.above { Side::Above } else { Side::Below },
        connectivity: conn,
        seeds: a.seed.clone(),
        keep: a.keep,
    };
    if a.cv.chan_vese {
        return chan_vese(&a, &img, &params);
    }
    let (mask, t) = image::segment_ventricles(&img, &params).map_err(|e| e.in_file(&a.input))?;
    io::write_mask(&a.out, &mask)?;
    let unit = if vol.is_2d() { "mm^2" } else { "mm^3" };
    let side = if a.above { "above" } else { "at or below" };
    let size = image::mask_measure(&mask);
    if a.print.text() {
        println!(
            "{}: {}x{}x{} voxels, threshold {t} ({side}), ventricles {size:.3} {unit} -> {}",
            a.input.display(),
            vol.dims[0],
            vol.dims[1],
            vol.dims[2],
            a.out.display()
        );
    }
    let mut brain_size = None;
    if let Some(b) = &a.brain_out {
        let brain = brain_mask(&img, a.filter, a.brain_threshold, a.brain_closing)
            .map_err(|e| e.in_file(&a.input))?;
        io::write_mask(b, &brain)?;
        brain_size = Some(image::mask_measure(&brain));
        if a.print.text() {
            println!(
                "brain {:.3} {unit} -> {}",
                image::mask_measure(&brain),
                b.display()
            );
        }
    }
    a.print.json(|| {
        serde_json::json!({
            "file": a.input.display().to_string(),
            "output": a.out.display().to_string(),
            "method": "threshold",
            "dims": vol.dims,
            "threshold": t,
            "side": side,
            "unit": unit,
            "ventricles_segmented": size,
            "brain": brain_size,
            "brain_output": a.brain_out.as_ref().map(|b| b.display().to_string()),
        })
    })
}

/// Chan-Vese instead of the threshold: the mask as it comes, and its summary.
fn chan_vese(a: &Args, img: &Volume, params: &SegmentParams) -> Result<()> {
    let r =
        a.cv.run(img, || {
            image::segment_ventricles(img, params)
                .map(|r| r.0)
                .map_err(|e| e.in_file(&a.input))
        })
        .map_err(|e| e.in_file(&a.input))?;
    let mask = r.mask();
    io::write_mask(&a.out, &mask)?;
    let size = image::mask_measure(&mask);
    a.print.json(|| {
        serde_json::json!({
            "file": a.input.display().to_string(),
            "output": a.out.display().to_string(),
            "method": "chan-vese",
            "iterations": r.iterations,
            "converged": r.converged,
            "c1": r.c1,
            "c2": r.c2,
            "ventricles_segmented": size,
        })
    })?;
    if a.print.text() {
        println!(
            "{}: Chan-Vese {} iterations ({}), c1 {:.4}, c2 {:.4}, segmentation {:.3} -> {}",
            a.input.display(),
            r.iterations,
            if r.converged {
                "converged"
            } else {
                "iteration limit"
            },
            r.c1,
            r.c2,
            size,
            a.out.display()
        );
    }
    Ok(())
}

fn brain_mask(
    img: &Volume,
    filter: Option<usize>,
    t: Option<f64>,
    closing: usize,
) -> Result<Volume> {
    let f = match filter {
        Some(k) if k > 1 => image::mean_filter(img, k)?,
        _ => img.clone(),
    };
    let t = match t {
        Some(t) => t,
        None => image::otsu(&f)?,
    };
    image::brain_mask(&f, t, Side::Above, Some(closing))
}
