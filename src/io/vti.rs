//! VTI (VTK XML ImageData) volumes: reading one scalar point array with its grid geometry, so
//! masks and level sets written as `.vti` (by ventrack or ParaView) can be read back, and
//! writing a grid with any number of scalar and vector point arrays (inline base64, through
//! the VTU writer's arrays).

use super::pvd::xml_escape;
use super::vtu::{header, read_xml, write_array, VtuOptions};
use super::{write_atomic, FormatError};
use crate::image::Volume;
use crate::Result;
use nalgebra::{Matrix3, Vector3};
use std::io::Write;
use std::path::Path;

/// Parses the `N` whitespace-separated numbers of attribute `key`, or `default` when absent.
fn numbers<const N: usize>(
    attrs: &std::collections::HashMap<String, String>,
    key: &str,
    default: Option<[f64; N]>,
) -> std::result::Result<[f64; N], FormatError> {
    let Some(text) = attrs.get(key) else {
        return default.ok_or_else(|| FormatError::VtiAttributeMissing {
            key: key.to_string(),
        });
    };
    let v: Vec<f64> = text
        .split_whitespace()
        .map(|x| x.parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| FormatError::VtiAttributeNotNumbers {
            key: key.to_string(),
            text: text.clone(),
        })?;
    if v.len() != N || v.iter().any(|x| !x.is_finite()) {
        return Err(FormatError::VtiAttributeCount {
            key: key.to_string(),
            text: text.clone(),
            count: N,
        });
    }
    let mut out = [0.0; N];
    out.copy_from_slice(&v);
    Ok(out)
}

/// Reads a `.vti` file as a volume: the `PointData` array named by its `Scalars` attribute
/// (the active scalars), else its first one-component array. The `Extent` start shifts the
/// origin; the `Direction` attribute (row-major, VTK 9) gives the axes (identity when absent).
pub fn read_vti(path: &Path) -> Result<Volume> {
    let f = read_xml(path)?;
    vti_to_volume(f).map_err(|e| e.in_file(path))
}

fn vti_to_volume(mut f: super::xml::XmlFile) -> std::result::Result<Volume, FormatError> {
    if f.kind != "ImageData" {
        return Err(FormatError::NotImageData { kind: f.kind });
    }
    let (ext_attr, key) = if f.piece.contains_key("Extent") {
        (&f.piece, "Extent")
    } else {
        (&f.dataset, "WholeExtent")
    };
    let e = numbers::<6>(ext_attr, key, None)?;
    if e.iter().any(|x| x.fract() != 0.0) || e[1] < e[0] || e[3] < e[2] || e[5] < e[4] {
        return Err(FormatError::VtiExtent {
            key: key.to_string(),
            extent: e,
        });
    }
    let dims = [
        (e[1] - e[0]) as usize + 1,
        (e[3] - e[2]) as usize + 1,
        (e[5] - e[4]) as usize + 1,
    ];
    let origin = numbers::<3>(&f.dataset, "Origin", Some([0.0; 3]))?;
    let spacing = numbers::<3>(&f.dataset, "Spacing", Some([1.0; 3]))?;
    if spacing.iter().any(|&s| s <= 0.0) {
        return Err(FormatError::VtiSpacing { spacing });
    }
    let d = numbers::<9>(
        &f.dataset,
        "Direction",
        Some([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]),
    )?;
    let direction = Matrix3::new(d[0], d[1], d[2], d[3], d[4], d[5], d[6], d[7], d[8]);
    let active = f.point_data.get("Scalars").cloned();
    let array = match active.as_deref() {
        Some(name) => f.take("PointData", Some(name)),
        None => None,
    }
    .or_else(|| {
        let i = f
            .arrays
            .iter()
            .position(|a| a.section == "PointData" && a.ncomp == 1)?;
        Some(f.arrays.remove(i))
    })
    .ok_or(FormatError::VtiNoScalars)?;
    if array.ncomp != 1 {
        return Err(FormatError::VtiComponents {
            name: array.name,
            components: array.ncomp,
        });
    }
    let n = dims[0] * dims[1] * dims[2];
    let values = array.values.into_f64();
    if values.len() != n {
        return Err(FormatError::VtiValues {
            name: array.name,
            len: values.len(),
            dims,
            expected: n,
        });
    }
    let start = Vector3::new(e[0] * spacing[0], e[2] * spacing[1], e[4] * spacing[2]);
    let o = Vector3::from(origin) + direction * start;
    Ok(Volume {
        dims,
        spacing,
        origin: [o.x, o.y, o.z],
        direction,
        data: values.into_iter().map(|v| v as f32).collect(),
    })
}

