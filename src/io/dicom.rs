//! DICOM series reading (uncompressed transfer syntaxes), through the `dicom-object` crate.
//!
//! The files of one series (same `SeriesInstanceUID`) become one volume: slices sorted by their
//! position along the slice normal, `RescaleSlope` / `RescaleIntercept` applied to the stored
//! values (masked to `BitsStored`, signed if `PixelRepresentation` is 1), so CT comes out in
//! Hounsfield units.
//!
//! # Geometry
//! World coordinates are the file's patient coordinates, unchanged: LPS, in mm (`x` toward the
//! patient's left, `y` toward the back, `z` toward the head). This is the same rule as for
//! NIfTI, whose RAS+ coordinates are also kept as they are: ventrack never converts between the
//! two, so a NIfTI converted from a DICOM series (RAS+) has the same voxels at world positions
//! with `x` and `y` negated. Scans compared with each other (registration, a time series)
//! should therefore come in one format.
//!
//! Voxel `(i, j, k)` is column `i`, row `j` of slice `k` (slices in increasing position along
//! the normal `n = r x c`), at world
//! `ImagePositionPatient(slice 0) + i * dx * r + j * dy * c + k * dz * n`, with `(r, c)` the two
//! direction cosines of `ImageOrientationPatient` and `PixelSpacing = (dy, dx)` (row spacing
//! first). So [`Volume::direction`] has columns `(r, c, n)` (a rotation, determinant +1) and
//! `dz` is the distance between consecutive slice positions, which must be uniform within 1 %
//! and along `n` (a tilted-gantry series, whose slices are sheared, is refused). A single file
//! is a 2D volume whose `dz` is its `SliceThickness` (1 if absent).

use std::path::{Path, PathBuf};

use dicom_object::{open_file, InMemDicomObject, Tag};
use nalgebra::{Matrix3, Vector3};

use super::FormatError;
use crate::image::Volume;
use crate::{budget, Error, Result};

mod walk;

const SAMPLES_PER_PIXEL: Tag = Tag(0x0028, 0x0002);
const NUMBER_OF_FRAMES: Tag = Tag(0x0028, 0x0008);
const ROWS: Tag = Tag(0x0028, 0x0010);
const COLUMNS: Tag = Tag(0x0028, 0x0011);
const PIXEL_SPACING: Tag = Tag(0x0028, 0x0030);
const BITS_ALLOCATED: Tag = Tag(0x0028, 0x0100);
const BITS_STORED: Tag = Tag(0x0028, 0x0101);
const HIGH_BIT: Tag = Tag(0x0028, 0x0102);
const PIXEL_REPRESENTATION: Tag = Tag(0x0028, 0x0103);
const RESCALE_INTERCEPT: Tag = Tag(0x0028, 0x1052);
const RESCALE_SLOPE: Tag = Tag(0x0028, 0x1053);
const SLICE_THICKNESS: Tag = Tag(0x0018, 0x0050);
const IMAGE_POSITION: Tag = Tag(0x0020, 0x0032);
const IMAGE_ORIENTATION: Tag = Tag(0x0020, 0x0037);
const SERIES_UID: Tag = Tag(0x0020, 0x000E);
const PIXEL_DATA: Tag = Tag(0x7FE0, 0x0010);

/// Transfer syntaxes whose pixel data is stored uncompressed (native): implicit VR little
/// endian, explicit VR little endian, deflated explicit VR little endian, explicit VR big endian.
const NATIVE_SYNTAXES: [&str; 4] = [
    "1.2.840.10008.1.2",
    "1.2.840.10008.1.2.1",
    "1.2.840.10008.1.2.1.99",
    "1.2.840.10008.1.2.2",
];

/// Tolerance on direction cosines (unit length, orthogonality, equality between slices).
const DIR_TOL: f64 = 1e-3;

/// One slice as read from its file, values already rescaled.
struct Slice {
    path: PathBuf,
    series: String,
    rows: usize,
    cols: usize,
    position: Vector3<f64>,
    row_dir: Vector3<f64>,
    col_dir: Vector3<f64>,
    /// `[dx, dy]`: spacing along a row (between columns), then along a column (between rows).
    spacing: [f64; 2],
    thickness: Option<f64>,
    data: Vec<f32>,
}

