//! What several commands share: the parsers of voxel sizes and seeds, the checks that keep an
//! output off the inputs, the output folder and text files, and the Chan-Vese options.

use std::path::Path;

use crate::image::Volume;
use crate::levelset::{self, ChanVeseParams, ChanVeseResult, InitLevelSet};
use crate::{Error, Result};

/// Splits `s` at commas and parses each part.
fn parse_list<T: std::str::FromStr>(s: &str) -> std::result::Result<Vec<T>, String>
where
    T::Err: std::fmt::Display,
{
    s.split(',')
        .map(|x| x.trim().parse::<T>().map_err(|e| format!("'{x}': {e}")))
        .collect()
}

/// Parses a voxel size `sx,sy[,sz]` (positive numbers; `sz` defaults to 1).
pub(crate) fn parse_spacing(s: &str) -> std::result::Result<[f64; 3], String> {
    let v: Vec<f64> = parse_list(s)?;
    if !(2..=3).contains(&v.len()) || v.iter().any(|&x| !(x.is_finite() && x > 0.0)) {
        return Err("expected 2 or 3 positive numbers, e.g. 0.5,0.5 or 0.5,0.5,2".into());
    }
    Ok([v[0], v[1], v.get(2).copied().unwrap_or(1.0)])
}

/// Parses a voxel size `s` (the same along every axis) or `sx,sy,sz` (positive numbers).
pub(crate) fn parse_spacing_one_or_three(s: &str) -> std::result::Result<[f64; 3], String> {
    let v: Vec<f64> = parse_list(s)?;
    if !(v.len() == 1 || v.len() == 3) || v.iter().any(|&x| !(x.is_finite() && x > 0.0)) {
        return Err("expected 1 or 3 positive numbers, e.g. 0.5 or 0.5,0.5,2".into());
    }
    Ok(if v.len() == 1 {
        [v[0]; 3]
    } else {
        [v[0], v[1], v[2]]
    })
}

/// Parses a voxel index `i,j` or `i,j,k` (`k` defaults to 0).
pub(crate) fn parse_seed(s: &str) -> std::result::Result<[usize; 3], String> {
    let v: Vec<usize> = parse_list(s)?;
    if !(2..=3).contains(&v.len()) {
        return Err("expected i,j or i,j,k (voxel indices)".into());
    }
    Ok([v[0], v[1], v.get(2).copied().unwrap_or(0)])
}

/// Refuses to replace an existing output file unless `--force`: every subcommand that writes a
/// file asks the same.
pub(crate) fn refuse_existing(path: &Path, force: bool) -> Result<()> {
    if force || !path.exists() {
        return Ok(());
    }
    Err(Error::BadInput(format!(
        "{}: exists; pass --force to replace it",
        path.display()
    )))
}

/// An output file given as `-o/--out` or, in the older form, as a positional argument, and
/// whether it may replace an existing file.
#[derive(Debug, Clone, clap::Args)]
pub struct OutputFile {
    /// Output file (format by extension).
    #[arg(
        short,
        long,
        value_name = "OUTPUT",
        required_unless_present = "output_positional"
    )]
    pub out: Option<std::path::PathBuf>,
    /// The output as a positional argument (the older form of `-o`).
    #[arg(hide = true, conflicts_with = "out")]
    pub output_positional: Option<std::path::PathBuf>,
    /// Replace an existing output.
    #[arg(long)]
    pub force: bool,
}

impl OutputFile {
    /// The output path, refused when it exists without `--force`.
    pub(crate) fn resolve(&self) -> Result<std::path::PathBuf> {
        let p = self.path()?;
        refuse_existing(&p, self.force)?;
        Ok(p)
    }

    /// The output path as given.
    pub(crate) fn path(&self) -> Result<std::path::PathBuf> {
        self.out
            .clone()
            .or_else(|| self.output_positional.clone())
            .ok_or_else(|| Error::BadInput("no output given: pass -o/--out FILE".into()))
    }
}