/// One named point array of a `.vti` file: `components` values per voxel, voxel-major.
#[derive(Debug, Clone, Copy)]
pub struct VtiArray<'a> {
    /// Array name shown in ParaView.
    pub name: &'a str,
    /// Values per voxel (1 for scalars, 3 for vectors).
    pub components: usize,
    /// `components * voxels` values, `i` fastest.
    pub values: &'a [f32],
}

/// Writes `vol` as VTK image data (`.vti`, XML, inline base64) with one scalar array `name`.
pub fn write_vti(path: &Path, vol: &Volume, name: &str) -> Result<()> {
    write_vti_arrays(
        path,
        vol,
        &[VtiArray {
            name,
            components: 1,
            values: &vol.data,
        }],
    )
}

/// Writes the geometry of `grid` and the given point arrays as VTK image data (`.vti`).
/// The direction matrix is written as the `Direction` attribute (VTK 9 and later honour it).
/// The first one-component array is the active `Scalars`, the first three-component one the
/// active `Vectors`.
pub fn write_vti_arrays(path: &Path, grid: &Volume, arrays: &[VtiArray]) -> Result<()> {
    let n = grid.len();
    for a in arrays {
        if a.components == 0 || a.values.len() != n * a.components {
            return Err(FormatError::VtiArrayLength {
                name: a.name.to_string(),
                len: a.values.len(),
                components: a.components,
                voxels: n,
            }
            .in_file(path));
        }
    }
    write_atomic(path, |w| write_vti_to(w, grid, arrays))
}