/// A required element, or the error naming it.
fn element<'a>(
    obj: &'a InMemDicomObject,
    tag: Tag,
    path: &Path,
    what: &str,
) -> Result<&'a dicom_object::mem::InMemElement> {
    obj.element(tag).map_err(|_| {
        FormatError::MissingElement {
            name: what.to_string(),
            tag: tag.to_string(),
        }
        .in_file(path)
    })
}

fn floats(obj: &InMemDicomObject, tag: Tag, path: &Path, what: &str) -> Result<Vec<f64>> {
    element(obj, tag, path, what)?
        .to_multi_float64()
        .map_err(|e| Error::bad_file(path, format!("bad {what}: {e}")))
}

fn int(obj: &InMemDicomObject, tag: Tag, path: &Path, what: &str) -> Result<i64> {
    element(obj, tag, path, what)?
        .to_int::<i64>()
        .map_err(|e| Error::bad_file(path, format!("bad {what}: {e}")))
}

/// An optional integer element: `None` if absent, an error if present but unreadable.
fn opt_int(obj: &InMemDicomObject, tag: Tag, path: &Path, what: &str) -> Result<Option<i64>> {
    match obj.element_opt(tag).ok().flatten() {
        None => Ok(None),
        Some(e) if e.to_str().is_ok_and(|t| t.trim().is_empty()) => Ok(None),
        Some(e) => e
            .to_int::<i64>()
            .map(Some)
            .map_err(|err| Error::bad_file(path, format!("bad {what}: {err}"))),
    }
}

/// An optional decimal element: `None` if absent or empty, an error if present but unreadable.
fn opt_float(obj: &InMemDicomObject, tag: Tag, path: &Path, what: &str) -> Result<Option<f64>> {
    match obj.element_opt(tag).ok().flatten() {
        None => Ok(None),
        Some(e) if e.to_str().is_ok_and(|t| t.trim().is_empty()) => Ok(None),
        Some(e) => e
            .to_float64()
            .map(Some)
            .map_err(|err| Error::bad_file(path, format!("bad {what}: {err}"))),
    }
}

/// How the pixels of a slice are stored: size, sample width and the bits that hold the value.
struct PixelLayout {
    rows: usize,
    cols: usize,
    /// `BitsAllocated`: 8, 16 or 32.
    bits: i64,
    /// `BitsStored`.
    stored: i64,
    /// `HighBit`.
    high: i64,
    /// `PixelRepresentation` 1: two's complement.
    signed: bool,
}

/// One grey sample per pixel, one frame, and a consistent bit layout.
fn pixel_layout(obj: &InMemDicomObject, path: &Path) -> Result<PixelLayout> {
    let samples = opt_int(obj, SAMPLES_PER_PIXEL, path, "SamplesPerPixel")?.unwrap_or(1);
    if samples != 1 {
        return Err(FormatError::SamplesPerPixel { samples }.in_file(path));
    }
    let frames = opt_int(obj, NUMBER_OF_FRAMES, path, "NumberOfFrames")?.unwrap_or(1);
    if frames != 1 {
        return Err(FormatError::MultiFrame { frames }.in_file(path));
    }
    let rows = int(obj, ROWS, path, "Rows")?;
    let cols = int(obj, COLUMNS, path, "Columns")?;
    if rows <= 0 || cols <= 0 {
        return Err(FormatError::NoPixels { cols, rows }.in_file(path));
    }
    let d = [rows as u64, cols as u64];
    budget::check_dims(&format!("{}: Rows x Columns", path.display()), &d, 8)?;
    let bits = int(obj, BITS_ALLOCATED, path, "BitsAllocated")?;
    if !matches!(bits, 8 | 16 | 32) {
        return Err(FormatError::BitsAllocated { bits }.in_file(path));
    }
    let stored = opt_int(obj, BITS_STORED, path, "BitsStored")?.unwrap_or(bits);
    let high = opt_int(obj, HIGH_BIT, path, "HighBit")?.unwrap_or(stored - 1);
    if stored < 1 || stored > bits || high < stored - 1 || high >= bits {
        return Err(FormatError::BitLayout { bits, stored, high }.in_file(path));
    }
    let signed = int(obj, PIXEL_REPRESENTATION, path, "PixelRepresentation")? == 1;
    Ok(PixelLayout {
        rows: rows as usize,
        cols: cols as usize,
        bits,
        stored,
        high,
        signed,
    })
}

