//! NIfTI-1 volumes (`.nii`, `.nii.gz`), the header parsed by the `nifti` crate and the data
//! read here at `vox_offset`: the geometry from the sform, else the qform, else the voxel
//! sizes (see the module notes of [`read_volume`](super::read_volume)); any grey voxel type,
//! scaled by `scl_slope` / `scl_inter`. Written as float32 with the geometry in the sform.

use std::io::Write;
use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use nifti::{NiftiHeader, NiftiType as T};

use super::{input, write_atomic, FormatError};
use crate::image::Volume;
use crate::{budget, Error, Result};

/// Splits a 3x3 linear map (columns: world step along each grid axis) into direction cosines
/// and spacing.
fn split_affine(path: &Path, a: &Matrix3<f64>) -> Result<(Matrix3<f64>, [f64; 3])> {
    let mut dir = *a;
    let mut spacing = [0.0; 3];
    for (c, sp) in spacing.iter_mut().enumerate() {
        let n = a.column(c).norm();
        if !(n.is_finite() && n > 0.0) {
            return Err(FormatError::AffineAxis { axis: c }.in_file(path));
        }
        *sp = n;
        dir.set_column(c, &(a.column(c) / n));
    }
    if dir.determinant().abs() < 1e-6 {
        return Err(FormatError::AffineSingular.in_file(path));
    }
    Ok((dir, spacing))
}

/// The grid size of a 2D or 3D image (more dimensions of size 1 are allowed).
fn nifti_dims(path: &Path, h: &NiftiHeader) -> Result<[usize; 3]> {
    let ndim = h.dim[0] as usize;
    if !(1..=7).contains(&ndim) {
        return Err(FormatError::NiftiRank {
            dim0: h.dim[0] as i64,
        }
        .in_file(path));
    }
    let dim = |a: usize| if a <= ndim { h.dim[a] as usize } else { 1 };
    if (4..=7).any(|a| dim(a) > 1) {
        return Err(FormatError::NiftiDimensions {
            ndim,
            dims: h.dim[1..=ndim].iter().map(|&d| d as i64).collect(),
        }
        .in_file(path));
    }
    let dims = [dim(1), dim(2), dim(3)];
    if dims.contains(&0) {
        return Err(FormatError::NoVoxels.in_file(path));
    }
    Ok(dims)
}

/// The voxel-to-world map of the header: its linear part (columns: world step along each grid
/// axis) and the origin, from the sform, else the qform, else `pixdim`.
fn nifti_affine(h: &NiftiHeader) -> (Matrix3<f64>, [f64; 3]) {
    let pix = |a: usize| {
        let p = h.pixdim[a] as f64;
        if p.is_finite() && p > 0.0 {
            p
        } else {
            1.0
        }
    };
    if h.sform_code > 0 {
        let r = [h.srow_x, h.srow_y, h.srow_z];
        let m = Matrix3::from_fn(|i, j| r[i][j] as f64);
        (m, [r[0][3] as f64, r[1][3] as f64, r[2][3] as f64])
    } else if h.qform_code > 0 {
        let (b, c, d) = (h.quatern_b as f64, h.quatern_c as f64, h.quatern_d as f64);
        let a = (1.0 - (b * b + c * c + d * d)).max(0.0).sqrt();
        #[rustfmt::skip]
        let r = Matrix3::new(
            a * a + b * b - c * c - d * d, 2.0 * (b * c - a * d), 2.0 * (b * d + a * c),
            2.0 * (b * c + a * d), a * a + c * c - b * b - d * d, 2.0 * (c * d - a * b),
            2.0 * (b * d - a * c), 2.0 * (c * d + a * b), a * a + d * d - c * c - b * b,
        );
        let qfac = if h.pixdim[0] < 0.0 { -1.0 } else { 1.0 };
        let s = Matrix3::from_diagonal(&Vector3::new(pix(1), pix(2), qfac * pix(3)));
        (
            r * s,
            [h.quatern_x as f64, h.quatern_y as f64, h.quatern_z as f64],
        )
    } else {
        (
            Matrix3::from_diagonal(&Vector3::new(pix(1), pix(2), pix(3))),
            [0.0; 3],
        )
    }
}

