//! Volumes from files: [`read_volume`] chooses the reader (PNG, TIFF, NIfTI, VTK image data,
//! DICOM, folders and globs of slices) and [`write_volume`] / [`write_mask`] the writer.
//!
//! # Geometry conventions
//! Values are always kept in the order the file stores them: voxel `(i, j, k)` is column `i`,
//! row `j`, slice `k` as stored, so seed indices given on the command line are the ones an image
//! viewer shows. The geometry goes into [`Volume::origin`], [`Volume::spacing`] and
//! [`Volume::direction`]:
//! - NIfTI: the sform affine if `sform_code > 0`, else the qform (quaternion) if `qform_code > 0`,
//!   else the voxel sizes `pixdim` with origin 0. World coordinates are the file's (RAS+ mm).
//! - DICOM: `ImagePositionPatient` / `ImageOrientationPatient` / `PixelSpacing`, slices sorted by
//!   their position along the slice normal; world coordinates are the file's (LPS mm), not
//!   converted to RAS+ (nor NIfTI's to LPS), so a DICOM series and a NIfTI made from it differ
//!   by the sign of world `x` and `y`: compare scans in one format (see
//!   [`read_dicom_series`](super::read_dicom_series)).
//! - PNG and TIFF (and stacks of them) carry no geometry: the spacing is taken from
//!   [`VolumeReadOptions::spacing`] (default 1). Rows run downward in the file, but world `y`
//!   runs upward, so the direction matrix is `diag(1, -1, 1)` and the origin puts the
//!   bottom-left pixel of the first slice at world `(0, 0, 0)`: a curve that looks
//!   counter-clockwise on the screen is counter-clockwise in world coordinates, and so in the
//!   mesh. Slice `k` of a stack is at world `z = k * spacing[2]`.

use std::ffi::OsStr;
use std::fs::File;
use std::path::{Path, PathBuf};

use super::dicom::read_dicom_series;
use super::nifti::{read_nifti, write_nifti};
use super::png_tiff::{read_image, read_stack, write_mask_png, write_png};
use super::vti::{read_vti, write_vti};
use super::FormatError;
use crate::image::Volume;
use crate::Result;

/// Options for [`read_volume`].
#[derive(Debug, Clone, Default)]
pub struct VolumeReadOptions {
    /// Voxel size for formats that carry none (PNG, TIFF, folders of them); `None` means 1.
    /// Ignored for NIfTI and DICOM, whose headers give the geometry.
    pub spacing: Option<[f64; 3]>,
}

/// Reads an image or a volume: a `.png`, a `.tif`/`.tiff` (every page, as a stack), a `.nii` or
/// `.nii.gz`, a `.vti` (its active scalar array), a DICOM file (`.dcm`, or no extension with the
/// `DICM` magic) as one slice, a folder or a glob such as `scans/slice_*.png` (`*` and `?` in
/// the file name only) of the DICOM files of one series (sorted by position) or of PNG/TIFF
/// slices (in natural order).
pub fn read_volume(path: &Path, opts: &VolumeReadOptions) -> Result<Volume> {
    let name = path.file_name().and_then(OsStr::to_str).unwrap_or_default();
    if name.contains('*') || name.contains('?') {
        let files = glob_files(path)?;
        return read_files(path, &files, opts);
    }
    if path.is_dir() {
        let files = folder_files(path)?;
        return read_files(path, &files, opts);
    }
    super::input::input_len(path)?;
    match extension(path).as_str() {
        "png" | "tif" | "tiff" => read_image(path, opts),
        "nii" | "nii.gz" => read_nifti(path),
        "vti" => read_vti(path),
        "dcm" => read_dicom_series(path, &[path.to_path_buf()]),
        "" if is_dicom_file(path) => read_dicom_series(path, &[path.to_path_buf()]),
        other => Err(FormatError::UnknownImageFormat {
            extension: other.to_string(),
        }
        .in_file(path)),
    }
}

/// The lower-case extension, with `nii.gz` kept whole.
pub(super) fn extension(path: &Path) -> String {
    // Lossy: a name that is not UTF-8 (`scan\xff.nii.gz`) still has its extension.
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    if name.ends_with(".nii.gz") {
        return "nii.gz".into();
    }
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default()
}

/// Whether `path` is a DICOM file: a `.dcm`, or a file without extension (as scanners often
/// write them) that starts with the DICOM preamble and `DICM` magic. A `DICOMDIR` index is not.
pub(super) fn is_dicom_file(path: &Path) -> bool {
    match extension(path).as_str() {
        "dcm" => true,
        "" => {
            let name = path.file_name().and_then(OsStr::to_str).unwrap_or_default();
            !name.eq_ignore_ascii_case("DICOMDIR") && has_dicm_magic(path)
        }
        _ => false,
    }
}

/// Bytes 128..132 of a DICOM Part 10 file are `DICM`.
fn has_dicm_magic(path: &Path) -> bool {
    use std::io::Read as _;
    let mut head = [0u8; 132];
    File::open(path)
        .and_then(|mut f| f.read_exact(&mut head))
        .is_ok_and(|()| &head[128..] == b"DICM")
}

/// The files of a folder or glob as one volume: a DICOM series if there are DICOM files (and
/// no PNG/TIFF slices beside them), else a stack of slices. Other files are ignored.
fn read_files(source: &Path, files: &[PathBuf], opts: &VolumeReadOptions) -> Result<Volume> {
    let dicom: Vec<PathBuf> = files.iter().filter(|f| is_dicom_file(f)).cloned().collect();
    if dicom.is_empty() {
        return read_stack(source, files, opts);
    }
    if let Some(img) = files.iter().find(|f| is_slice_name(f)) {
        return Err(FormatError::MixedFolder {
            dicom: dicom[0].clone(),
            slice: img.clone(),
        }
        .in_file(source));
    }
    read_dicom_series(source, &dicom)
}