/// Where a slice is: `ImagePositionPatient`, the two unit directions of
/// `ImageOrientationPatient` and `[dx, dy]` from `PixelSpacing`.
struct SlicePlacement {
    position: Vector3<f64>,
    row_dir: Vector3<f64>,
    col_dir: Vector3<f64>,
    spacing: [f64; 2],
}

fn slice_placement(obj: &InMemDicomObject, path: &Path) -> Result<SlicePlacement> {
    let ipp = floats(obj, IMAGE_POSITION, path, "ImagePositionPatient")?;
    let iop = floats(obj, IMAGE_ORIENTATION, path, "ImageOrientationPatient")?;
    let ps = floats(obj, PIXEL_SPACING, path, "PixelSpacing")?;
    if ipp.len() != 3 || iop.len() != 6 || ps.len() != 2 {
        return Err(FormatError::PlacementCounts {
            position: ipp.len(),
            orientation: iop.len(),
            spacing: ps.len(),
        }
        .in_file(path));
    }
    if ps.iter().any(|&s| !(s.is_finite() && s > 0.0)) {
        return Err(FormatError::PixelSpacing {
            spacing: [ps[0], ps[1]],
        }
        .in_file(path));
    }
    let row_dir = Vector3::new(iop[0], iop[1], iop[2]);
    let col_dir = Vector3::new(iop[3], iop[4], iop[5]);
    if !((row_dir.norm() - 1.0).abs() <= DIR_TOL
        && (col_dir.norm() - 1.0).abs() <= DIR_TOL
        && row_dir.dot(&col_dir).abs() <= DIR_TOL)
    {
        let mut cosines = [0.0; 6];
        cosines.copy_from_slice(&iop);
        return Err(FormatError::Orientation { cosines }.in_file(path));
    }
    Ok(SlicePlacement {
        position: Vector3::new(ipp[0], ipp[1], ipp[2]),
        row_dir: row_dir.normalize(),
        col_dir: col_dir.normalize(),
        spacing: [ps[1], ps[0]],
    })
}

/// The `SeriesInstanceUID`, empty when absent.
fn series_uid(obj: &InMemDicomObject) -> String {
    obj.element_opt(SERIES_UID)
        .ok()
        .flatten()
        .and_then(|e| {
            e.to_str()
                .ok()
                .map(|s| s.trim_end_matches(['\0', ' ']).to_string())
        })
        .unwrap_or_default()
}

/// `(RescaleSlope, RescaleIntercept)`, `(1, 0)` when absent.
fn rescale(obj: &InMemDicomObject, path: &Path) -> Result<(f64, f64)> {
    let slope = opt_float(obj, RESCALE_SLOPE, path, "RescaleSlope")?.unwrap_or(1.0);
    let intercept = opt_float(obj, RESCALE_INTERCEPT, path, "RescaleIntercept")?.unwrap_or(0.0);
    if !(slope.is_finite() && slope != 0.0 && intercept.is_finite()) {
        return Err(FormatError::Rescale { slope, intercept }.in_file(path));
    }
    Ok((slope, intercept))
}

/// The native pixel data's bytes, refusing compressed (encapsulated) data and short data.
fn pixel_bytes<'a>(
    obj: &'a InMemDicomObject,
    path: &Path,
    syntax: &str,
    layout: &PixelLayout,
) -> Result<std::borrow::Cow<'a, [u8]>> {
    let pixel = obj
        .element(PIXEL_DATA)
        .map_err(|_| FormatError::NoPixelData.in_file(path))?;
    let compressed = || {
        FormatError::Compressed {
            syntax: syntax.to_string(),
        }
        .in_file(path)
    };
    if !NATIVE_SYNTAXES.contains(&syntax) {
        return Err(compressed());
    }
    // Encapsulated (fragmented) pixel data has no primitive bytes.
    let bytes = pixel.to_bytes().map_err(|_| compressed())?;
    let needed = layout.rows * layout.cols * (layout.bits as usize / 8);
    if bytes.len() < needed {
        return Err(FormatError::PixelDataShort {
            bytes: bytes.len(),
            needed,
        }
        .in_file(path));
    }
    Ok(bytes)
}

