//! Legacy VTK (`.vtk`, optionally gzip-compressed).
//!
//! Read: ASCII or BINARY (big-endian) files, of any version up to 5.1 (both the count-prefixed
//! cell lists of versions 2 to 4 and the OFFSETS / CONNECTIVITY arrays of 5.x), with
//! - `DATASET UNSTRUCTURED_GRID`: a mesh of triangles or tetrahedra ([`read_legacy_vtk`]), or
//!   a triangle surface ([`read_legacy_vtk_surface`], triangles only);
//! - `DATASET POLYDATA`: a surface ([`read_legacy_vtk_surface`]): `POLYGONS` of triangles (3D)
//!   or `LINES` (2D, z = 0). Polygons with more than three vertices, `VERTICES` and
//!   `TRIANGLE_STRIPS` are refused with a message: a boundary surface must be triangulated
//!   first (as for OBJ and VTP), so the reader never picks a diagonal on its own.
//!
//! Attribute arrays other than the point arrays `fixed` / `boundary_id` and the cell array
//! `region` (SCALARS, VECTORS, NORMALS, TEXTURE_COORDINATES, TENSORS, COLOR_SCALARS,
//! LOOKUP_TABLE, FIELD, METADATA) are skipped.
//!
//! Write: ASCII unstructured grids of triangles or tetrahedra with a `fixed` point scalar for
//! the prescribed vertices ([`write_legacy_vtk`]), and ASCII `POLYDATA` surfaces
//! ([`write_legacy_vtk_surface`]), readable by tools that only read ASCII legacy VTK.

use super::grid::{build_mesh, build_surface, RawGrid, SurfaceKind};
use super::vtu::check_fields;
use super::{write_atomic, AnyMesh, AnySurface, Fields, ReadOptions};
use crate::geometry::{Dim, Dimension, Mesh, Surface};
use crate::{Error, Result};
use std::io::Write;
use std::path::Path;

/// Reads a legacy VTK unstructured grid (`.vtk` or `.vtk.gz`, ASCII or BINARY) as a mesh.
/// Point arrays `fixed` or `boundary_id` set the prescribed vertices; a cell array `region`
/// sets the regions.
pub fn read_legacy_vtk(path: &Path, opts: &ReadOptions) -> Result<AnyMesh> {
    let f = parsed(path)?;
    if f.dataset != Dataset::UnstructuredGrid {
        return Err(Error::bad_file(
            path,
            "a POLYDATA file is a surface, not a mesh (DATASET UNSTRUCTURED_GRID expected)",
        ));
    }
    mesh_of(f, opts).map_err(|m| Error::bad_file(path, m))
}

fn mesh_of(f: Legacy, opts: &ReadOptions) -> Result<AnyMesh, String> {
    let (conn, offsets) = f.cells.unwrap_or_default();
    let raw = RawGrid {
        points: f.points,
        conn,
        offsets,
        types: f.types,
        fixed: f.fixed,
        boundary_id: f.boundary_id,
        region: f.region,
    };
    build_mesh(raw, opts)
}

/// Reads a legacy VTK surface (`.vtk` or `.vtk.gz`, ASCII or BINARY): `POLYDATA` with
/// `POLYGONS` of triangles (a 3D surface) or `LINES` (a 2D one, z = 0), or an
/// `UNSTRUCTURED_GRID` of triangles only (VTK type 5; a 3D surface). Other polygons and cells
/// are refused: triangulate the surface first.
pub fn read_legacy_vtk_surface(path: &Path) -> Result<AnySurface> {
    surface_of(parsed(path)?).map_err(|m| Error::bad_file(path, m))
}

/// What a legacy VTK file holds.
#[derive(Debug)]
pub enum LegacyData {
    /// An unstructured grid of triangles or tetrahedra.
    Mesh(AnyMesh),
    /// A `POLYDATA` surface.
    Surface(AnySurface),
}

/// Reads a legacy VTK file as what its `DATASET` says: `POLYDATA` as a surface, an
/// `UNSTRUCTURED_GRID` as a mesh (for `convert`, which keeps the kind of its input).
pub fn read_legacy_vtk_any(path: &Path, opts: &ReadOptions) -> Result<LegacyData> {
    let f = parsed(path)?;
    match f.dataset {
        Dataset::PolyData => surface_of(f).map(LegacyData::Surface),
        Dataset::UnstructuredGrid => mesh_of(f, opts).map(LegacyData::Mesh),
    }
    .map_err(|m| Error::bad_file(path, m))
}

fn surface_of(f: Legacy) -> Result<AnySurface, String> {
    match f.dataset {
        Dataset::UnstructuredGrid => {
            let (conn, offsets) = f.cells.unwrap_or_default();
            if f.types.len() != offsets.len() {
                return Err(format!(
                    "{} cells but {} cell types",
                    offsets.len(),
                    f.types.len()
                ));
            }
            if let Some(c) = f.types.iter().position(|&t| t != 5) {
                return Err(format!(
                    "cell {c} has VTK type {}: a surface in an unstructured grid must hold \
                     triangles (type 5) only",
                    f.types[c]
                ));
            }
            build_surface(f.points, &conn, &offsets, SurfaceKind::Triangles)
        }
        Dataset::PolyData => {
            for (what, n) in [("VERTICES", f.n_verts), ("TRIANGLE_STRIPS", f.n_strips)] {
                if n > 0 {
                    return Err(format!(
                        "{n} {what}: only POLYGONS (triangles) or LINES are supported"
                    ));
                }
            }
            match (f.polys, f.lines) {
                (Some(p), Some(l)) if !p.1.is_empty() && !l.1.is_empty() => Err(format!(
                    "the file has {} lines and {} polygons: a surface is either lines (2D) or \
                     triangles (3D)",
                    l.1.len(),
                    p.1.len()
                )),
                (_, Some((conn, off))) if !off.is_empty() => {
                    build_surface(f.points, &conn, &off, SurfaceKind::Lines)
                }
                (Some((conn, off)), _) => {
                    build_surface(f.points, &conn, &off, SurfaceKind::Triangles)
                        .map_err(triangulate_hint)
                }
                _ => build_surface(f.points, &[], &[], SurfaceKind::Triangles),
            }
        }
    }
}

