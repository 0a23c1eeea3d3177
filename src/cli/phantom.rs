//! `ventrack phantom`: a series of scans with known truth from one image and its ventricle mask.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::args::{create_out_dir, parse_seed, parse_spacing, write_text};
use crate::image::{self, Noise, PhantomParams, PhantomScan, Side, Volume};
use crate::io::{self, VolumeReadOptions as ReadOptions, VtiArray};
use crate::{Error, Result};

/// Arguments of `ventrack phantom`.
///
/// Writes into `--out`, per time `t` (0, 1, ...): `image_t{t}`, `ventricles_t{t}` and
/// `brain_t{t}` (`.png` for 2D input, `.nii.gz` for 3D), `truth_t{t}.vti` (image, true masks and
/// the true displacement field in mm, for ParaView), `truth.pvd` (the series) and `truth.csv`
/// (per time: key-frame parameter, true ventricle and brain area/volume, rigid motion, the
/// partial-volume ventricle area/volume, and the CSF and tissue levels with their halfway
/// value, the threshold at which the noise-free image's rim is the true boundary).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The image or volume the series starts from (any format `segment` reads).
    #[arg(required_unless_present = "bids")]
    pub input: Option<PathBuf>,
    /// Its ventricle mask (values > 0 inside), e.g. written by `ventrack segment`.
    #[arg(long, required_unless_present = "bids")]
    pub mask: Option<PathBuf>,
    /// Its brain mask; default: brain above Otsu's threshold, holes filled, largest component.
    #[arg(long)]
    pub brain: Option<PathBuf>,
    /// Output folder (created; must be empty or absent unless --force).
    #[arg(short, long, required_unless_present = "bids")]
    pub out: Option<PathBuf>,
    /// Instead: write a synthetic BIDS dataset into this new folder (3 subjects x 3 sessions
    /// from the shipped template crop, sessions.tsv with acq_time, true masks and volumes under
    /// derivatives/truth/), for the cohort workflow; `--seed`, `--sigma` and `--shrink` apply.
    #[arg(long, value_name = "OUT", conflicts_with_all = ["input", "mask", "out", "brain"])]
    pub bids: Option<PathBuf>,
    /// Write into a non-empty output folder.
    #[arg(long)]
    pub force: bool,
    /// Voxel size sx,sy[,sz] in mm for formats that carry none (PNG, TIFF); default 1.
    #[arg(long, value_parser = parse_spacing)]
    pub spacing: Option<[f64; 3]>,
    /// Number of times (at least 3).
    #[arg(long, default_value_t = PhantomParams::default().times)]
    pub times: usize,
    /// Pre-treatment enlargement of the ventricles along their normal (mm).
    #[arg(long, default_value_t = PhantomParams::default().enlarge)]
    pub enlarge: f64,
    /// Outward growth of the brain boundary in the last period (mm).
    #[arg(long, default_value_t = PhantomParams::default().brain_growth)]
    pub brain_growth: f64,
    /// Shunt point i,j(,k) (voxel); default: the ventricle voxel with the largest column.
    #[arg(long, value_parser = parse_seed)]
    pub shunt: Option<[usize; 3]>,
    /// Largest rigid rotation between scans (degrees).
    #[arg(long, default_value_t = PhantomParams::default().rigid_deg)]
    pub rigid_deg: f64,
    /// Largest rigid shift per axis between scans (mm).
    #[arg(long, default_value_t = PhantomParams::default().rigid_mm)]
    pub rigid_mm: f64,
    /// Noise: none, ct (Gaussian) or mr (Rician).
    #[arg(long, default_value = "none")]
    pub noise: String,
    /// Noise standard deviation (intensity units).
    #[arg(long, default_value_t = 5.0)]
    pub sigma: f64,
    /// Random seed (noise and motion).
    #[arg(long, default_value_t = PhantomParams::default().seed)]
    pub seed: u64,
    /// Shrink of the ventricles past the given mask by the last time (mm; inward along the
    /// normal, so thin parts vanish and thin necks open).
    #[arg(long, default_value_t = PhantomParams::default().shrink)]
    pub shrink: f64,
    /// A voxel i,j(,k) in a part of the mask that collapses (gone by the last time);
    /// repeatable.
    #[arg(long, value_parser = parse_seed)]
    pub collapse: Vec<[usize; 3]>,
    /// A voxel i,j(,k) where a septum opens between two parts (from the middle time on);
    /// repeatable.
    #[arg(long, value_parser = parse_seed)]
    pub septum: Vec<[usize; 3]>,
    /// Deviation of the septum opening (mm).
    #[arg(long, default_value_t = PhantomParams::default().septum_radius)]
    pub septum_radius: f64,
    /// Sub-samples per voxel axis of the partial-volume rim (1: binary rim, the given image's
    /// own rim pushed along, as before partial volume).
    #[arg(long, default_value_t = PhantomParams::default().supersample)]
    pub supersample: usize,
    /// Thick slices: every K slices of the input averaged into one scan slice (partial volume
    /// across the slice, as a CT with 5 mm slices over a 1 mm anatomy), the noise added after;
    /// the truth (coverage, masks) on the thick grid too. 3D only.
    #[arg(long, value_name = "K", default_value_t = PhantomParams::default().slab)]
    pub slab: usize,
    /// `-q`, `--json`: the rows of `truth.csv` (its column names) and the intensity levels.
    #[command(flatten)]
    pub print: super::args::Print,
}