/// The stored values (masked to `BitsStored`, sign-extended if signed), rescaled.
fn pixel_values(bytes: &[u8], layout: &PixelLayout, (slope, intercept): (f64, f64)) -> Vec<f32> {
    let width = layout.bits as usize / 8;
    let stored = layout.stored;
    // The parser hands values over in native byte order, whatever the file's.
    let shift = (layout.high + 1 - stored) as u32;
    let mask: u64 = (1u64 << stored) - 1;
    let sign_bit: u64 = 1u64 << (stored - 1);
    bytes[..layout.rows * layout.cols * width]
        .chunks_exact(width)
        .map(|c| {
            let word = match width {
                1 => c[0] as u64,
                2 => u16::from_ne_bytes([c[0], c[1]]) as u64,
                _ => u32::from_ne_bytes([c[0], c[1], c[2], c[3]]) as u64,
            };
            let v = (word >> shift) & mask;
            let v = if layout.signed && v & sign_bit != 0 {
                v as i64 - (1i64 << stored)
            } else {
                v as i64
            };
            (v as f64 * slope + intercept) as f32
        })
        .collect()
}

/// Reads one file of a series: its layout, placement, series and rescaled values.
fn read_slice(path: &Path) -> Result<Slice> {
    walk::check_lengths(path, &super::input::read_input(path)?)?;
    let obj = open_file(path)
        .map_err(|e| Error::bad_file(path, format!("not a readable DICOM file: {e}")))?;
    let syntax = obj
        .meta()
        .transfer_syntax()
        .trim_end_matches(['\0', ' '])
        .to_string();
    let layout = pixel_layout(&obj, path)?;
    let place = slice_placement(&obj, path)?;
    let series = series_uid(&obj);
    let rescale = rescale(&obj, path)?;
    let thickness = opt_float(&obj, SLICE_THICKNESS, path, "SliceThickness")?
        .filter(|t| t.is_finite() && *t > 0.0);
    let bytes = pixel_bytes(&obj, path, &syntax, &layout)?;
    let data = pixel_values(&bytes, &layout, rescale);
    Ok(Slice {
        path: path.to_path_buf(),
        series,
        rows: layout.rows,
        cols: layout.cols,
        position: place.position,
        row_dir: place.row_dir,
        col_dir: place.col_dir,
        spacing: place.spacing,
        thickness,
        data,
    })
}

/// Reads a DICOM series (the given files, one series) as one volume, slices sorted by position
/// along their normal, values rescaled (Hounsfield units for CT); geometry as in the module
/// notes. Files of another series, size, pixel spacing or orientation, repeated positions,
/// uneven or sheared slice spacing and compressed pixel data are refused, naming the file.
/// `source` (the folder or file asked for) names the error when there are no files.
pub fn read_dicom_series(source: &Path, files: &[PathBuf]) -> Result<Volume> {
    if files.is_empty() {
        return Err(FormatError::NoDicomFiles.in_file(source));
    }
    let mut slices = files
        .iter()
        .map(|f| read_slice(f))
        .collect::<Result<Vec<_>>>()?;
    check_same_series(&slices)?;
    let first = &slices[0];
    let normal = first.row_dir.cross(&first.col_dir).normalize();
    slices.sort_by(|a, b| a.position.dot(&normal).total_cmp(&b.position.dot(&normal)));
    let dz = slice_spacing(&slices, &normal)?;
    let first = &slices[0];
    let direction = Matrix3::from_columns(&[first.row_dir, first.col_dir, normal]);
    let dims = [first.cols, first.rows, slices.len()];
    let origin = [first.position.x, first.position.y, first.position.z];
    let spacing = [first.spacing[0], first.spacing[1], dz];
    let data = slices.into_iter().flat_map(|s| s.data).collect();
    Ok(Volume {
        dims,
        spacing,
        origin,
        direction,
        data,
    })
}