/// The bytes of one stored voxel of `t`, for the grey types read; `None` for the others.
fn voxel_bytes(t: T) -> Option<usize> {
    Some(match t {
        T::Uint8 | T::Int8 => 1,
        T::Uint16 | T::Int16 => 2,
        T::Uint32 | T::Int32 | T::Float32 => 4,
        T::Uint64 | T::Int64 | T::Float64 => 8,
        _ => return None,
    })
}

/// The voxel values as `f32` from the raw bytes of the data (voxels of type `t`).
fn voxel_values(raw: &[u8], t: T, big_endian: bool) -> Vec<f32> {
    macro_rules! conv {
        ($ty:ty, $n:expr) => {
            raw.chunks_exact($n)
                .map(|c| {
                    let mut a = [0u8; $n];
                    a.copy_from_slice(c);
                    (if big_endian {
                        <$ty>::from_be_bytes(a)
                    } else {
                        <$ty>::from_le_bytes(a)
                    }) as f32
                })
                .collect()
        };
    }
    match t {
        T::Uint8 => raw.iter().map(|&b| f32::from(b)).collect(),
        T::Int8 => raw.iter().map(|&b| f32::from(b as i8)).collect(),
        T::Uint16 => conv!(u16, 2),
        T::Int16 => conv!(i16, 2),
        T::Uint32 => conv!(u32, 4),
        T::Int32 => conv!(i32, 4),
        T::Float32 => conv!(f32, 4),
        T::Uint64 => conv!(u64, 8),
        T::Int64 => conv!(i64, 8),
        _ => conv!(f64, 8),
    }
}

/// The size of a NIfTI-1 header.
const HEADER_BYTES: usize = 348;
/// Where a single-file NIfTI-1's extensions start (the header plus its 4-byte extender).
const EXTENDER_END: usize = 352;

/// The byte order of a header from its `sizeof_hdr` (348 in the file's order; `true` for
/// big-endian), refusing other sizes and NIfTI-2 (540).
fn header_byte_order(path: &Path, head: &[u8]) -> Result<bool> {
    if head.len() < 4 {
        return Err(FormatError::NiftiHeaderSize { found: 0 }.in_file(path));
    }
    let b = [head[0], head[1], head[2], head[3]];
    let (le, be) = (i32::from_le_bytes(b), i32::from_be_bytes(b));
    match (le, be) {
        (348, _) => Ok(false),
        (_, 348) => Ok(true),
        (540, _) | (_, 540) => Err(FormatError::Nifti2.in_file(path)),
        _ => Err(FormatError::NiftiHeaderSize { found: le.into() }.in_file(path)),
    }
}

/// Where the voxel data start: `vox_offset`, checked to be a whole byte offset after the
/// header and its extender and inside the file (whose content is `len` bytes).
fn data_offset(path: &Path, h: &NiftiHeader, len: usize) -> Result<usize> {
    let v = f64::from(h.vox_offset);
    let bad = |problem: String| FormatError::NiftiVoxOffset { value: v, problem }.in_file(path);
    if !v.is_finite() {
        return Err(bad("not a finite number".into()));
    }
    if v.fract() != 0.0 {
        return Err(bad("not a whole number of bytes".into()));
    }
    if v < EXTENDER_END as f64 {
        return Err(bad(format!(
            "before the end of the header ({EXTENDER_END} bytes in a .nii)"
        )));
    }
    if v > len as f64 {
        return Err(bad(format!("beyond the file's {len} bytes")));
    }
    Ok(v as usize)
}

/// Checks the header extensions (when the extender says there are any): each `esize` a
/// positive multiple of 16 that ends at or before `vox_offset`.
fn check_extensions(path: &Path, bytes: &[u8], offset: usize, big_endian: bool) -> Result<()> {
    if bytes.get(HEADER_BYTES).copied().unwrap_or(0) == 0 {
        return Ok(());
    }
    let mut at = EXTENDER_END;
    while at + 8 <= offset {
        let b = [bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]];
        let size = i64::from(if big_endian {
            i32::from_be_bytes(b)
        } else {
            i32::from_le_bytes(b)
        });
        if size < 16 || size % 16 != 0 || at as i64 + size > offset as i64 {
            return Err(FormatError::NiftiExtension {
                at,
                size,
                vox_offset: offset,
            }
            .in_file(path));
        }
        at += size as usize;
    }
    Ok(())
}