/// The files of a series run (clap requires them unless `--bids`).
struct Files {
    input: PathBuf,
    mask: PathBuf,
    out: PathBuf,
}

/// Runs `ventrack phantom`.
pub fn run(a: Args) -> Result<()> {
    if let Some(out) = &a.bids {
        return bids_dataset(out, &a);
    }
    let (Some(input), Some(mask), Some(out)) = (a.input.clone(), a.mask.clone(), a.out.clone())
    else {
        return Err(Error::BadInput(
            "phantom needs INPUT, --mask and --out (or --bids OUT)".into(),
        ));
    };
    let f = Files { input, mask, out };
    let noise = noise(&a)?;
    let (img, vent, brain) = read_inputs(&a, &f)?;
    let params = PhantomParams {
        times: a.times,
        enlarge: a.enlarge,
        brain_growth: a.brain_growth,
        shunt: a.shunt,
        rigid_deg: a.rigid_deg,
        rigid_mm: a.rigid_mm,
        noise,
        seed: a.seed,
        shrink: a.shrink,
        collapse: a.collapse.clone(),
        septa: a.septum.clone(),
        septum_radius: a.septum_radius,
        supersample: a.supersample,
        slab: a.slab,
    };
    let scans = image::phantom(&img, &vent, &brain, &params).map_err(|e| e.in_file(&f.mask))?;
    prepare_out(&a, &f.out)?;
    let ext = if img.is_2d() { "png" } else { "nii.gz" };
    let unit = if img.is_2d() { "mm2" } else { "mm3" };
    let mut csv = format!(
        "time,u,ventricles_{unit},brain_{unit},rotation_deg,r00,r01,r02,r10,r11,r12,r20,r21,r22,cx,cy,cz,tx,ty,tz,ventricles_coverage_{unit},csf,tissue,halfway\n"
    );
    let mut pvd = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (t, s) in scans.iter().enumerate() {
        let vti = write_scan(&f.out, t, s, ext)?;
        let _ = writeln!(
            pvd,
            "    <DataSet timestep=\"{t}\" part=\"0\" file=\"{vti}\"/>"
        );
        csv.push_str(&truth_row(t, s));
        if a.print.text() {
            println!(
                "t{t}: ventricles {:.3} {unit} (partial volume {:.3}), brain {:.3} {unit}, rotation {:.3} deg",
                s.ventricle_measure,
                s.ventricle_coverage,
                s.brain_measure,
                s.rigid.angle_deg()
            );
        }
    }
    pvd.push_str("  </Collection>\n</VTKFile>\n");
    if let (Some(s), true) = (scans.first(), a.print.text()) {
        println!(
            "levels: CSF {:.2}, tissue around the ventricles {:.2}, halfway {:.2}",
            s.csf,
            s.tissue,
            0.5 * (s.csf + s.tissue)
        );
    }
    write_text(&f.out.join("truth.csv"), &csv)?;
    write_text(&f.out.join("truth.pvd"), &pvd)?;
    if a.print.text() {
        println!("{} times written to {}", scans.len(), f.out.display());
    }
    a.print.json(|| {
        serde_json::json!({
            "output": f.out.display().to_string(),
            "times": super::args::csv_rows_json(&csv),
        })
    })
}

/// The noise model of `--noise` and `--sigma`.
fn noise(a: &Args) -> Result<Noise> {
    let noise = match a.noise.as_str() {
        "none" => Noise::None,
        "ct" => Noise::Ct(a.sigma),
        "mr" => Noise::Mr(a.sigma),
        other => {
            return Err(Error::BadInput(format!(
                "--noise {other}: expected none, ct or mr"
            )))
        }
    };
    if !(a.sigma.is_finite() && a.sigma >= 0.0) {
        return Err(Error::BadInput("--sigma must be >= 0".into()));
    }
    Ok(noise)
}