/// Whether `path` names a PNG or TIFF slice.
pub(super) fn is_slice_name(path: &Path) -> bool {
    matches!(extension(path).as_str(), "png" | "tif" | "tiff")
}

/// The files of a folder (not hidden), in natural order.
fn folder_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| super::input::unreadable(dir, &e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.is_file()
                && !p
                    .file_name()
                    .and_then(OsStr::to_str)
                    .unwrap_or(".")
                    .starts_with('.')
        })
        .collect();
    files.sort_by(|a, b| natural_cmp(&a.to_string_lossy(), &b.to_string_lossy()));
    if files.is_empty() {
        return Err(FormatError::EmptyFolder.in_file(dir));
    }
    Ok(files)
}

/// The files matching a glob whose `*` and `?` are in the file name, in natural order.
fn glob_files(pattern: &Path) -> Result<Vec<PathBuf>> {
    let dir = match pattern.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let pat = pattern
        .file_name()
        .and_then(OsStr::to_str)
        .unwrap_or_default()
        .to_string();
    let files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| super::input::unreadable(&dir, &e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(OsStr::to_str)
                .is_some_and(|n| glob_match(pat.as_bytes(), n.as_bytes()))
        })
        .collect();
    let mut files = files;
    files.sort_by(|a, b| natural_cmp(&a.to_string_lossy(), &b.to_string_lossy()));
    if files.is_empty() {
        return Err(FormatError::NoMatch.in_file(pattern));
    }
    Ok(files)
}

/// Whether `name` matches `pat` (`*`: any run of characters, `?`: one character).
fn glob_match(pat: &[u8], name: &[u8]) -> bool {
    match (pat.first(), name.first()) {
        (None, None) => true,
        (Some(b'*'), _) => {
            glob_match(&pat[1..], name) || (!name.is_empty() && glob_match(pat, &name[1..]))
        }
        (Some(b'?'), Some(_)) => glob_match(&pat[1..], &name[1..]),
        (Some(p), Some(n)) if p == n => glob_match(&pat[1..], &name[1..]),
        _ => false,
    }
}

/// Natural order: runs of digits compare by value, so `slice2` comes before `slice10`.
pub fn natural_cmp(a: &str, b: &str) -> std::cmp::Ordering {
    use std::cmp::Ordering;
    let (a, b) = (a.as_bytes(), b.as_bytes());
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        if a[i].is_ascii_digit() && b[j].is_ascii_digit() {
            let si = i;
            while i < a.len() && a[i].is_ascii_digit() {
                i += 1;
            }
            let sj = j;
            while j < b.len() && b[j].is_ascii_digit() {
                j += 1;
            }
            let da = std::str::from_utf8(&a[si..i])
                .unwrap_or("0")
                .trim_start_matches('0');
            let db = std::str::from_utf8(&b[sj..j])
                .unwrap_or("0")
                .trim_start_matches('0');
            let o = da.len().cmp(&db.len()).then_with(|| da.cmp(db));
            if o != Ordering::Equal {
                return o;
            }
        } else {
            let o = a[i].cmp(&b[j]);
            if o != Ordering::Equal {
                return o;
            }
            i += 1;
            j += 1;
        }
    }
    (a.len() - i).cmp(&(b.len() - j))
}

/// Writes a volume in the format its file name asks for: `.png` (2D only), `.vti`, `.nii` or
/// `.nii.gz`. `name` is the array name used in `.vti` files.
pub fn write_volume(path: &Path, vol: &Volume, name: &str) -> Result<()> {
    match extension(path).as_str() {
        "png" => write_png(path, vol),
        "vti" => write_vti(path, vol, name),
        "nii" | "nii.gz" => write_nifti(path, vol),
        other => Err(FormatError::UnknownVolumeOutput {
            extension: other.to_string(),
        }
        .in_file(path)),
    }
}

/// Writes a mask (values > 0 inside) as `.png` (0/255, 2D only), `.vti` or `.nii(.gz)` (0/1).
pub fn write_mask(path: &Path, mask: &Volume) -> Result<()> {
    let bin = mask.with_data(
        mask.data
            .iter()
            .map(|&v| if v > 0.0 { 1.0 } else { 0.0 })
            .collect(),
    );
    match extension(path).as_str() {
        "png" => write_mask_png(path, &bin),
        _ => write_volume(path, &bin, "mask"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn natural_order_compares_numbers_by_value() {
        let mut v = vec!["s10.png", "s2.png", "s1.png", "s02b.png"];
        v.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(v, ["s1.png", "s2.png", "s02b.png", "s10.png"]);
        assert!(glob_match(b"s*.png", b"s10.png"));
        assert!(!glob_match(b"s?.png", b"s10.png"));
    }

    #[test]
    fn not_an_image_is_bad_input_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        for name in ["x.png", "x.tif", "x.nii.gz", "x.nii"] {
            let p = dir.path().join(name);
            std::fs::write(&p, b"this is not an image").unwrap();
            let e = read_volume(&p, &VolumeReadOptions::default()).unwrap_err();
            assert_eq!(e.exit_code(), 2, "{name}: {e}");
            assert!(e.to_string().contains(name), "{e}");
        }
        let p = dir.path().join("x.txt");
        std::fs::write(&p, b"text").unwrap();
        assert_eq!(
            read_volume(&p, &VolumeReadOptions::default())
                .unwrap_err()
                .exit_code(),
            2
        );
    }
}