/// The file's content: gunzipped when it starts with the gzip magic, within the budget.
fn nifti_bytes(path: &Path) -> Result<Vec<u8>> {
    let bytes = input::read_input(path)?;
    if bytes.starts_with(&[0x1f, 0x8b]) {
        return input::gunzip_input(path, &bytes);
    }
    Ok(bytes)
}

/// A header checked against its file.
struct Checked {
    header: NiftiHeader,
    dims: [usize; 3],
    /// The voxel type and its bytes.
    voxel: (T, usize),
    /// Where the voxels start.
    offset: usize,
    big_endian: bool,
}

/// The voxel type of the header, with its bytes (checked against `bitpix`).
fn voxel_type(path: &Path, h: &NiftiHeader) -> Result<(T, usize)> {
    let found = h
        .data_type()
        .ok()
        .and_then(|t| voxel_bytes(t).map(|b| (t, b)));
    let Some((t, each)) = found else {
        return Err(FormatError::VoxelType {
            name: h
                .data_type()
                .map_or(format!("code {}", h.datatype), |t| format!("{t:?}")),
        }
        .in_file(path));
    };
    if h.bitpix as usize != 8 * each {
        return Err(FormatError::NiftiBitpix {
            bitpix: h.bitpix,
            datatype: format!("{t:?}"),
            bits: 8 * each,
        }
        .in_file(path));
    }
    Ok((t, each))
}

/// The header, checked against the file: sizes, magic, data type, `bitpix`, `vox_offset`,
/// extensions, and the voxels' bytes within the file and the budget.
fn checked_header(path: &Path, bytes: &[u8]) -> Result<Checked> {
    let big_endian = header_byte_order(path, bytes)?;
    if bytes.len() < HEADER_BYTES {
        return Err(Error::bad_file(
            path,
            format!(
                "not a NIfTI file: {} bytes, shorter than the {HEADER_BYTES}-byte header",
                bytes.len()
            ),
        ));
    }
    let h = NiftiHeader::from_reader(&bytes[..HEADER_BYTES])
        .map_err(|e| Error::bad_file(path, format!("not a readable NIfTI header: {e}")))?;
    if &h.magic != b"n+1\0" {
        return Err(FormatError::NiftiMagic {
            found: String::from_utf8_lossy(&h.magic).escape_debug().to_string(),
        }
        .in_file(path));
    }
    let dims = nifti_dims(path, &h)?;
    let voxel = voxel_type(path, &h)?;
    let offset = data_offset(path, &h, bytes.len())?;
    check_extensions(path, bytes, offset, big_endian)?;
    let d = dims.map(|d| d as u64);
    budget::check_dims(&format!("{}: the voxels", path.display()), &d, 4)?;
    let n = dims[0] * dims[1] * dims[2];
    let available = (bytes.len() - offset) / voxel.1;
    if available < n {
        return Err(FormatError::VoxelCount {
            found: available,
            expected: n,
        }
        .in_file(path));
    }
    Ok(Checked {
        header: h,
        dims,
        voxel,
        offset,
        big_endian,
    })
}

/// Reads a NIfTI-1 file (`.nii` or `.nii.gz`) as a volume. The header is parsed by the
/// `nifti` crate but the data are read here, at `vox_offset` (the crate reads them right
/// after the extensions, which misplaces a file padded before its data), after every size in
/// the header is checked against the file and the budget.
pub(super) fn read_nifti(path: &Path) -> Result<Volume> {
    let bytes = nifti_bytes(path)?;
    let c = checked_header(path, &bytes)?;
    let h = &c.header;
    let (lin, origin) = nifti_affine(h);
    let (direction, spacing) = split_affine(path, &lin)?;
    let n = c.dims[0] * c.dims[1] * c.dims[2];
    let (t, each) = c.voxel;
    let mut data = voxel_values(&bytes[c.offset..c.offset + n * each], t, c.big_endian);
    drop(bytes);
    let (slope, inter) = (h.scl_slope, h.scl_inter);
    if slope != 0.0 && slope.is_finite() && inter.is_finite() && (slope != 1.0 || inter != 0.0) {
        for v in &mut data {
            *v = *v * slope + inter;
        }
    }
    Ok(Volume {
        dims: c.dims,
        spacing,
        origin,
        direction,
        data,
    })
}