/// Adds the advice to triangulate to a message about a polygon that is not a triangle.
fn triangulate_hint(m: String) -> String {
    if m.contains("only triangles") {
        format!("{m} (triangulate the surface first, e.g. with ParaView's Triangulate filter)")
    } else {
        m
    }
}

/// The file, loaded and parsed; errors name it.
fn parsed(path: &Path) -> Result<Legacy> {
    let bytes = load(path)?;
    parse(&bytes).map_err(|m| Error::bad_file(path, m))
}

/// The file's bytes, gunzipped when they start with the gzip magic number (within the
/// memory budget).
fn load(path: &Path) -> Result<Vec<u8>> {
    let bytes = super::input::read_input(path)?;
    if bytes.starts_with(&[0x1f, 0x8b]) {
        return super::input::gunzip_input(path, &bytes);
    }
    Ok(bytes)
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Dataset {
    UnstructuredGrid,
    PolyData,
}

/// A cell list: flat connectivity and the end offset of each cell.
type CellList = (Vec<i64>, Vec<i64>);

/// What a legacy file holds, as far as ventrack reads it.
#[derive(Debug)]
struct Legacy {
    dataset: Dataset,
    points: Vec<[f64; 3]>,
    /// `CELLS` (unstructured grid).
    cells: Option<CellList>,
    /// `CELL_TYPES`.
    types: Vec<u8>,
    /// `POLYGONS` and `LINES` (poly data).
    polys: Option<CellList>,
    lines: Option<CellList>,
    n_verts: usize,
    n_strips: usize,
    fixed: Option<Vec<f64>>,
    boundary_id: Option<Vec<f64>>,
    region: Option<Vec<f64>>,
}

/// A legacy VTK data type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Result<Self, String> {
        Ok(match name.to_ascii_lowercase().as_str() {
            "char" | "signed_char" | "vtktypeint8" => Scalar::I8,
            "unsigned_char" | "vtktypeuint8" => Scalar::U8,
            "short" | "vtktypeint16" => Scalar::I16,
            "unsigned_short" | "vtktypeuint16" => Scalar::U16,
            // VTK's legacy writer stores `vtkIdType` arrays as 32-bit integers.
            "int" | "vtktypeint32" | "vtkidtype" => Scalar::I32,
            "unsigned_int" | "vtktypeuint32" => Scalar::U32,
            "long" | "vtktypeint64" | "long_long" => Scalar::I64,
            "unsigned_long" | "vtktypeuint64" | "unsigned_long_long" => Scalar::U64,
            "float" | "vtktypefloat32" => Scalar::F32,
            "double" | "vtktypefloat64" => Scalar::F64,
            other => {
                return Err(format!(
                    "unsupported legacy VTK data type '{}'",
                    other.chars().take(40).collect::<String>()
                ))
            }
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::I64 | Scalar::U64 | Scalar::F64 => 8,
        }
    }

    fn is_float(self) -> bool {
        matches!(self, Scalar::F32 | Scalar::F64)
    }

    /// One big-endian value of this type from `b` (exactly `size()` bytes), as f64 and, for
    /// integer types, as i64 (None when out of range).
    fn decode(self, b: &[u8]) -> (f64, Option<i64>) {
        fn a<const N: usize>(b: &[u8]) -> [u8; N] {
            let mut x = [0; N];
            x.copy_from_slice(&b[..N]);
            x
        }
        let i = |v: i64| (v as f64, Some(v));
        match self {
            Scalar::I8 => i(i8::from_be_bytes(a(b)) as i64),
            Scalar::U8 => i(b[0] as i64),
            Scalar::I16 => i(i16::from_be_bytes(a(b)) as i64),
            Scalar::U16 => i(u16::from_be_bytes(a(b)) as i64),
            Scalar::I32 => i(i32::from_be_bytes(a(b)) as i64),
            Scalar::U32 => i(u32::from_be_bytes(a(b)) as i64),
            Scalar::I64 => i(i64::from_be_bytes(a(b))),
            Scalar::U64 => {
                let v = u64::from_be_bytes(a(b));
                (v as f64, i64::try_from(v).ok())
            }
            Scalar::F32 => (f32::from_be_bytes(a(b)) as f64, None),
            Scalar::F64 => (f64::from_be_bytes(a(b)), None),
        }
    }
}

/// Reads keyword lines and ASCII or binary values from a legacy file.
struct Cursor<'a> {
    b: &'a [u8],
    pos: usize,
    binary: bool,
}

impl<'a> Cursor<'a> {
    fn skip_space(&mut self) {
        while self.pos < self.b.len() && self.b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
    }