/// Whether two paths name the same file: the same canonical path, or (when either does not
/// exist yet) the same path as written.
pub(crate) fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// Whether two paths name the same existing file.
pub(crate) fn same_existing_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// Refuses to write over an input.
pub(crate) fn check_not_input(out: &Path, inputs: &[&Path]) -> Result<()> {
    if inputs.iter().any(|i| same_file(out, i)) {
        return Err(Error::BadInput(format!(
            "{}: output would overwrite an input",
            out.display()
        )));
    }
    Ok(())
}

/// The lower-case file name (`nii.gz`, `vtk.gz` and the like kept whole).
pub(crate) fn lower_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().to_lowercase())
        .unwrap_or_default()
}

/// Creates the output folder (and its parents) if missing.
pub(crate) fn create_out_dir(out: &Path) -> Result<()> {
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))
}

/// Writes `text` atomically (temporary name, then rename).
pub(crate) fn write_text(path: &Path, text: &str) -> Result<()> {
    crate::io::write_atomic(path, |w| w.write_all(text.as_bytes()))
}

/// What a command prints on standard output: its summary as text (the default), nothing
/// (`-q`), or the summary as one JSON document (`--json`), the same two flags in every command
/// that prints a table or figures.
#[derive(Debug, Clone, Copy, Default, clap::Args)]
pub struct Print {
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
    /// Print the summary as one JSON document on standard output and nothing else there
    /// (field names as in the files ventrack writes).
    #[arg(long, conflicts_with = "quiet")]
    pub json: bool,
}

impl Print {
    /// Whether the text summary is printed (neither `-q` nor `--json`).
    pub fn text(&self) -> bool {
        !(self.quiet || self.json)
    }

    /// With `--json`, prints the document `value()` makes (made only then).
    pub fn json(&self, value: impl FnOnce() -> serde_json::Value) -> Result<()> {
        if !self.json {
            return Ok(());
        }
        let mut text = serde_json::to_string_pretty(&value())
            .map_err(|e| Error::Failed(format!("cannot encode the JSON summary: {e}")))?;
        text.push('\n');
        print_out(&text)
    }
}

/// The record of a run (its `quality.json`), for `--json`.
pub(crate) fn run_record(out: &Path) -> Result<serde_json::Value> {
    let path = out.join("quality.json");
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    serde_json::from_str(&text).map_err(|e| Error::bad_file(&path, e.to_string()))
}

/// Prints to stdout; a closed pipe (`| head`) ends the output quietly instead of panicking.
pub(crate) fn print_out(text: &str) -> Result<()> {
    use std::io::Write;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(Error::io("<stdout>", e)),
        _ => Ok(()),
    }
}

/// A CSV table that ventrack wrote (a header line, then rows) as a JSON array of objects under
/// the same column names: integers and numbers as numbers (`{:e}` text round-trips exactly),
/// `NaN` and empty cells as null, anything else as text.
pub(crate) fn csv_rows_json(csv: &str) -> serde_json::Value {
    let mut lines = csv.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<&str> = lines.next().map_or(Vec::new(), |h| h.split(',').collect());
    let cell = |text: &str| -> serde_json::Value {
        let text = text.trim();
        if let Ok(i) = text.parse::<i64>() {
            return i.into();
        }
        match text.parse::<f64>() {
            Ok(x) if x.is_finite() => x.into(),
            Ok(_) => serde_json::Value::Null,
            Err(_) if text.is_empty() => serde_json::Value::Null,
            Err(_) => text.into(),
        }
    };
    let rows = lines.map(|line| {
        let object = header.iter().zip(line.split(','));
        serde_json::Value::Object(object.map(|(k, v)| (k.to_string(), cell(v))).collect())
    });
    serde_json::Value::Array(rows.collect())
}