fn write_vti_to(w: &mut dyn Write, grid: &Volume, arrays: &[VtiArray]) -> std::io::Result<()> {
    let opts = VtuOptions::default();
    let [nx, ny, nz] = grid.dims;
    let (o, s, d) = (&grid.origin, &grid.spacing, &grid.direction);
    w.write_all(header("ImageData", &opts).as_bytes())?;
    writeln!(
        w,
        "  <ImageData WholeExtent=\"0 {} 0 {} 0 {}\" Origin=\"{} {} {}\" Spacing=\"{} {} {}\" Direction=\"{} {} {} {} {} {} {} {} {}\">",
        nx - 1, ny - 1, nz - 1,
        o[0], o[1], o[2],
        s[0], s[1], s[2],
        d[(0, 0)], d[(0, 1)], d[(0, 2)], d[(1, 0)], d[(1, 1)], d[(1, 2)], d[(2, 0)], d[(2, 1)], d[(2, 2)],
    )?;
    writeln!(
        w,
        "    <Piece Extent=\"0 {} 0 {} 0 {}\">",
        nx - 1,
        ny - 1,
        nz - 1
    )?;
    w.write_all(b"      <PointData")?;
    if let Some(a) = arrays.iter().find(|a| a.components == 1) {
        write!(w, " Scalars=\"{}\"", xml_escape(a.name))?;
    }
    if let Some(a) = arrays.iter().find(|a| a.components == 3) {
        write!(w, " Vectors=\"{}\"", xml_escape(a.name))?;
    }
    writeln!(w, ">")?;
    for a in arrays {
        let bytes: Vec<u8> = a.values.iter().flat_map(|v| v.to_le_bytes()).collect();
        write_array(w, a.name, "Float32", a.components, &bytes, &opts)?;
    }
    w.write_all(b"      </PointData>\n      <CellData>\n      </CellData>\n    </Piece>\n  </ImageData>\n</VTKFile>\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vti_round_trips_geometry_and_values() {
        let dir = tempfile::tempdir().unwrap();
        let mut v = Volume::filled([4, 3, 2], 0.0);
        v.spacing = [0.5, 0.25, 2.0];
        v.origin = [1.0, -2.0, 3.0];
        v.direction = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        for (i, x) in v.data.iter_mut().enumerate() {
            *x = i as f32 * 0.5 - 3.0;
        }
        let p = dir.path().join("v.vti");
        write_vti(&p, &v, "level_set").unwrap();
        let r = read_vti(&p).unwrap();
        assert_eq!(r.dims, v.dims);
        assert_eq!(r.spacing, v.spacing);
        assert_eq!(r.origin, v.origin);
        assert_eq!(r.direction, v.direction);
        assert_eq!(r.data, v.data);
        // With several arrays the active scalars (the first scalar array written) are read.
        let other: Vec<f32> = v.data.iter().map(|x| x + 100.0).collect();
        let q = dir.path().join("w.vti");
        write_vti_arrays(
            &q,
            &v,
            &[
                VtiArray {
                    name: "mask",
                    components: 1,
                    values: &other,
                },
                VtiArray {
                    name: "image",
                    components: 1,
                    values: &v.data,
                },
            ],
        )
        .unwrap();
        assert_eq!(read_vti(&q).unwrap().data, other);
    }

    #[test]
    fn bad_vti_is_an_error_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bad.vti");
        std::fs::write(
            &p,
            "<VTKFile type=\"ImageData\"><ImageData WholeExtent=\"0 1 0 1 0 1\">\
             <Piece Extent=\"0 1 0 1 0 1\"><PointData><DataArray type=\"Float32\" Name=\"a\" \
             format=\"ascii\">1 2 3</DataArray></PointData></Piece></ImageData></VTKFile>",
        )
        .unwrap();
        let e = read_vti(&p).unwrap_err().to_string();
        assert!(e.contains("bad.vti") && e.contains("needs 8"), "{e}");
    }

    #[test]
    fn vti_has_base64_arrays_of_the_right_size() {
        use base64::Engine as _;
        let dir = tempfile::tempdir().unwrap();
        let mut v = Volume::filled([3, 2, 2], 0.0);
        for (n, x) in v.data.iter_mut().enumerate() {
            *x = ((n * 37) % 251) as f32;
        }
        let p = dir.path().join("v.vti");
        write_vti(&p, &v, "image").unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        // zlib-compressed by default: the block header [1 block, block size, last = 48 bytes,
        // compressed size] as one base64 stream, the zlib block as another.
        assert!(text.contains("compressor=\"vtkZLibDataCompressor\""));
        let start = text.find("format=\"binary\">").unwrap() + 16;
        let body = text[start..].trim_start();
        let end = body.find('<').unwrap();
        let body = body[..end].trim();
        let engine = base64::engine::general_purpose::STANDARD;
        let head = engine.decode(&body[..44]).unwrap();
        let head: Vec<u64> = head
            .chunks(8)
            .map(|c| u64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!((head[0], head[2]), (1, 48));
        let zipped = engine.decode(&body[44..]).unwrap();
        assert_eq!(head[3] as usize, zipped.len());
        let mut raw = Vec::new();
        std::io::Read::read_to_end(&mut flate2::read::ZlibDecoder::new(&zipped[..]), &mut raw)
            .unwrap();
        let vals: Vec<f32> = raw
            .chunks(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(vals, v.data);
        assert!(text.contains("WholeExtent=\"0 2 0 1 0 1\""));
    }
}
