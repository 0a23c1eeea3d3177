//! VTU (VTK XML UnstructuredGrid): writing as inline base64 binary with a UInt64 header,
//! optionally zlib-compressed, and reading through [`super::xml`].

use super::grid::{build_mesh, RawGrid};
use super::xml::{self, XmlFile};
use super::{pvd::xml_escape, write_atomic, AnyMesh, Fields, FormatError, ReadOptions};
use crate::geometry::{Dim, Dimension, Mesh};
use crate::{Error, Result};
use base64::Engine;
use rayon::prelude::*;
use std::io::Write;
use std::path::Path;

/// Options for writing VTK XML files.
#[derive(Debug, Clone, Copy)]
pub struct VtuOptions {
    /// Compress every array with zlib (`compressor="vtkZLibDataCompressor"`), the default:
    /// files several times smaller, written about as fast (the blocks compress in parallel).
    pub compress: bool,
}

impl Default for VtuOptions {
    fn default() -> Self {
        VtuOptions { compress: true }
    }
}

/// Writes `mesh` with its `region` (cell) and `boundary_id` (point) arrays and any extra
/// `fields` as a zlib-compressed VTU file. 2D points get z = 0.
pub fn write_vtu<const D: usize>(path: &Path, mesh: &Mesh<D>, fields: &Fields) -> Result<()>
where
    Dim<D>: Dimension<D>,
{
    write_vtu_with(path, mesh, fields, &VtuOptions::default())
}

/// [`write_vtu`] with options (compression).
pub fn write_vtu_with<const D: usize>(
    path: &Path,
    mesh: &Mesh<D>,
    fields: &Fields,
    opts: &VtuOptions,
) -> Result<()>
where
    Dim<D>: Dimension<D>,
{
    field_lengths(fields, mesh.n_points(), mesh.n_cells())?;
    write_atomic(path, |w| write_vtu_to(w, mesh, fields, opts))
}

/// Checks that every extra array has one tuple per point or per cell.
pub(crate) fn field_lengths(
    fields: &Fields,
    np: usize,
    nc: usize,
) -> std::result::Result<(), FormatError> {
    let floats = [("point", &fields.point, np), ("cell", &fields.cell, nc)];
    let ints = [
        ("point", &fields.point_int, np),
        ("cell", &fields.cell_int, nc),
    ];
    let wide = (fields.point_i64.iter()).map(|(a, v, c)| ("point", a, v.len(), *c, np));
    let lists = floats
        .iter()
        .flat_map(|(k, l, n)| l.iter().map(move |(a, v, c)| (*k, a, v.len(), *c, *n)))
        .chain(
            ints.iter()
                .flat_map(|(k, l, n)| l.iter().map(move |(a, v, c)| (*k, a, v.len(), *c, *n))),
        )
        .chain(wide);
    for (kind, name, len, ncomp, n) in lists {
        {
            if ncomp == 0 || len != n * ncomp {
                return Err(FormatError::FieldLength {
                    kind: kind.to_string(),
                    name: name.clone(),
                    len,
                    tuples: n,
                    components: ncomp,
                });
            }
        }
    }
    Ok(())
}

/// [`field_lengths`] as a message.
pub(crate) fn check_fields(
    fields: &Fields,
    np: usize,
    nc: usize,
) -> std::result::Result<(), String> {
    field_lengths(fields, np, nc).map_err(|e| e.to_string())
}

/// The `<VTKFile ...>` opening line.
pub(crate) fn header(kind: &str, opts: &VtuOptions) -> String {
    let comp = if opts.compress {
        " compressor=\"vtkZLibDataCompressor\""
    } else {
        ""
    };
    format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"{kind}\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\"{comp}>\n"
    )
}

/// The `FieldData` block with `TimeValue`, if the fields carry a time, and the integer field
/// data (the mesh `generation`), one tuple each.
pub(crate) fn write_time(
    w: &mut dyn Write,
    fields: &Fields,
    opts: &VtuOptions,
) -> std::io::Result<()> {
    if fields.time.is_none() && fields.field_int.is_empty() {
        return Ok(());
    }
    writeln!(w, "    <FieldData>")?;
    if let Some(t) = fields.time {
        write_array(w, "TimeValue", "Float64", 1, &t.to_le_bytes(), opts)?;
    }
    for (name, v) in &fields.field_int {
        write_array_of(w, name, "Int64", [1, 1], &v.to_le_bytes(), opts)?;
    }
    writeln!(w, "    </FieldData>")
}