    /// The rest of the current line (without its newline), consumed with the newline.
    fn raw_line(&mut self) -> Result<&'a str, String> {
        let rest = &self.b[self.pos..];
        let end = memchr::memchr(b'\n', rest).unwrap_or(rest.len());
        self.pos += (end + 1).min(rest.len());
        std::str::from_utf8(&rest[..end])
            .map(|s| s.trim())
            .map_err(|_| "binary data where a keyword line was expected".to_string())
    }

    /// Skips the lines of a METADATA block, up to the next blank line.
    fn skip_metadata(&mut self) -> Result<(), String> {
        while self.pos < self.b.len() && !self.raw_line()?.is_empty() {}
        Ok(())
    }

    /// The words of the next non-blank line (None at the end of the file); the line is
    /// consumed with its newline, so binary data may follow.
    fn line(&mut self) -> Result<Option<Vec<&'a str>>, String> {
        loop {
            self.skip_space();
            if self.pos >= self.b.len() {
                return Ok(None);
            }
            // A line of other whitespace (a vertical tab: `trim` takes it, the ASCII skip
            // does not) is blank too.
            let words: Vec<&str> = self.raw_line()?.split_ascii_whitespace().collect();
            if !words.is_empty() {
                return Ok(Some(words));
            }
        }
    }

    /// Whether the next keyword is `kw` (not consumed). In a binary file values follow their
    /// keyword line at once, so nothing is skipped there.
    fn next_is(&mut self, kw: &str) -> bool {
        if !self.binary {
            self.skip_space();
        }
        self.b[self.pos..].starts_with(kw.as_bytes())
    }

    /// The next ASCII token.
    fn token(&mut self, what: &str) -> Result<&'a str, String> {
        self.skip_space();
        let start = self.pos;
        while self.pos < self.b.len() && !self.b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        if start == self.pos {
            return Err(format!("file ends early, expected {what}"));
        }
        std::str::from_utf8(&self.b[start..self.pos])
            .map_err(|_| format!("expected {what}, found bytes that are not text"))
    }

    /// A capacity for `n` values declared by the file: no more than the bytes left, since
    /// each value takes at least one (a count is never trusted for an allocation).
    fn capacity(&self, n: usize) -> usize {
        n.min(self.b.len() - self.pos)
    }

    /// The bytes of `n` binary values of `ty`.
    fn block(&mut self, n: usize, ty: Scalar, what: &str) -> Result<&'a [u8], String> {
        let len = n
            .checked_mul(ty.size())
            .filter(|&l| l <= self.b.len() - self.pos)
            .ok_or_else(|| format!("file ends early, expected {n} binary values ({what})"))?;
        let s = &self.b[self.pos..self.pos + len];
        self.pos += len;
        Ok(s)
    }

    /// `n` values of type `ty` as floating-point numbers.
    fn reals(&mut self, n: usize, ty: Scalar, what: &str) -> Result<Vec<f64>, String> {
        if self.binary {
            let s = ty.size();
            let b = self.block(n, ty, what)?;
            return Ok(b.chunks_exact(s).map(|c| ty.decode(c).0).collect());
        }
        // Values of a `float` array are rounded to single precision, as VTK reads them.
        let single = ty == Scalar::F32;
        let mut v = Vec::with_capacity(self.capacity(n));
        for _ in 0..n {
            let t = self.token(what)?;
            let x = if single {
                t.parse::<f32>().map(f64::from)
            } else {
                t.parse::<f64>()
            };
            v.push(x.map_err(|_| bad_value(what, t))?);
        }
        Ok(v)
    }

    /// `n` integers of type `ty`.
    fn ints(&mut self, n: usize, ty: Scalar, what: &str) -> Result<Vec<i64>, String> {
        if ty.is_float() {
            return Err(format!("{what} must be integers, the file declares {ty:?}"));
        }
        if self.binary {
            let s = ty.size();
            let b = self.block(n, ty, what)?;
            return b
                .chunks_exact(s)
                .map(|c| {
                    ty.decode(c)
                        .1
                        .ok_or_else(|| format!("{what}: a value is out of range"))
                })
                .collect();
        }
        let mut v = Vec::with_capacity(self.capacity(n));
        for _ in 0..n {
            let t = self.token(what)?;
            v.push(t.parse::<i64>().map_err(|_| bad_value(what, t))?);
        }
        Ok(v)
    }

    /// Skips `n` values: binary ones of `ty`, or ASCII tokens.
    fn skip(&mut self, n: usize, ty: Scalar, what: &str) -> Result<(), String> {
        if self.binary {
            self.block(n, ty, what).map(|_| ())
        } else {
            for _ in 0..n {
                self.token(what)?;
            }
            Ok(())
        }
    }

    /// A cell list after its keyword line `KEYWORD n size`: versions 2 to 4 store `size`
    /// integers (a vertex count, then the vertices, per cell; `int` in binary files); 5.x
    /// stores an OFFSETS array of `n` start offsets (the last is the end) and a CONNECTIVITY
    /// array of `size` vertices.
    fn cell_list(&mut self, kw: &str, n: usize, size: usize) -> Result<CellList, String> {
        if self.next_is("OFFSETS") {
            let ty = self.array_line("OFFSETS")?;
            let starts = self.ints(n, ty, "cell offsets")?;
            let ty = self.array_line("CONNECTIVITY")?;
            let conn = self.ints(size, ty, "cell connectivity")?;
            if starts.first().is_some_and(|&s| s != 0) {
                return Err(format!("{kw}: the first offset is {}, not 0", starts[0]));
            }
            return Ok((conn, starts.into_iter().skip(1).collect()));
        }
        let flat = self.ints(size, Scalar::I32, &format!("the {kw} list"))?;
        let mut conn = Vec::with_capacity(flat.len().saturating_sub(n));
        let mut offsets = Vec::with_capacity(n.min(flat.len()));
        let mut at = 0usize;
        for c in 0..n {
            let k = *flat.get(at).ok_or_else(|| {
                format!("{kw}: the list of {size} entries ends before cell {c} of {n}")
            })?;
            let k = usize::try_from(k)
                .ok()
                .filter(|&k| k < flat.len() - at)
                .ok_or_else(|| {
                    format!(
                        "{kw}: cell {c} announces {k} vertices, beyond the list's {size} entries"
                    )
                })?;
            conn.extend_from_slice(&flat[at + 1..at + 1 + k]);
            offsets.push(conn.len() as i64);
            at += 1 + k;
        }
        if at != size {
            return Err(format!(
                "{kw}: {n} cells use {at} of the list's {size} entries"
            ));
        }
        Ok((conn, offsets))
    }

    /// The line `NAME type` before an OFFSETS or CONNECTIVITY array.
    fn array_line(&mut self, name: &str) -> Result<Scalar, String> {
        match self.line()?.as_deref() {
            Some([kw, ty]) if *kw == name => Scalar::parse(ty),
            _ => Err(format!("expected '{name} type'")),
        }
    }
}