/// Writes a volume as NIfTI-1 (`.nii`, or gzip-compressed if the name ends in `.gz`), float32,
/// with its geometry as the sform (and `sform_code` 2, aligned) so it re-reads identically.
pub fn write_nifti(path: &Path, vol: &Volume) -> Result<()> {
    write_nifti_with(path, vol, &NiftiCopy::default())
}

/// The world frame a volume's coordinates are in: the file's own (see
/// [`read_volume`](super::read_volume)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WorldFrame {
    /// NIfTI's RAS+ (x toward the patient's right, y anterior, z superior), also used as is
    /// for PNG, TIFF and VTK image data, which carry no anatomy.
    #[default]
    Ras,
    /// DICOM's LPS (x toward the patient's left, y posterior, z superior).
    Lps,
}

/// How [`write_nifti_with`] writes a copy for viewers (ITK-SNAP, FSLeyes, 3D Slicer).
#[derive(Debug, Clone, Copy, Default)]
pub struct NiftiCopy {
    /// The frame of the volume's world coordinates: an LPS one is turned into RAS+, as NIfTI
    /// requires (x and y negated).
    pub frame: WorldFrame,
    /// Store as unsigned 8-bit labels (masks) rather than float32.
    pub labels: bool,
    /// Write a single slice as a 3D volume of depth 1 (`dim[0] = 3`), as viewers expect.
    pub one_slice_volume: bool,
}

/// The frame of the scan file or folder `path` as [`read_volume`](super::read_volume) reads
/// it: LPS for DICOM (a `.dcm`, an extension-less DICOM file, or a folder holding them), the
/// file's own (RAS+) otherwise.
pub fn world_frame_of(path: &Path) -> WorldFrame {
    let dicom = |p: &Path| {
        let ext = super::volume::extension(p);
        ext == "dcm" || (ext.is_empty() && super::volume::is_dicom_file(p))
    };
    let is_dicom = if path.is_dir() {
        std::fs::read_dir(path).is_ok_and(|d| {
            d.filter_map(|e| e.ok())
                .any(|e| e.path().is_file() && dicom(&e.path()))
        })
    } else {
        dicom(path)
    };
    if is_dicom {
        WorldFrame::Lps
    } else {
        WorldFrame::Ras
    }
}

/// [`write_nifti`] with options: the frame conversion, the voxel type and the depth of a
/// single slice.
pub fn write_nifti_with(path: &Path, vol: &Volume, opts: &NiftiCopy) -> Result<()> {
    if vol.dims.iter().any(|&d| d > i16::MAX as usize) {
        return Err(FormatError::NiftiTooLarge { max: i16::MAX }.in_file(path));
    }
    let mut body = nifti_header(vol, opts);
    if opts.labels {
        body.reserve(vol.len());
        body.extend(vol.data.iter().map(|&v| v.clamp(0.0, 255.0).round() as u8));
    } else {
        body.reserve(4 * vol.len());
        for v in &vol.data {
            body.extend_from_slice(&v.to_le_bytes());
        }
    }
    let gz = path.to_string_lossy().to_ascii_lowercase().ends_with(".gz");
    write_atomic(path, |f| {
        if gz {
            let mut e = flate2::write::GzEncoder::new(f, flate2::Compression::new(6));
            e.write_all(&body)?;
            e.finish()?;
            Ok(())
        } else {
            f.write_all(&body)
        }
    })
}