/// The image, its ventricle mask and its brain mask (given, or from Otsu's threshold), the masks
/// on the image's geometry.
fn read_inputs(a: &Args, f: &Files) -> Result<(Volume, Volume, Volume)> {
    let opts = ReadOptions { spacing: a.spacing };
    let img = io::read_volume(&f.input, &opts)?;
    let vent = io::read_volume(&f.mask, &opts)?;
    if vent.dims != img.dims {
        return Err(Error::bad_file(
            &f.mask,
            format!(
                "mask is {}x{}x{} but the image is {}x{}x{}",
                vent.dims[0], vent.dims[1], vent.dims[2], img.dims[0], img.dims[1], img.dims[2]
            ),
        ));
    }
    // The masks take the image's geometry (a PNG mask of a NIfTI image, say).
    let vent = img.with_data(vent.data);
    let brain = match &a.brain {
        Some(p) => {
            let b = io::read_volume(p, &opts)?;
            if b.dims != img.dims {
                return Err(Error::bad_file(p, "brain mask and image differ in size"));
            }
            img.with_data(b.data)
        }
        None => {
            let t = image::otsu(&img).map_err(|e| e.in_file(&f.input))?;
            image::brain_mask(&img, t, Side::Above, Some(2)).map_err(|e| e.in_file(&f.input))?
        }
    };
    Ok((img, vent, brain))
}

/// Creates the output folder; one holding files is refused unless `--force`.
fn prepare_out(a: &Args, out: &Path) -> Result<()> {
    if out.exists() {
        let non_empty = std::fs::read_dir(out)
            .map_err(|e| Error::io(out, e))?
            .next()
            .is_some();
        if non_empty && !a.force {
            return Err(Error::BadInput(format!(
                "{}: output folder is not empty (use --force)",
                out.display()
            )));
        }
    }
    create_out_dir(out)
}

/// Writes scan `t`: the image and masks as `ext` files and `truth_t{t}.vti` with the
/// displacement; returns the `.vti` name.
fn write_scan(out: &Path, t: usize, s: &PhantomScan, ext: &str) -> Result<String> {
    let name = |what: &str| out.join(format!("{what}_t{t}.{ext}"));
    io::write_volume(&name("image"), &s.image, "image")?;
    io::write_mask(&name("ventricles"), &s.ventricles)?;
    io::write_mask(&name("brain"), &s.brain)?;
    let vti = format!("truth_t{t}.vti");
    let arrays = [
        ("image", 1, &s.image.data[..]),
        ("ventricles", 1, &s.ventricles.data[..]),
        ("coverage", 1, &s.coverage.data[..]),
        ("brain", 1, &s.brain.data[..]),
        ("displacement", 3, &s.displacement[..]),
    ]
    .map(|(name, components, values)| VtiArray {
        name,
        components,
        values,
    });
    io::write_vti_arrays(&out.join(&vti), &s.image, &arrays)?;
    Ok(vti)
}

/// The `truth.csv` row of scan `t`: key-frame parameter, true measures, rigid motion.
fn truth_row(t: usize, s: &PhantomScan) -> String {
    let r = &s.rigid;
    let mut row = format!(
        "{t},{},{},{},{}",
        s.u,
        s.ventricle_measure,
        s.brain_measure,
        r.angle_deg()
    );
    for i in 0..3 {
        for j in 0..3 {
            let _ = write!(row, ",{}", r.matrix[(i, j)]);
        }
    }
    for v in [r.center, r.translation] {
        let _ = write!(row, ",{},{},{}", v.x, v.y, v.z);
    }
    let half = 0.5 * (s.csf + s.tissue);
    let _ = write!(
        row,
        ",{},{},{},{half}",
        s.ventricle_coverage, s.csf, s.tissue
    );
    row.push('\n');
    row
}

/// `--bids OUT`: the synthetic cohort from the shipped template crop.
fn bids_dataset(out: &Path, a: &Args) -> Result<()> {
    let crop = super::demo::data_dir(None)?.join("mni_ventricles_crop.nii.gz");
    let d = crate::bids::PhantomDataset {
        sigma: a.sigma,
        seed: a.seed,
        shrink: a.shrink,
        ..Default::default()
    };
    crate::bids::write_phantom_dataset(&crop, out, &d)?;
    a.print.json(|| {
        serde_json::json!({
            "output": out.display().to_string(),
            "subjects": d.subjects,
            "sessions": d.sessions,
        })
    })?;
    if a.print.text() {
        println!(
            "{} subjects x {} sessions written to {} (truth under derivatives/truth/)",
            d.subjects,
            d.sessions,
            out.display()
        );
    }
    Ok(())
}