fn write_vtu_to<const D: usize>(
    w: &mut dyn Write,
    mesh: &Mesh<D>,
    fields: &Fields,
    opts: &VtuOptions,
) -> std::io::Result<()>
where
    Dim<D>: Dimension<D>,
{
    let np = mesh.n_points();
    let nc = mesh.n_cells();
    w.write_all(header("UnstructuredGrid", opts).as_bytes())?;
    writeln!(w, "  <UnstructuredGrid>")?;
    write_time(w, fields, opts)?;
    writeln!(
        w,
        "    <Piece NumberOfPoints=\"{np}\" NumberOfCells=\"{nc}\">"
    )?;
    writeln!(w, "      <PointData>")?;
    let bid: Vec<u8> = mesh
        .boundary_id
        .iter()
        .flat_map(|&b| (b as i32).to_le_bytes())
        .collect();
    write_array(w, "boundary_id", "Int32", 1, &bid, opts)?;
    write_fields(w, &fields.point, opts)?;
    write_int_fields(w, &fields.point_int, opts)?;
    write_i64_fields(w, &fields.point_i64, opts)?;
    writeln!(w, "      </PointData>")?;
    writeln!(w, "      <CellData>")?;
    let reg: Vec<u8> = mesh.regions.iter().flat_map(|r| r.to_le_bytes()).collect();
    write_array(w, "region", "Int32", 1, &reg, opts)?;
    write_fields(w, &fields.cell, opts)?;
    write_int_fields(w, &fields.cell_int, opts)?;
    writeln!(w, "      </CellData>")?;
    write_points(w, &mesh.points, opts)?;
    writeln!(w, "      <Cells>")?;
    let nv = D + 1;
    let conn: Vec<u8> = mesh
        .cells
        .iter()
        .flat_map(|&v| (v as i64).to_le_bytes())
        .collect();
    write_array(w, "connectivity", "Int64", 1, &conn, opts)?;
    let offsets: Vec<u8> = (1..=nc)
        .flat_map(|c| ((c * nv) as i64).to_le_bytes())
        .collect();
    write_array(w, "offsets", "Int64", 1, &offsets, opts)?;
    let types = vec![<Dim<D>>::VTK_CELL; nc];
    write_array(w, "types", "UInt8", 1, &types, opts)?;
    writeln!(w, "      </Cells>")?;
    writeln!(w, "    </Piece>")?;
    writeln!(w, "  </UnstructuredGrid>")?;
    writeln!(w, "</VTKFile>")
}

/// The `<Points>` block (z = 0 in 2D).
pub(crate) fn write_points<const D: usize>(
    w: &mut dyn Write,
    points: &[crate::geometry::Point<D>],
    opts: &VtuOptions,
) -> std::io::Result<()> {
    writeln!(w, "      <Points>")?;
    let mut pts = Vec::with_capacity(points.len() * 24);
    for p in points {
        for k in 0..3 {
            let c = if k < D { p[k] } else { 0.0 };
            pts.extend_from_slice(&c.to_le_bytes());
        }
    }
    write_array(w, "Points", "Float64", 3, &pts, opts)?;
    writeln!(w, "      </Points>")
}

/// Extra arrays as Float64.
pub(crate) fn write_fields(
    w: &mut dyn Write,
    list: &[(String, Vec<f64>, usize)],
    opts: &VtuOptions,
) -> std::io::Result<()> {
    for (name, v, ncomp) in list {
        let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        write_array(w, name, "Float64", *ncomp, &bytes, opts)?;
    }
    Ok(())
}

/// Extra integer arrays as Int32, then the 64-bit ones (`fields.point_i64`) as Int64.
pub(crate) fn write_int_fields(
    w: &mut dyn Write,
    list: &[(String, Vec<i32>, usize)],
    opts: &VtuOptions,
) -> std::io::Result<()> {
    for (name, v, ncomp) in list {
        let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        write_array(w, name, "Int32", *ncomp, &bytes, opts)?;
    }
    Ok(())
}

/// Extra 64-bit integer arrays as Int64.
pub(crate) fn write_i64_fields(
    w: &mut dyn Write,
    list: &[(String, Vec<i64>, usize)],
    opts: &VtuOptions,
) -> std::io::Result<()> {
    for (name, v, ncomp) in list {
        let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        write_array(w, name, "Int64", *ncomp, &bytes, opts)?;
    }
    Ok(())
}

/// Block size of compressed arrays (VTK reads any).
const BLOCK: usize = 1 << 16;

/// One `DataArray` with inline base64 data. Uncompressed: the UInt64 byte count followed by the
/// bytes, encoded as one base64 stream. Compressed: the block header
/// `[nblocks, block, last, sizes...]` and the zlib blocks, encoded as two streams (as VTK does).
pub(crate) fn write_array(
    w: &mut dyn Write,
    name: &str,
    ty: &str,
    ncomp: usize,
    bytes: &[u8],
    opts: &VtuOptions,
) -> std::io::Result<()> {
    let tuples = usize::from(name == "TimeValue");
    write_array_of(w, name, ty, [ncomp, tuples], bytes, opts)
}