/// The 352 bytes before the voxels: header and an empty extension flag.
fn nifti_header(vol: &Volume, opts: &NiftiCopy) -> Vec<u8> {
    let mut h = vec![0u8; 352];
    let put_i32 =
        |h: &mut Vec<u8>, at: usize, v: i32| h[at..at + 4].copy_from_slice(&v.to_le_bytes());
    let put_i16 =
        |h: &mut Vec<u8>, at: usize, v: i16| h[at..at + 2].copy_from_slice(&v.to_le_bytes());
    let put_f32 =
        |h: &mut Vec<u8>, at: usize, v: f32| h[at..at + 4].copy_from_slice(&v.to_le_bytes());
    put_i32(&mut h, 0, 348);
    let ndim = if vol.is_2d() && !opts.one_slice_volume {
        2
    } else {
        3
    };
    let dims = [
        ndim,
        vol.dims[0] as i16,
        vol.dims[1] as i16,
        vol.dims[2] as i16,
        1,
        1,
        1,
        1,
    ];
    for (a, &d) in dims.iter().enumerate() {
        put_i16(&mut h, 40 + 2 * a, d);
    }
    let (datatype, bitpix) = if opts.labels { (2, 8) } else { (16, 32) }; // UINT8, FLOAT32
    put_i16(&mut h, 70, datatype);
    put_i16(&mut h, 72, bitpix);
    put_f32(&mut h, 76, 1.0); // pixdim[0] = qfac
    for a in 0..3 {
        put_f32(&mut h, 80 + 4 * a, vol.spacing[a] as f32);
    }
    put_f32(&mut h, 108, 352.0); // vox_offset
    put_f32(&mut h, 112, 1.0); // scl_slope
    h[123] = 2; // xyzt_units: mm
    put_i16(&mut h, 252, 0); // qform_code
    put_i16(&mut h, 254, 2); // sform_code: aligned
                             // LPS to RAS+: world x and y change sign.
    let flip = |r: usize| match (opts.frame, r) {
        (WorldFrame::Lps, 0 | 1) => -1.0,
        _ => 1.0,
    };
    for r in 0..3 {
        for c in 0..3 {
            let v = flip(r) * vol.direction[(r, c)] * vol.spacing[c];
            put_f32(&mut h, 280 + 16 * r + 4 * c, v as f32);
        }
        put_f32(&mut h, 280 + 16 * r + 12, (flip(r) * vol.origin[r]) as f32);
    }
    h[344..348].copy_from_slice(b"n+1\0");
    h
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::{read_volume, VolumeReadOptions};

    #[test]
    fn nifti_round_trip_keeps_oblique_geometry() {
        let dir = tempfile::tempdir().unwrap();
        let mut v = Volume::filled([5, 4, 3], 0.0);
        for (n, x) in v.data.iter_mut().enumerate() {
            *x = ((n * 37) % 251) as f32 * 0.5;
        }
        let r = nalgebra::Rotation3::from_euler_angles(0.3, -0.2, 0.5);
        v.direction = *r.matrix();
        v.spacing = [0.7, 1.1, 2.5];
        v.origin = [-10.0, 4.0, 30.0];
        for name in ["v.nii", "v.nii.gz"] {
            let p = dir.path().join(name);
            write_nifti(&p, &v).unwrap();
            let back = read_volume(&p, &VolumeReadOptions::default()).unwrap();
            assert_eq!(back.dims, v.dims);
            assert_eq!(back.data, v.data);
            for ijk in [[0.0, 0.0, 0.0], [4.0, 3.0, 2.0], [1.0, 2.0, 0.5]] {
                assert!((back.world(ijk) - v.world(ijk)).norm() < 1e-4);
            }
        }
    }

    #[test]
    fn an_lps_copy_is_ras_and_a_slice_is_a_one_slice_volume() {
        let dir = tempfile::tempdir().unwrap();
        let mut v = Volume::filled([4, 3, 1], 1.0);
        v.spacing = [0.5, 0.8, 2.0];
        v.origin = [10.0, -20.0, 5.0];
        let p = dir.path().join("m.nii.gz");
        let copy = NiftiCopy {
            frame: WorldFrame::Lps,
            labels: true,
            one_slice_volume: true,
        };
        write_nifti_with(&p, &v, &copy).unwrap();
        let back = read_volume(&p, &VolumeReadOptions::default()).unwrap();
        assert_eq!(back.dims, [4, 3, 1]);
        assert_eq!(back.data, v.data);
        for ijk in [[0.0, 0.0, 0.0], [3.0, 2.0, 0.0]] {
            let (a, b) = (back.world(ijk), v.world(ijk));
            assert!((a[0] + b[0]).abs() < 1e-5 && (a[1] + b[1]).abs() < 1e-5);
            assert!((a[2] - b[2]).abs() < 1e-5);
        }
    }
}