/// Chan-Vese options, shared by `segment` and `boundary`; the defaults are
/// [`ChanVeseParams::default`]'s.
#[derive(Debug, Clone, clap::Args)]
pub struct ChanVeseArgs {
    /// Segment with Chan-Vese (eq. (2)-(3), scikit-image's scheme) instead of a threshold.
    #[arg(long)]
    pub chan_vese: bool,
    /// Chan-Vese: weight of the contour length.
    #[arg(long, default_value_t = ChanVeseParams::default().mu)]
    pub mu: f64,
    /// Chan-Vese: weight of the inside area.
    #[arg(long, default_value_t = ChanVeseParams::default().nu)]
    pub nu: f64,
    /// Chan-Vese: weight of the inside fit.
    #[arg(long, default_value_t = ChanVeseParams::default().lambda1)]
    pub lambda1: f64,
    /// Chan-Vese: weight of the outside fit.
    #[arg(long, default_value_t = ChanVeseParams::default().lambda2)]
    pub lambda2: f64,
    /// Chan-Vese: width of the regularised delta.
    #[arg(long, default_value_t = ChanVeseParams::default().epsilon)]
    pub epsilon: f64,
    /// Chan-Vese: time step.
    #[arg(long, default_value_t = ChanVeseParams::default().dt)]
    pub dt: f64,
    /// Chan-Vese: stop when the RMS change per iteration is at most this.
    #[arg(long, default_value_t = ChanVeseParams::default().tol)]
    pub tol: f64,
    /// Chan-Vese: iteration limit.
    #[arg(long, default_value_t = ChanVeseParams::default().max_num_iter)]
    pub max_iter: usize,
    /// Chan-Vese start: scikit-image's checkerboard, or the threshold segmentation.
    #[arg(long, value_enum, default_value_t = CvInit::Checkerboard)]
    pub init: CvInit,
}

/// Chan-Vese starting level set on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CvInit {
    /// `sin(pi x / 5) sin(pi y / 5) (sin(pi z / 5))`.
    Checkerboard,
    /// The threshold (or Otsu) segmentation's mask.
    Threshold,
}

impl ChanVeseArgs {
    /// The library parameters.
    pub fn params(&self) -> ChanVeseParams {
        ChanVeseParams {
            mu: self.mu,
            nu: self.nu,
            lambda1: self.lambda1,
            lambda2: self.lambda2,
            epsilon: self.epsilon,
            dt: self.dt,
            tol: self.tol,
            max_num_iter: self.max_iter,
        }
    }

    /// Runs Chan-Vese on `img`, starting from `threshold_mask()` when asked.
    pub fn run(
        &self,
        img: &Volume,
        threshold_mask: impl FnOnce() -> Result<Volume>,
    ) -> Result<ChanVeseResult> {
        let init = match self.init {
            CvInit::Checkerboard => InitLevelSet::Checkerboard,
            CvInit::Threshold => InitLevelSet::Mask(threshold_mask()?),
        };
        levelset::chan_vese(img, &self.params(), &init)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spacings_and_seeds_parse() {
        assert_eq!(parse_spacing("0.5,0.5").unwrap(), [0.5, 0.5, 1.0]);
        assert_eq!(parse_spacing("1,2,3").unwrap(), [1.0, 2.0, 3.0]);
        assert!(parse_spacing("1").is_err());
        assert!(parse_spacing("1,-2").is_err());
        assert_eq!(parse_spacing_one_or_three("0.5").unwrap(), [0.5; 3]);
        assert!(parse_spacing_one_or_three("1,2").is_err());
        assert_eq!(parse_seed("3,4").unwrap(), [3, 4, 0]);
        assert!(parse_seed("3").is_err());
        assert!(parse_seed("a,b").unwrap_err().starts_with("'a'"));
    }

    #[test]
    fn csv_rows_keep_names_and_exact_numbers() {
        let x = 0.1f64 + 0.2;
        let v = csv_rows_json(&format!("step,to,max,name\n3,{x:e},NaN,a b\n"));
        let row = &v[0];
        assert_eq!(row["step"], 3);
        assert!(row["step"].is_i64());
        assert_eq!(row["to"].as_f64(), Some(x));
        assert!(row["max"].is_null());
        assert_eq!(row["name"], "a b");
        assert_eq!(v.as_array().map(Vec::len), Some(1));
    }
}