fn bad_value(what: &str, t: &str) -> String {
    format!(
        "expected {what}, found '{}'",
        t.chars().take(40).collect::<String>()
    )
}

/// A count from a keyword line.
fn count(words: &[&str], k: usize, what: &str) -> Result<usize, String> {
    let w = words
        .get(k)
        .ok_or_else(|| format!("{}: missing {what}", words[0]))?;
    w.parse()
        .map_err(|_| format!("{}: expected {what}, found '{w}'", words[0]))
}

fn parse(bytes: &[u8]) -> Result<Legacy, String> {
    let (mut c, dataset) = parse_header(bytes)?;
    let mut f = Legacy {
        dataset,
        points: Vec::new(),
        cells: None,
        types: Vec::new(),
        polys: None,
        lines: None,
        n_verts: 0,
        n_strips: 0,
        fixed: None,
        boundary_id: None,
        region: None,
    };
    // The attribute section (POINT_DATA or CELL_DATA) and its number of tuples.
    let mut section: Option<(&'static str, usize)> = None;
    while let Some(words) = c.line()? {
        let kw = words[0];
        let in_section = || section.ok_or_else(|| format!("{kw} before POINT_DATA or CELL_DATA"));
        match kw {
            "POINTS" => {
                let n = count(&words, 1, "number of points")?;
                let ty = Scalar::parse(words.get(2).ok_or("POINTS: missing the type")?)?;
                let n3 = n
                    .checked_mul(3)
                    .ok_or("POINTS: the number of points is too large")?;
                let v = c.reals(n3, ty, "point coordinates")?;
                f.points = v.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect();
            }
            "CELLS" | "POLYGONS" | "LINES" | "VERTICES" | "TRIANGLE_STRIPS" => {
                let n = count(&words, 1, "number of cells")?;
                let size = count(&words, 2, "list size")?;
                let list = c.cell_list(kw, n, size)?;
                match kw {
                    "CELLS" => f.cells = Some(list),
                    "POLYGONS" => f.polys = Some(list),
                    "LINES" => f.lines = Some(list),
                    "VERTICES" => f.n_verts = list.1.len(),
                    _ => f.n_strips = list.1.len(),
                }
            }
            "CELL_TYPES" => {
                let n = count(&words, 1, "number of cell types")?;
                f.types = c
                    .ints(n, Scalar::I32, "cell types")?
                    .into_iter()
                    .map(|t| u8::try_from(t).map_err(|_| format!("unknown cell type {t}")))
                    .collect::<Result<_, _>>()?;
            }
            "POINT_DATA" | "CELL_DATA" => {
                let n = count(&words, 1, "number of values")?;
                section = Some((if kw == "POINT_DATA" { "point" } else { "cell" }, n));
            }
            "SCALARS" => parse_scalars(&mut c, &mut f, &words, in_section()?)?,
            "FIELD" => skip_field(&mut c, &words)?,
            "METADATA" => c.skip_metadata()?,
            _ => skip_attribute(&mut c, &words, in_section)?,
        }
    }
    Ok(f)
}

/// The header, title, format and dataset lines: a cursor after them, set to ASCII or binary.
fn parse_header(bytes: &[u8]) -> Result<(Cursor<'_>, Dataset), String> {
    let mut c = Cursor {
        b: bytes,
        pos: 0,
        binary: false,
    };
    let head = c.raw_line().unwrap_or("");
    if !head.starts_with("# vtk DataFile") {
        return Err("not a legacy VTK file (no '# vtk DataFile' header)".into());
    }
    check_version(head)?;
    if c.pos >= bytes.len() {
        return Err("file ends after the header".into());
    }
    // The title may be any text.
    let rest = &bytes[c.pos..];
    c.pos += memchr::memchr(b'\n', rest).map_or(rest.len(), |e| e + 1);
    let format = c
        .line()?
        .ok_or("file ends after the title")?
        .join(" ")
        .to_ascii_uppercase();
    c.binary = match format.as_str() {
        "ASCII" => false,
        "BINARY" => true,
        other => {
            return Err(format!(
                "unknown legacy VTK format '{other}' (expected ASCII or BINARY)"
            ))
        }
    };
    let dataset = match c.line()?.as_deref() {
        Some(["DATASET", "UNSTRUCTURED_GRID"]) => Dataset::UnstructuredGrid,
        Some(["DATASET", "POLYDATA"]) => Dataset::PolyData,
        Some(["DATASET", other]) => {
            return Err(format!(
                "DATASET {other} is not supported (expected UNSTRUCTURED_GRID or POLYDATA)"
            ))
        }
        _ => return Err("expected 'DATASET UNSTRUCTURED_GRID' or 'DATASET POLYDATA'".into()),
    };
    Ok((c, dataset))
}

/// The versions read: 1.0 to 5.1 (`# vtk DataFile Version X.Y`; the 2.0 and 3.0 layouts, 4.x
/// with its METADATA blocks and 5.x with OFFSETS/CONNECTIVITY).
fn check_version(head: &str) -> Result<(), String> {
    let words: Vec<&str> = head.split_whitespace().collect();
    let known = ["1.0", "2.0", "3.0", "4.0", "4.1", "4.2", "5.0", "5.1"];
    match words.as_slice() {
        ["#", "vtk", "DataFile", "Version", v, ..] if known.contains(v) => Ok(()),
        ["#", "vtk", "DataFile", "Version", v, ..] => Err(format!(
            "'# vtk DataFile Version {v}': only versions 1.0 to 5.1 are read"
        )),
        _ => Err(format!(
            "header '{}' has no version ('# vtk DataFile Version X.Y')",
            head.trim_end()
        )),
    }
}

/// A `SCALARS name type [ncomp]` block of the attribute section `(sec, n)`: `fixed`,
/// `boundary_id` (point) and `region` (cell) are kept, others read and dropped.
fn parse_scalars(
    c: &mut Cursor,
    f: &mut Legacy,
    words: &[&str],
    (sec, n): (&str, usize),
) -> Result<(), String> {
    let name = *words.get(1).ok_or("SCALARS: missing the name")?;
    let ty = Scalar::parse(words.get(2).ok_or("SCALARS: missing the type")?)?;
    let ncomp = match words.get(3) {
        Some(k) => k
            .parse::<usize>()
            .map_err(|_| format!("bad SCALARS line for '{name}'"))?,
        None => 1,
    };
    match c.line()?.as_deref() {
        Some(["LOOKUP_TABLE", _]) => {}
        _ => return Err(format!("expected LOOKUP_TABLE after SCALARS {name}")),
    }
    let v = c.reals(n.saturating_mul(ncomp), ty, &format!("a value of '{name}'"))?;
    match (sec, name, ncomp) {
        ("point", "fixed", 1) => f.fixed = Some(v),
        ("point", "boundary_id", 1) => f.boundary_id = Some(v),
        ("cell", "region", 1) => f.region = Some(v),
        _ => {}
    }
    Ok(())
}

/// A `FIELD name count` block, skipped array by array.
fn skip_field(c: &mut Cursor, words: &[&str]) -> Result<(), String> {
    let arrays = count(words, 2, "number of arrays")?;
    for _ in 0..arrays {
        let a = c.line()?.ok_or("file ends early, expected a FIELD array")?;
        if a.first() == Some(&"NULL_ARRAY") {
            continue;
        }
        let k = count(&a, 1, "number of components")?;
        let n = count(&a, 2, "number of tuples")?;
        let ty = Scalar::parse(a.get(3).ok_or("FIELD array: missing the type")?)?;
        c.skip(n.saturating_mul(k), ty, a[0])?;
        // Version 5.x may follow each array with a METADATA block.
        c.skip_space();
        if c.b[c.pos..].starts_with(b"METADATA") {
            c.raw_line()?;
            c.skip_metadata()?;
        }
    }
    Ok(())
}

/// The attribute blocks ventrack does not read (vectors, normals, tensors, texture
/// coordinates, colours, lookup tables), skipped; any other keyword is an error.
fn skip_attribute(
    c: &mut Cursor,
    words: &[&str],
    in_section: impl Fn() -> Result<(&'static str, usize), String>,
) -> Result<(), String> {
    let kw = words[0];
    match kw {
        "VECTORS" | "NORMALS" | "TENSORS" | "TENSORS6" => {
            let (_, n) = in_section()?;
            let ty = Scalar::parse(
                words
                    .get(2)
                    .ok_or_else(|| format!("{kw}: missing the type"))?,
            )?;
            let k = match kw {
                "TENSORS" => 9,
                "TENSORS6" => 6,
                _ => 3,
            };
            c.skip(n.saturating_mul(k), ty, kw)
        }
        "TEXTURE_COORDINATES" => {
            let (_, n) = in_section()?;
            let dim = count(words, 2, "dimension")?;
            let ty = Scalar::parse(
                words
                    .get(3)
                    .ok_or("TEXTURE_COORDINATES: missing the type")?,
            )?;
            c.skip(n.saturating_mul(dim), ty, kw)
        }
        "COLOR_SCALARS" => {
            let (_, n) = in_section()?;
            let k = count(words, 2, "number of components")?;
            let ty = if c.binary { Scalar::U8 } else { Scalar::F32 };
            c.skip(n.saturating_mul(k), ty, kw)
        }
        "LOOKUP_TABLE" => {
            let n = count(words, 2, "table size")?;
            let ty = if c.binary { Scalar::U8 } else { Scalar::F32 };
            c.skip(n.saturating_mul(4), ty, kw)
        }
        other => Err(format!(
            "unsupported legacy VTK keyword '{}'",
            other.chars().take(40).collect::<String>()
        )),
    }
}

/// Writes a legacy ASCII VTK unstructured grid with point scalars `fixed` (1 = prescribed) and
/// `boundary_id`, cell scalar `region`, and the extra `fields` as `SCALARS` with their component count.
pub fn write_legacy_vtk<const D: usize>(path: &Path, mesh: &Mesh<D>, fields: &Fields) -> Result<()>
where
    Dim<D>: Dimension<D>,
{
    write_atomic(path, |w| {
        write_head(w, "ventrack mesh", "UNSTRUCTURED_GRID", &mesh.points)?;
        let nv = D + 1;
        writeln!(w, "CELLS {} {}", mesh.n_cells(), mesh.n_cells() * (nv + 1))?;
        for c in mesh.cells.chunks_exact(nv) {
            write!(w, "{nv}")?;
            for v in c {
                write!(w, " {v}")?;
            }
            writeln!(w)?;
        }
        writeln!(w, "CELL_TYPES {}", mesh.n_cells())?;
        for _ in 0..mesh.n_cells() {
            writeln!(w, "{}", <Dim<D>>::VTK_CELL)?;
        }
        writeln!(w, "POINT_DATA {}", mesh.n_points())?;
        writeln!(w, "SCALARS fixed int 1\nLOOKUP_TABLE default")?;
        for &b in &mesh.boundary_id {
            writeln!(w, "{}", u8::from(b > 0))?;
        }
        writeln!(w, "SCALARS boundary_id int 1\nLOOKUP_TABLE default")?;
        for &b in &mesh.boundary_id {
            writeln!(w, "{b}")?;
        }
        write_fields(w, &fields.point)?;
        writeln!(w, "CELL_DATA {}", mesh.n_cells())?;
        writeln!(w, "SCALARS region int 1\nLOOKUP_TABLE default")?;
        for r in &mesh.regions {
            writeln!(w, "{r}")?;
        }
        write_fields(w, &fields.cell)
    })
}

/// Writes a surface as a legacy ASCII VTK `POLYDATA`: `LINES` of two points in 2D (z = 0),
/// triangle `POLYGONS` in 3D, with the extra `fields` as `SCALARS` (point arrays per surface
/// point, cell arrays per facet). 3D Slicer and older tools read this format.
pub fn write_legacy_vtk_surface<const D: usize>(
    path: &Path,
    surface: &Surface<D>,
    fields: &Fields,
) -> Result<()>
where
    Dim<D>: Dimension<D>,
{
    check_fields(fields, surface.points.len(), surface.n_facets()).map_err(Error::BadInput)?;
    write_atomic(path, |w| {
        write_head(w, "ventrack surface", "POLYDATA", &surface.points)?;
        let nf = surface.n_facets();
        use crate::geometry::FacetShape::{Segment, Triangle};
        let block = match <Dim<D>>::FACET_SHAPE {
            Segment => "LINES",
            Triangle => "POLYGONS",
        };
        writeln!(w, "{block} {nf} {}", nf * (D + 1))?;
        for f in surface.facets.chunks_exact(D) {
            write!(w, "{D}")?;
            for v in f {
                write!(w, " {v}")?;
            }
            writeln!(w)?;
        }
        if !fields.point.is_empty() {
            writeln!(w, "POINT_DATA {}", surface.points.len())?;
            write_fields(w, &fields.point)?;
        }
        if !fields.cell.is_empty() {
            writeln!(w, "CELL_DATA {nf}")?;
            write_fields(w, &fields.cell)?;
        }
        Ok(())
    })
}

/// The header and `POINTS` of a legacy ASCII file (z = 0 in 2D), exact in `{:?}` form.
fn write_head<const D: usize>(
    w: &mut dyn Write,
    title: &str,
    dataset: &str,
    points: &[crate::geometry::Point<D>],
) -> std::io::Result<()> {
    writeln!(w, "# vtk DataFile Version 3.0")?;
    writeln!(w, "{title}")?;
    writeln!(w, "ASCII")?;
    writeln!(w, "DATASET {dataset}")?;
    writeln!(w, "POINTS {} double", points.len())?;
    for p in points {
        let z = crate::geometry::to_xyz(p)[2];
        writeln!(w, "{:?} {:?} {:?}", p[0], p[1], z)?;
    }
    Ok(())
}

fn write_fields(w: &mut dyn Write, fields: &[(String, Vec<f64>, usize)]) -> std::io::Result<()> {
    for (name, v, ncomp) in fields {
        let name = name.replace(char::is_whitespace, "_");
        writeln!(w, "SCALARS {name} double {ncomp}\nLOOKUP_TABLE default")?;
        for t in v.chunks_exact(*ncomp) {
            let s: Vec<String> = t.iter().map(|x| format!("{x:?}")).collect();
            writeln!(w, "{}", s.join(" "))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Point, Surface};

    #[test]
    fn round_trip_square() {
        let p = vec![
            Point::<2>::new(0.0, 0.0),
            Point::<2>::new(1.0, 0.0),
            Point::<2>::new(1.0, 1.0),
            Point::<2>::new(0.0, 1.0),
        ];
        let m = Mesh::<2>::new(p, vec![0, 1, 2, 0, 2, 3], Some(vec![3, 4]), false).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("s.vtk");
        write_legacy_vtk(&f, &m, &Fields::default().point("u", vec![0.5; 8], 2)).unwrap();
        let AnyMesh::D2(r) = read_legacy_vtk(&f, &ReadOptions::default()).unwrap() else {
            panic!("expected 2D");
        };
        assert_eq!(r, m);
    }

    /// Writes `s` as legacy POLYDATA and reads it back through both readers.
    fn surface_round_trip<const D: usize>(s: &Surface<D>, fields: &Fields) -> (AnySurface, String)
    where
        Dim<D>: Dimension<D>,
    {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("s.vtk");
        write_legacy_vtk_surface(&f, s, fields).unwrap();
        let text = std::fs::read_to_string(&f).unwrap();
        let LegacyData::Surface(any) = read_legacy_vtk_any(&f, &ReadOptions::default()).unwrap()
        else {
            panic!("POLYDATA must read as a surface");
        };
        // The surface reader agrees, and the mesh reader refuses a surface.
        assert_eq!(
            format!("{any:?}"),
            format!("{:?}", read_legacy_vtk_surface(&f).unwrap())
        );
        assert!(read_legacy_vtk(&f, &ReadOptions::default()).is_err());
        (any, text)
    }

    #[test]
    fn surfaces_round_trip_as_polydata() {
        // 3D: triangles, bit-exact coordinates, with a point and a cell array.
        let mut tet = tet_surface();
        tet.points[1].x = 1.0 / 3.0;
        let fields = Fields::default()
            .point("w", vec![0.25, 0.5, 0.75, 1.0], 1)
            .cell("c", vec![1.0, 2.0, 3.0, 4.0], 1);
        let (back, text) = surface_round_trip(&tet, &fields);
        let AnySurface::D3(back) = back else {
            panic!("expected 3D");
        };
        assert_eq!(back.points, tet.points);
        assert_eq!(back.facets, tet.facets);
        assert!(text.contains("POLYGONS 4 16") && text.contains("SCALARS w double 1"));
        assert!(text.contains("CELL_DATA 4"));
        // 2D: a closed loop as LINES, z = 0.
        let square = Surface::<2>::new(
            vec![
                Point::<2>::new(0.0, 0.0),
                Point::<2>::new(1.0, 0.0),
                Point::<2>::new(1.0, 0.1),
                Point::<2>::new(0.0, 1.0),
            ],
            vec![0, 1, 1, 2, 2, 3, 3, 0],
        )
        .unwrap();
        let (back, text) = surface_round_trip(&square, &Fields::default());
        let AnySurface::D2(back) = back else {
            panic!("expected 2D");
        };
        assert_eq!(back.points, square.points);
        assert_eq!(back.facets, square.facets);
        assert!(text.contains("LINES 4 12") && !text.contains("POINT_DATA"));
        // A field of the wrong length is refused before anything is written.
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("bad.vtk");
        let bad = Fields::default().point("w", vec![1.0; 3], 1);
        assert!(write_legacy_vtk_surface(&f, &tet, &bad).is_err());
        assert!(!f.exists());
    }

    /// Big-endian bytes of each value, as `f64` (`d`), `f32` (`f`), `i32` (`i`) or `i64` (`l`).
    fn be(kind: char, v: &[f64]) -> Vec<u8> {
        let mut b: Vec<u8> = v
            .iter()
            .flat_map(|&x| match kind {
                'd' => x.to_be_bytes().to_vec(),
                'f' => (x as f32).to_be_bytes().to_vec(),
                'i' => (x as i32).to_be_bytes().to_vec(),
                _ => (x as i64).to_be_bytes().to_vec(),
            })
            .collect();
        b.push(b'\n');
        b
    }

    const TET: [f64; 12] = [0., 0., 0., 1., 0., 0., 0., 1., 0., 0., 0., 1.];

    fn tet_surface() -> Surface<3> {
        let p = TET
            .chunks(3)
            .map(|c| Point::<3>::new(c[0], c[1], c[2]))
            .collect();
        Surface::new(p, vec![0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3]).unwrap()
    }

    #[test]
    fn binary_poly_data_and_grids_of_both_layouts() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("s.vtk");
        let tris = [
            3., 0., 2., 1., 3., 0., 1., 3., 3., 0., 3., 2., 3., 1., 2., 3.,
        ];
        // Version 4.2: count-prefixed lists; a field array, normals and a METADATA block.
        let mut b = b"# vtk DataFile Version 4.2\ntitle\nBINARY\nDATASET POLYDATA\n\
FIELD FieldData 1\nTIME 1 1 double\n"
            .to_vec();
        b.extend(be('d', &[2.5]));
        b.extend(b"METADATA\nINFORMATION 0\n\nPOINTS 4 float\n");
        b.extend(be('f', &TET));
        b.extend(b"POLYGONS 4 16\n");
        b.extend(be('i', &tris));
        b.extend(b"POINT_DATA 4\nNORMALS n double\n");
        b.extend(be('d', &TET));
        std::fs::write(&f, &b).unwrap();
        let AnySurface::D3(s) = read_legacy_vtk_surface(&f).unwrap() else {
            panic!("3D expected")
        };
        assert_eq!(s, tet_surface());
        // Gzip-compressed.
        let gz = dir.path().join("s.vtk.gz");
        let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        e.write_all(&b).unwrap();
        std::fs::write(&gz, e.finish().unwrap()).unwrap();
        assert!(matches!(read_legacy_vtk_surface(&gz), Ok(AnySurface::D3(g)) if g == s));
        // Not a mesh.
        let e = read_legacy_vtk(&f, &ReadOptions::default()).unwrap_err();
        assert!(e.to_string().contains("not a mesh"), "{e}");

        // Version 5.1: OFFSETS (vtkIdType: 32-bit) and CONNECTIVITY (64-bit); a tetrahedron as
        // a mesh with its `fixed` flags, and its four faces as a triangle grid surface.
        let grid = |cells: &[f64], types: &[f64]| {
            let mut b = b"# vtk DataFile Version 5.1\nt\nBINARY\nDATASET UNSTRUCTURED_GRID\n\
POINTS 4 double\n"
                .to_vec();
            b.extend(be('d', &TET));
            let k = types.len();
            let offsets: Vec<f64> = (0..=k).map(|c| (c * cells.len() / k) as f64).collect();
            b.extend(format!("CELLS {} {}\nOFFSETS vtkIdType\n", k + 1, cells.len()).bytes());
            b.extend(be('i', &offsets));
            b.extend(b"CONNECTIVITY vtktypeint64\n");
            b.extend(be('l', cells));
            b.extend(format!("CELL_TYPES {k}\n").bytes());
            b.extend(be('i', types));
            b.extend(b"POINT_DATA 4\nSCALARS fixed int 1\nLOOKUP_TABLE default\n");
            b.extend(be('i', &[1., 1., 1., 0.]));
            b
        };
        std::fs::write(&f, grid(&[0., 1., 2., 3.], &[10.])).unwrap();
        let AnyMesh::D3(m) = read_legacy_vtk(&f, &ReadOptions::default()).unwrap() else {
            panic!("3D expected")
        };
        assert_eq!(m.cells, vec![0, 1, 2, 3]);
        assert_eq!(m.boundary_id[3], 0);
        assert!(m.boundary_id[..3].iter().all(|&b| b > 0));
        let faces: Vec<f64> = tris.chunks(4).flat_map(|c| c[1..].to_vec()).collect();
        std::fs::write(&f, grid(&faces, &[5.; 4])).unwrap();
        assert!(matches!(read_legacy_vtk_surface(&f), Ok(AnySurface::D3(g)) if g == s));
        // A tetrahedron is not a surface.
        std::fs::write(&f, grid(&[0., 1., 2., 3.], &[10.])).unwrap();
        let e = read_legacy_vtk_surface(&f).unwrap_err().to_string();
        assert!(
            e.contains("type 10") && e.contains("triangles (type 5) only"),
            "{e}"
        );
        // Truncated binary data.
        let mut t = grid(&[0., 1., 2., 3.], &[10.]);
        t.truncate(140);
        std::fs::write(&f, &t).unwrap();
        let e = read_legacy_vtk(&f, &ReadOptions::default()).unwrap_err();
        assert!(e.to_string().contains("ends early"), "{e}");
        assert_eq!(e.exit_code(), 2);
    }

    #[test]
    fn ascii_poly_data_lines_and_refusals() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("p.vtk");
        let head = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\nPOINTS 4 float\n\
0 0 0 1 0 0 1 1 0 0 1 0\n";
        std::fs::write(&f, format!("{head}LINES 1 6\n5 0 1 2 3 0\n")).unwrap();
        let AnySurface::D2(l) = read_legacy_vtk_surface(&f).unwrap() else {
            panic!("2D expected")
        };
        assert_eq!(l.facets, vec![0, 1, 1, 2, 2, 3, 3, 0]);
        for (body, expect) in [
            ("POLYGONS 1 5\n4 0 1 2 3\n", "4 vertices; only triangles"),
            ("POLYGONS 1 5\n4 0 1 2 3\n", "triangulate"),
            ("TRIANGLE_STRIPS 1 5\n4 0 1 3 2\n", "TRIANGLE_STRIPS"),
            ("VERTICES 1 2\n1 0\n", "VERTICES"),
            ("POLYGONS 1 4\n3 0 1 2\nLINES 1 3\n2 0 1\n", "either lines"),
            ("POLYGONS 2 4\n3 0 1 2\n", "ends before cell 1"),
            ("POLYGONS 1 4\n3 0 1 2 3\n", "keyword '3'"),
            ("POLYGONS 1 4\n7 0 1 2\n", "announces 7 vertices"),
            ("", "no lines or polygons"),
        ] {
            std::fs::write(&f, format!("{head}{body}")).unwrap();
            let e = read_legacy_vtk_surface(&f).unwrap_err();
            let m = e.to_string();
            assert!(m.contains("p.vtk") && m.contains(expect), "{body:?}: {m}");
            assert_eq!(e.exit_code(), 2);
        }
        std::fs::write(
            &f,
            "# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\n",
        )
        .unwrap();
        let e = read_legacy_vtk_surface(&f).unwrap_err().to_string();
        assert!(e.contains("STRUCTURED_POINTS is not supported"), "{e}");
    }

    #[test]
    fn truncated_and_malformed_files_are_reported() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("bad.vtk");
        let cases = [
            ("# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 3 double\n0 0 0 1 0", "ends early"),
            ("hello", "not a legacy VTK"),
            ("# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 3 double\n0 0 0 1 0 0 0 1 0\nCELLS 1 4\n3 0 1 5\nCELL_TYPES 1\n5\n", "only 3 points"),
            ("# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 3 double\n0 0 0 1 0 0 nan 1 0\nCELLS 1 4\n3 0 1 2\nCELL_TYPES 1\n5\n", "non-finite"),
            ("# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 4 double\n0 0 0 1 0 0 0 1 0 0 0 1\nCELLS 2 9\n3 0 1 2\n4 0 1 2 3\nCELL_TYPES 2\n5 10\n", "mixed cell types"),
        ];
        for (text, expect) in cases {
            std::fs::write(&f, text).unwrap();
            let e = read_legacy_vtk(&f, &ReadOptions::default()).unwrap_err();
            let msg = e.to_string();
            assert!(msg.contains("bad.vtk") && msg.contains(expect), "{msg}");
            assert_eq!(e.exit_code(), 2);
        }
    }
}