/// [`write_array`] with `[components, tuples]`; a `NumberOfTuples` attribute (field data)
/// when `tuples > 0`.
fn write_array_of(
    w: &mut dyn Write,
    name: &str,
    ty: &str,
    [ncomp, tuples]: [usize; 2],
    bytes: &[u8],
    opts: &VtuOptions,
) -> std::io::Result<()> {
    let tuples = if tuples > 0 {
        format!(" NumberOfTuples=\"{tuples}\"")
    } else {
        String::new()
    };
    writeln!(
        w,
        "        <DataArray type=\"{ty}\" Name=\"{}\" NumberOfComponents=\"{ncomp}\" format=\"binary\"{tuples}>",
        xml_escape(name)
    )?;
    let engine = &base64::engine::general_purpose::STANDARD;
    w.write_all(b"          ")?;
    if opts.compress {
        // Blocks are independent: compress them in parallel, at zlib's fast level (the
        // default level is several times slower for a few percent smaller files).
        let blocks: Vec<Vec<u8>> = bytes
            .par_chunks(BLOCK)
            .map(|c| {
                let mut z = flate2::write::ZlibEncoder::new(
                    Vec::with_capacity(c.len() / 2),
                    flate2::Compression::fast(),
                );
                z.write_all(c)?;
                z.finish()
            })
            .collect::<std::io::Result<_>>()?;
        let last = bytes.len() % BLOCK;
        let mut head: Vec<u64> = vec![blocks.len() as u64, BLOCK as u64, last as u64];
        head.extend(blocks.iter().map(|b| b.len() as u64));
        let head: Vec<u8> = head.iter().flat_map(|x| x.to_le_bytes()).collect();
        w.write_all(engine.encode(&head).as_bytes())?;
        w.write_all(engine.encode(blocks.concat()).as_bytes())?;
    } else {
        let mut raw = Vec::with_capacity(8 + bytes.len());
        raw.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
        raw.extend_from_slice(bytes);
        w.write_all(&encode_base64(&raw))?;
    }
    writeln!(w)?;
    writeln!(w, "        </DataArray>")
}

/// Base64 of `raw` as one padded stream, encoded in parallel chunks of a multiple of 3 bytes
/// (so only the last chunk is padded).
fn encode_base64(raw: &[u8]) -> Vec<u8> {
    const CHUNK: usize = 3 << 16;
    let engine = &base64::engine::general_purpose::STANDARD;
    let mut enc = vec![0u8; raw.len().div_ceil(3) * 4];
    raw.par_chunks(CHUNK)
        .zip(enc.par_chunks_mut(CHUNK / 3 * 4))
        .for_each(|(i, o)| {
            // `o` holds exactly the encoded length of `i` (4 per 3 bytes, rounded up).
            let _ = engine.encode_slice(i, o);
        });
    enc
}

/// Reads a file into memory and parses it as VTK XML.
pub(crate) fn read_xml(path: &Path) -> Result<XmlFile> {
    let bytes = super::input::read_input(path)?;
    xml::parse(&bytes).map_err(|m| Error::bad_file(path, m))
}

/// The integer array `name` of `section` (`PointData`, `CellData` or `FieldData`) of a VTK
/// XML file (`.vtu`, `.vtp`), with its components per tuple; none when the file has no such
/// array. Refused (bad input, naming the file) when the array holds a non-integer.
pub fn read_int_array(path: &Path, section: &str, name: &str) -> Result<Option<(Vec<i64>, usize)>> {
    let mut file = read_xml(path)?;
    let Some(a) = file.take(section, Some(name)) else {
        return Ok(None);
    };
    let v = a
        .values
        .into_i64(name)
        .map_err(|m| Error::bad_file(path, m))?;
    Ok(Some((v, a.ncomp)))
}

/// [`read_int_array`] for any array as floats.
pub fn read_float_array(
    path: &Path,
    section: &str,
    name: &str,
) -> Result<Option<(Vec<f64>, usize)>> {
    let mut file = read_xml(path)?;
    Ok(file
        .take(section, Some(name))
        .map(|a| (a.values.into_f64(), a.ncomp)))
}

/// Reads a VTU file: points, triangles or tetrahedra, the `boundary_id` (or `fixed`) point
/// array and the `region` cell array.
pub fn read_vtu(path: &Path, opts: &ReadOptions) -> Result<AnyMesh> {
    let file = read_xml(path)?;
    vtu_to_mesh(file, opts).map_err(|m| Error::bad_file(path, m))
}

