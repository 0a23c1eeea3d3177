//! `ventrack register`: rigid (or affine) registration of a later scan to the first.

use std::path::PathBuf;

use super::args::{check_not_input, parse_spacing, write_text};
use crate::image::{self, RegisterParams, TransformKind};
use crate::io::{self, VolumeReadOptions as ReadOptions};
use crate::{Error, Result};

/// Arguments of `ventrack register`.
///
/// Prints the transform (fixed -> moving points, world mm: `x' = M (x - c) + c + t`) and the
/// mean squared difference before and after; writes the moving image resampled on the fixed
/// grid to `--out` and, with `--transform`, the transform as JSON.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The fixed image (the first scan).
    pub fixed: PathBuf,
    /// The moving image (a later scan), 2D or 3D as the fixed one.
    pub moving: PathBuf,
    /// The moving image resampled on the fixed grid (.png for 2D, .nii.gz, .nii, .vti).
    #[arg(short, long)]
    pub out: PathBuf,
    /// Also write the transform here as JSON.
    #[arg(long)]
    pub transform: Option<PathBuf>,
    /// Estimate an affine transform (after the rigid one) instead of a rigid one.
    #[arg(long)]
    pub affine: bool,
    /// Pyramid levels (default: down to about 32 voxels across).
    #[arg(long)]
    pub levels: Option<usize>,
    /// Voxel size sx,sy[,sz] in mm for formats that carry none (PNG, TIFF); default 1.
    #[arg(long, value_parser = parse_spacing)]
    pub spacing: Option<[f64; 3]>,
    /// `-q`, `--json`: the transform and the fit as the `--transform` JSON.
    #[command(flatten)]
    pub print: super::args::Print,
    /// Replace an existing output.
    #[arg(long)]
    pub force: bool,
}

/// Runs `ventrack register`.
pub fn run(a: Args) -> Result<()> {
    check_not_input(&a.out, &[&a.fixed, &a.moving])?;
    super::args::refuse_existing(&a.out, a.force)?;
    if let Some(t) = &a.transform {
        check_not_input(t, &[&a.fixed, &a.moving])?;
        super::args::refuse_existing(t, a.force)?;
    }
    let opts = ReadOptions { spacing: a.spacing };
    let fixed = io::read_volume(&a.fixed, &opts)?;
    let moving = io::read_volume(&a.moving, &opts)?;
    if fixed.is_2d() != moving.is_2d() {
        return Err(Error::bad_file(
            &a.moving,
            "is 2D and the fixed image 3D, or the reverse",
        ));
    }
    let params = RegisterParams {
        kind: if a.affine {
            TransformKind::Affine
        } else {
            TransformKind::Rigid
        },
        levels: a.levels,
        ..Default::default()
    };
    let r = image::register(&fixed, &moving, &params)?;
    let bg = moving.data.iter().fold(f32::INFINITY, |x, &y| x.min(y));
    let out = image::resample(&moving, &fixed, &r.transform, bg);
    io::write_volume(&a.out, &out, "image")?;
    let t = &r.transform;
    let m = &t.matrix;
    let json = serde_json::json!({
        "maps": "fixed world point x to moving world point M (x - c) + c + t",
        "kind": if a.affine { "affine" } else { "rigid" },
        "matrix": [[m[(0, 0)], m[(0, 1)], m[(0, 2)]], [m[(1, 0)], m[(1, 1)], m[(1, 2)]], [m[(2, 0)], m[(2, 1)], m[(2, 2)]]],
        "center": [t.center.x, t.center.y, t.center.z],
        "translation": [t.translation.x, t.translation.y, t.translation.z],
        "rotation_deg": t.angle_deg(),
        "mse_before": r.mse_before,
        "mse_after": r.mse_after,
        "iterations": r.iterations,
        "levels": r.levels,
    });
    if let Some(p) = &a.transform {
        let text = serde_json::to_string_pretty(&json)
            .map_err(|e| Error::Failed(format!("JSON encoding failed: {e}")))?;
        write_text(p, &(text + "\n"))?;
    }
    a.print.json(|| json.clone())?;
    if a.print.text() {
        println!(
            "rotation {:.4} deg, translation {:.4} {:.4} {:.4} mm, centre {:.3} {:.3} {:.3}",
            t.angle_deg(),
            t.translation.x,
            t.translation.y,
            t.translation.z,
            t.center.x,
            t.center.y,
            t.center.z
        );
        for i in 0..3 {
            println!(
                "matrix {:10.6} {:10.6} {:10.6}",
                m[(i, 0)],
                m[(i, 1)],
                m[(i, 2)]
            );
        }
        println!(
            "mean squared difference {:.4} -> {:.4} ({} iterations, {} levels) -> {}",
            r.mse_before,
            r.mse_after,
            r.iterations,
            r.levels,
            a.out.display()
        );
    }
    Ok(())
}