/// Every slice must share the first one's series, size, pixel spacing and orientation.
fn check_same_series(slices: &[Slice]) -> Result<()> {
    let first = &slices[0];
    for s in &slices[1..] {
        let cause = if s.series != first.series {
            FormatError::OtherSeries {
                series: s.series.clone(),
                first: first.path.clone(),
                first_series: first.series.clone(),
            }
        } else if (s.rows, s.cols) != (first.rows, first.cols) {
            FormatError::OtherSize {
                cols: s.cols,
                rows: s.rows,
                first: first.path.clone(),
                first_cols: first.cols,
                first_rows: first.rows,
            }
        } else if (0..2).any(|a| (s.spacing[a] - first.spacing[a]).abs() > 1e-6 * first.spacing[a])
        {
            FormatError::OtherPixelSpacing {
                spacing: s.spacing,
                first: first.path.clone(),
                first_spacing: first.spacing,
            }
        } else if (s.row_dir - first.row_dir).norm() > DIR_TOL
            || (s.col_dir - first.col_dir).norm() > DIR_TOL
        {
            FormatError::OtherOrientation {
                first: first.path.clone(),
            }
        } else {
            continue;
        };
        return Err(cause.in_file(&s.path));
    }
    Ok(())
}

/// The distance between consecutive slices (sorted along `normal`), checked to be uniform and
/// along the normal; `SliceThickness` (or 1) for a single slice.
fn slice_spacing(slices: &[Slice], normal: &Vector3<f64>) -> Result<f64> {
    let first = &slices[0];
    if slices.len() == 1 {
        return Ok(first.thickness.unwrap_or(1.0));
    }
    let z: Vec<f64> = slices.iter().map(|s| s.position.dot(normal)).collect();
    let mean = (z[z.len() - 1] - z[0]) / (z.len() - 1) as f64;
    // The typical gap (lower median), so that a missing or extra slice is the one named.
    let mut gaps: Vec<f64> = z.windows(2).map(|w| w[1] - w[0]).collect();
    gaps.sort_by(f64::total_cmp);
    let typical = gaps[(gaps.len() - 1) / 2];
    let tiny = 1e-6 * mean.abs().max(1.0);
    for k in 1..slices.len() {
        if z[k] - z[k - 1] <= tiny {
            return Err(FormatError::SamePosition {
                other: slices[k - 1].path.clone(),
            }
            .in_file(&slices[k].path));
        }
    }
    for k in 1..slices.len() {
        let (s, prev, gap) = (&slices[k], &slices[k - 1], z[k] - z[k - 1]);
        if (gap - typical).abs() > 0.01 * typical {
            return Err(FormatError::UnevenSpacing {
                gap,
                previous: prev.path.clone(),
                typical,
            }
            .in_file(&s.path));
        }
    }
    for (s, zk) in slices.iter().zip(&z).skip(1) {
        let along = s.position - first.position;
        let off = (along - (zk - z[0]) * normal).norm();
        if off > 0.01 * mean {
            return Err(FormatError::Sheared {
                off,
                first: first.path.clone(),
            }
            .in_file(&s.path));
        }
    }
    Ok(mean)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::{read_volume, VolumeReadOptions};
    use dicom_core::value::{PixelFragmentSequence, PrimitiveValue};
    use dicom_core::{dicom_value, VR};
    use dicom_object::mem::InMemElement;
    use dicom_object::meta::FileMetaTableBuilder;

    const EXPLICIT_LE: &str = "1.2.840.10008.1.2.1";
    const IMPLICIT_LE: &str = "1.2.840.10008.1.2";
    const JPEG_BASELINE: &str = "1.2.840.10008.1.2.4.50";

    /// Pixel data of a synthetic slice.
    enum Pixels {
        /// 16-bit words, signed or not per `PixelRepresentation`.
        Words(Vec<u16>),
        /// No PixelData element.
        Missing,
        /// One encapsulated (compressed) fragment.
        Encapsulated,
    }

    /// One synthetic slice: 3 columns, 2 rows, 16 bits, slope 2 / intercept -1024.
    struct Spec {
        series: &'static str,
        syntax: &'static str,
        position: Vector3<f64>,
        orientation: [f64; 6],
        cols: u16,
        signed: bool,
        bits_stored: u16,
        pixels: Pixels,
    }

    /// Row and column directions of an oblique slice: neither is a patient axis.
    fn oblique() -> (Vector3<f64>, Vector3<f64>) {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        (Vector3::new(h, h, 0.0), Vector3::new(-0.5, 0.5, -h))
    }

    fn spec(position: Vector3<f64>, values: Vec<i16>) -> Spec {
        let (r, c) = oblique();
        Spec {
            series: "1.2.9",
            syntax: EXPLICIT_LE,
            position,
            orientation: [r.x, r.y, r.z, c.x, c.y, c.z],
            cols: 3,
            signed: true,
            bits_stored: 16,
            pixels: Pixels::Words(values.into_iter().map(|v| v as u16).collect()),
        }
    }

    fn ds(values: &[f64]) -> PrimitiveValue {
        PrimitiveValue::Strs(values.iter().map(|v| format!("{v:.10}")).collect())
    }

    fn write(path: &Path, s: &Spec) {
        let uid = format!(
            "1.2.826.0.1.{}",
            path.file_stem().unwrap().len() + s.cols as usize
        );
        let el = |tag: Tag, vr: VR, v: PrimitiveValue| InMemElement::new(tag, vr, v);
        let mut obj = InMemDicomObject::from_element_iter([
            el(
                Tag(0x0008, 0x0016),
                VR::UI,
                dicom_value!(Str, "1.2.840.10008.5.1.4.1.1.2"),
            ),
            el(Tag(0x0008, 0x0018), VR::UI, dicom_value!(Str, uid.clone())),
            el(SLICE_THICKNESS, VR::DS, ds(&[2.5])),
            el(SERIES_UID, VR::UI, dicom_value!(Str, s.series)),
            el(IMAGE_POSITION, VR::DS, ds(s.position.as_slice())),
            el(IMAGE_ORIENTATION, VR::DS, ds(&s.orientation)),
            el(SAMPLES_PER_PIXEL, VR::US, dicom_value!(U16, 1)),
            el(
                Tag(0x0028, 0x0004),
                VR::CS,
                dicom_value!(Str, "MONOCHROME2"),
            ),
            el(ROWS, VR::US, dicom_value!(U16, 2)),
            el(COLUMNS, VR::US, dicom_value!(U16, s.cols)),
            el(PIXEL_SPACING, VR::DS, ds(&[0.5, 0.8])),
            el(BITS_ALLOCATED, VR::US, dicom_value!(U16, 16)),
            el(BITS_STORED, VR::US, dicom_value!(U16, s.bits_stored)),
            el(HIGH_BIT, VR::US, dicom_value!(U16, s.bits_stored - 1)),
            el(
                PIXEL_REPRESENTATION,
                VR::US,
                dicom_value!(U16, s.signed as u16),
            ),
            el(RESCALE_INTERCEPT, VR::DS, ds(&[-1024.0])),
            el(RESCALE_SLOPE, VR::DS, ds(&[2.0])),
        ]);
        match &s.pixels {
            Pixels::Words(w) => {
                obj.put(el(
                    PIXEL_DATA,
                    VR::OW,
                    PrimitiveValue::U16(w.iter().copied().collect()),
                ));
            }
            Pixels::Missing => {}
            Pixels::Encapsulated => {
                obj.put(InMemElement::new(
                    PIXEL_DATA,
                    VR::OB,
                    PixelFragmentSequence::new(vec![], vec![vec![0xFFu8, 0xD8, 0xFF, 0xD9]]),
                ));
            }
        }
        let file = obj
            .with_meta(
                FileMetaTableBuilder::new()
                    .transfer_syntax(s.syntax)
                    .media_storage_sop_class_uid("1.2.840.10008.5.1.4.1.1.2")
                    .media_storage_sop_instance_uid(uid),
            )
            .unwrap();
        file.write_to_file(path).unwrap();
    }

    /// Stored value of voxel `(i, j)` of slice `k`: distinct everywhere, some negative.
    fn raw(i: usize, j: usize, k: usize) -> i16 {
        (100 * k + 10 * j + i) as i16 - 5
    }

    fn slice_values(k: usize) -> Vec<i16> {
        (0..2)
            .flat_map(|j| (0..3).map(move |i| raw(i, j, k)))
            .collect()
    }

    fn p0() -> Vector3<f64> {
        Vector3::new(-10.0, 20.0, 30.0)
    }

    /// Position of slice `k` at `gap` mm steps along the oblique normal.
    fn at(k: f64, gap: f64) -> Vector3<f64> {
        let (r, c) = oblique();
        p0() + k * gap * r.cross(&c)
    }

    fn read(path: &Path) -> Result<Volume> {
        read_volume(path, &VolumeReadOptions::default())
    }

    #[test]
    fn an_oblique_series_given_out_of_order_is_sorted_rescaled_and_placed() {
        let dir = tempfile::tempdir().unwrap();
        // File names against position order; one file in implicit VR (a legal mix).
        for (name, k) in [("a.dcm", 2), ("b.dcm", 0), ("c.dcm", 1)] {
            let mut s = spec(at(k as f64, 2.5), slice_values(k));
            if name == "b.dcm" {
                s.syntax = IMPLICIT_LE;
            }
            write(&dir.path().join(name), &s);
        }
        let vol = read(dir.path()).unwrap();
        assert_eq!(vol.dims, [3, 2, 3]);
        for k in 0..3 {
            for j in 0..2 {
                for i in 0..3 {
                    let hu = 2.0 * raw(i, j, k) as f32 - 1024.0;
                    assert_eq!(vol.get(i, j, k), hu, "voxel ({i}, {j}, {k})");
                }
            }
        }
        assert_eq!(vol.get(0, 0, 0), -1034.0);
        // PixelSpacing is (row spacing, column spacing) = (dy, dx).
        assert!((vol.spacing[0] - 0.8).abs() < 1e-9 && (vol.spacing[1] - 0.5).abs() < 1e-9);
        assert!((vol.spacing[2] - 2.5).abs() < 1e-6, "{:?}", vol.spacing);
        let (r, c) = oblique();
        let n = r.cross(&c);
        let expected = Matrix3::from_columns(&[r, c, n]);
        assert!(
            (vol.direction - expected).norm() < 1e-6,
            "{}",
            vol.direction
        );
        assert!((vol.direction.determinant() - 1.0).abs() < 1e-6);
        // World positions are the files' LPS coordinates: voxel (i, j, k) of slice k's file.
        for (i, j, k) in [(0, 0, 0), (2, 1, 2), (1, 0, 1)] {
            let want = at(k as f64, 2.5) + i as f64 * 0.8 * r + j as f64 * 0.5 * c;
            let got = vol.world([i as f64, j as f64, k as f64]);
            assert!(
                (got - want).norm() < 1e-6,
                "({i}, {j}, {k}): {got} vs {want}"
            );
        }
        // A glob of the same files reads the same volume.
        assert_eq!(read(&dir.path().join("*.dcm")).unwrap(), vol);
    }

    #[test]
    fn a_single_file_is_a_2d_slice_with_its_thickness() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("one.dcm");
        write(&f, &spec(p0(), slice_values(0)));
        let vol = read(&f).unwrap();
        assert_eq!(vol.dims, [3, 2, 1]);
        assert!(vol.is_2d());
        assert!((vol.spacing[2] - 2.5).abs() < 1e-9);
        assert_eq!(vol.get(2, 1, 0), 2.0 * raw(2, 1, 0) as f32 - 1024.0);
        assert!((Vector3::from(vol.origin) - p0()).norm() < 1e-9);
    }

    #[test]
    fn stored_bits_are_masked_and_sign_extended() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("s.dcm");
        // 12 stored bits, junk in the 4 unused high bits (allowed by the standard).
        let mut s = spec(p0(), vec![]);
        s.bits_stored = 12;
        s.signed = false;
        s.pixels = Pixels::Words(vec![0xF005, 0x0FFF, 0xA000, 0, 1, 2]);
        write(&f, &s);
        let v = read(&f).unwrap();
        assert_eq!(
            &v.data[..3],
            &[2.0 * 5.0 - 1024.0, 2.0 * 4095.0 - 1024.0, -1024.0]
        );
        // Signed 12-bit: 0x0FFF is -1, 0x0800 is -2048.
        s.signed = true;
        s.pixels = Pixels::Words(vec![0xF0FF, 0x0FFF, 0x0800, 0, 1, 2]);
        write(&f, &s);
        let v = read(&f).unwrap();
        assert_eq!(
            &v.data[..3],
            &[2.0 * 255.0 - 1024.0, -1026.0, -2.0 * 2048.0 - 1024.0]
        );
    }

    /// Reads `dir`, expecting a bad-input error naming `file` and containing `words`.
    fn assert_refused(dir: &Path, file: &str, words: &str) {
        let e = read(dir).unwrap_err();
        let msg = e.to_string();
        assert_eq!(e.exit_code(), 2, "{msg}");
        assert!(msg.contains(file) && msg.contains(words), "{msg}");
    }

    #[test]
    fn bad_series_are_refused_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let put = |name: &str, s: Spec| write(&d.join(name), &s);
        put("a.dcm", spec(at(0.0, 2.5), slice_values(0)));
        put("b.dcm", spec(at(1.0, 2.5), slice_values(1)));
        assert!(read(d).is_ok());
        // A mixed series.
        put(
            "c.dcm",
            Spec {
                series: "1.2.10",
                ..spec(at(2.0, 2.5), slice_values(2))
            },
        );
        assert_refused(d, "c.dcm", "series '1.2.10'");
        // Non-uniform slice spacing: a slice missing between b and c.
        put("c.dcm", spec(at(3.0, 2.5), slice_values(2)));
        assert_refused(d, "c.dcm", "uneven spacing");
        // Two slices at one position.
        put("c.dcm", spec(at(1.0, 2.5), slice_values(2)));
        assert_refused(d, "same position", "b.dcm");
        // Another size.
        put(
            "c.dcm",
            Spec {
                cols: 4,
                ..spec(at(2.0, 2.5), [0; 8].to_vec())
            },
        );
        assert_refused(d, "c.dcm", "4x2");
        // Another orientation.
        let mut s = spec(at(2.0, 2.5), slice_values(2));
        s.orientation = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
        put("c.dcm", s);
        assert_refused(d, "c.dcm", "orientation");
        // Sheared (tilted gantry): the slice steps along the normal and along a column.
        let (_, c) = oblique();
        put("c.dcm", spec(at(2.0, 2.5) + 0.5 * c, slice_values(2)));
        assert_refused(d, "c.dcm", "sheared");
        // No pixel data.
        put(
            "c.dcm",
            Spec {
                pixels: Pixels::Missing,
                ..spec(at(2.0, 2.5), vec![])
            },
        );
        assert_refused(d, "c.dcm", "no PixelData");
        // Too little pixel data.
        put("c.dcm", spec(at(2.0, 2.5), vec![1, 2, 3]));
        assert_refused(d, "c.dcm", "PixelData holds 6 bytes");
        // Compressed transfer syntax: a clear error, not a panic.
        let jpeg = Spec {
            syntax: JPEG_BASELINE,
            pixels: Pixels::Encapsulated,
            ..spec(at(2.0, 2.5), vec![])
        };
        put("c.dcm", jpeg);
        assert_refused(
            d,
            "c.dcm",
            "compressed (transfer syntax 1.2.840.10008.1.2.4.50)",
        );
        // Encapsulated pixel data under a native syntax label is refused the same way.
        put(
            "c.dcm",
            Spec {
                pixels: Pixels::Encapsulated,
                ..spec(at(2.0, 2.5), vec![])
            },
        );
        assert_refused(d, "c.dcm", "compressed");
        // Not DICOM at all.
        std::fs::write(d.join("c.dcm"), b"not dicom").unwrap();
        assert_refused(d, "c.dcm", "not a readable DICOM");
        // An empty folder of .dcm files is no series.
        let e = read_dicom_series(d, &[]).unwrap_err();
        assert!(e.to_string().contains("no DICOM"), "{e}");
    }
}