fn vtu_to_mesh(mut f: XmlFile, opts: &ReadOptions) -> std::result::Result<AnyMesh, String> {
    if f.kind != "UnstructuredGrid" {
        return Err(format!(
            "expected a VTK UnstructuredGrid, found type \"{}\"",
            f.kind
        ));
    }
    let np = f.count("NumberOfPoints")?;
    let nc = f.count("NumberOfCells")?;
    let points = take_points(&mut f, np)?;
    let mut cell_array = |name: &str| {
        f.take("Cells", Some(name))
            .ok_or_else(|| format!("the <Cells> block has no '{name}' array"))
            .and_then(|a| a.values.into_i64(name))
    };
    let (conn, offsets, types) = if nc == 0 {
        (Vec::new(), Vec::new(), Vec::new())
    } else {
        (
            cell_array("connectivity")?,
            cell_array("offsets")?,
            cell_array("types")?,
        )
    };
    if offsets.len() != nc || types.len() != nc {
        return Err(format!(
            "NumberOfCells is {nc} but there are {} offsets and {} types",
            offsets.len(),
            types.len()
        ));
    }
    let types = types
        .into_iter()
        .map(|t| u8::try_from(t).map_err(|_| format!("unsupported cell type {t}")))
        .collect::<std::result::Result<_, _>>()?;
    let mut data = |section: &str, name: &str, n: usize| -> std::result::Result<_, String> {
        match f.take(section, Some(name)) {
            None => Ok(None),
            Some(a) => {
                let v = a.values.into_f64();
                if a.ncomp != 1 || v.len() != n {
                    return Err(format!(
                        "array '{name}' has {} values in {} components, expected {n} scalars",
                        v.len(),
                        a.ncomp
                    ));
                }
                Ok(Some(v))
            }
        }
    };
    let raw = RawGrid {
        points,
        conn,
        offsets,
        types,
        boundary_id: data("PointData", "boundary_id", np)?,
        fixed: data("PointData", "fixed", np)?,
        region: data("CellData", "region", nc)?,
    };
    build_mesh(raw, opts)
}

/// The `<Points>` array as 3D points, checked against `NumberOfPoints`.
pub(crate) fn take_points(
    f: &mut XmlFile,
    np: usize,
) -> std::result::Result<Vec<[f64; 3]>, String> {
    if np == 0 {
        return Ok(Vec::new());
    }
    let a = f
        .take("Points", None)
        .ok_or("the file has no <Points> array")?;
    if a.ncomp != 3 {
        return Err(format!("Points have {} components, expected 3", a.ncomp));
    }
    let v = a.values.into_f64();
    if v.len() != np * 3 {
        return Err(format!(
            "NumberOfPoints is {np} but the Points array holds {} coordinates",
            v.len()
        ));
    }
    Ok(v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Point;

    fn tet_mesh() -> Mesh<3> {
        let p = vec![
            Point::<3>::new(0.0, 0.0, 0.0),
            Point::<3>::new(1.0, 0.0, 0.0),
            Point::<3>::new(0.0, 1.0, 0.0),
            Point::<3>::new(0.0, 0.0, 1.0),
            Point::<3>::new(1.0, 1.0, 1.0),
        ];
        Mesh::<3>::new(p, vec![0, 1, 2, 3, 1, 2, 3, 4], Some(vec![1, 2]), true).unwrap()
    }

    #[test]
    fn round_trip_plain_and_compressed() {
        let m = tet_mesh();
        let dir = tempfile::tempdir().unwrap();
        for compress in [false, true] {
            let f = dir.path().join(format!("t{compress}.vtu"));
            let fields = Fields::default().cell("q", vec![1.0, 2.0], 1).at_time(0.5);
            write_vtu_with(&f, &m, &fields, &VtuOptions { compress }).unwrap();
            let AnyMesh::D3(r) = read_vtu(&f, &ReadOptions::default()).unwrap() else {
                panic!("expected 3D");
            };
            assert_eq!(r, m);
            let text = std::fs::read_to_string(&f).unwrap();
            assert_eq!(text.contains("vtkZLibDataCompressor"), compress);
            let mut x = read_xml(&f).unwrap();
            let t = x
                .take("FieldData", Some("TimeValue"))
                .unwrap()
                .values
                .into_f64();
            assert_eq!(t, vec![0.5]);
        }
    }

    #[test]
    fn parallel_base64_matches_the_sequential_one() {
        let e = &base64::engine::general_purpose::STANDARD;
        for n in [0usize, 1, 2, 3, 196_607, 196_608, 1_000_001] {
            let data: Vec<u8> = (0..n).map(|i| (i * 31 % 256) as u8).collect();
            assert_eq!(
                encode_base64(&data),
                e.encode(&data).into_bytes(),
                "n = {n}"
            );
        }
    }

    #[test]
    fn wrong_field_length_is_refused_before_writing() {
        let m = tet_mesh();
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("w.vtu");
        let e = write_vtu(&f, &m, &Fields::default().cell("q", vec![1.0], 1)).unwrap_err();
        assert!(e.to_string().contains("'q'"));
        assert!(!f.exists());
    }
}
