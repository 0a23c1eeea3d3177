//! A reader for VTK XML files (`UnstructuredGrid` `.vtu`, `PolyData` `.vtp`, `ImageData` `.vti`),
//! written on quick-xml because vtkio cannot read raw appended data (VTK's default output) and
//! copies every array through its own model. Reads one piece; `DataArray`s in `ascii`, inline `binary` (base64,
//! `UInt32` or `UInt64` header, optionally zlib-compressed) and `appended` (raw or base64)
//! formats, either byte order.

use base64::Engine;
use quick_xml::events::{BytesStart, Event};
use rayon::prelude::*;
use std::borrow::Cow;
use std::collections::HashMap;
use std::io::Read;

/// Values of one data array, integers kept exact.
#[derive(Debug, Clone)]
pub(crate) enum Values {
    /// Float32 / Float64 data.
    F(Vec<f64>),
    /// Integer data.
    I(Vec<i64>),
}

impl Values {
    /// The values as floats.
    pub fn into_f64(self) -> Vec<f64> {
        match self {
            Values::F(v) => v,
            Values::I(v) => v
                .into_par_iter()
                .with_min_len(1 << 14)
                .map(|x| x as f64)
                .collect(),
        }
    }
    /// The values as integers (floats must be whole numbers).
    pub fn into_i64(self, name: &str) -> Result<Vec<i64>, String> {
        match self {
            Values::I(v) => Ok(v),
            Values::F(v) => v
                .into_iter()
                .map(|x| {
                    if x.fract() == 0.0 && x.abs() < 9.0e15 {
                        Ok(x as i64)
                    } else {
                        Err(format!("array '{name}' holds the non-integer {x}"))
                    }
                })
                .collect(),
        }
    }
    fn len(&self) -> usize {
        match self {
            Values::F(v) => v.len(),
            Values::I(v) => v.len(),
        }
    }
}

/// One `DataArray` of the file.
#[derive(Debug, Clone)]
pub(crate) struct Array {
    /// The enclosing section: `PointData`, `CellData`, `FieldData`, `Points`, `Cells`, `Lines`,
    /// `Polys`, `Verts` or `Strips`.
    pub section: String,
    /// `Name` attribute (empty when absent).
    pub name: String,
    /// `NumberOfComponents`.
    pub ncomp: usize,
    /// The values.
    pub values: Values,
}

/// The content of a VTK XML file with one piece.
#[derive(Debug, Default)]
pub(crate) struct XmlFile {
    /// `type` attribute of `VTKFile`.
    pub kind: String,
    /// Attributes of the `Piece` element.
    pub piece: HashMap<String, String>,
    /// Attributes of the dataset element (the one named as `kind`, e.g. `ImageData`'s extent,
    /// origin and spacing).
    pub dataset: HashMap<String, String>,
    /// Attributes of the `PointData` element (the active `Scalars`, `Vectors`).
    pub point_data: HashMap<String, String>,
    /// All data arrays in file order.
    pub arrays: Vec<Array>,
}

impl XmlFile {
    /// Removes and returns the array named `name` in `section` (the first one for `Points`).
    pub fn take(&mut self, section: &str, name: Option<&str>) -> Option<Array> {
        let i = self
            .arrays
            .iter()
            .position(|a| a.section == section && name.is_none_or(|n| a.name == n))?;
        Some(self.arrays.remove(i))
    }

    /// A piece attribute as a count (0 when absent).
    pub fn count(&self, attr: &str) -> Result<usize, String> {
        match self.piece.get(attr) {
            None => Ok(0),
            Some(s) => s
                .trim()
                .parse()
                .map_err(|_| format!("Piece attribute {attr}=\"{s}\" is not a count")),
        }
    }
}

#[derive(Clone, Copy, Default)]
struct Encoding {
    header64: bool,
    big_endian: bool,
    zlib: bool,
}

/// A `DataArray` being read; its text borrows the file's bytes unless it came in several pieces.
struct Pending<'a> {
    section: String,
    name: String,
    ty: String,
    ncomp: usize,
    format: String,
    offset: Option<usize>,
    text: Cow<'a, [u8]>,
}

fn attrs(e: &BytesStart) -> Result<HashMap<String, String>, String> {
    let mut out = HashMap::new();
    for a in e.attributes() {
        let a = a.map_err(|err| format!("malformed XML attribute: {err}"))?;
        let key = String::from_utf8_lossy(a.key.as_ref()).into_owned();
        let value = a
            .unescape_value()
            .map_err(|err| format!("malformed XML attribute: {err}"))?
            .into_owned();
        out.insert(key, value);
    }
    Ok(out)
}

fn short(b: &[u8]) -> String {
    String::from_utf8_lossy(&b[..b.len().min(40)]).into_owned()
}

/// Parses a VTK XML file held in memory.
pub(crate) fn parse(bytes: &[u8]) -> Result<XmlFile, String> {
    // Raw appended data is binary and not XML: split it off before parsing.
    let (xml_part, appended) = match find(bytes, b"<AppendedData") {
        Some(pos) => (&bytes[..pos], Some(&bytes[pos..])),
        None => (bytes, None),
    };
    let text = std::str::from_utf8(xml_part)
        .map_err(|_| "not a VTK XML file (the XML part is not UTF-8 text)".to_string())?;
    let mut reader = quick_xml::Reader::from_str(text);
    let mut p = Parser::default();
    loop {
        let ev = reader.read_event().map_err(|e| {
            let at = reader.buffer_position() as usize;
            if at >= text.len() {
                format!("file ends early (truncated): malformed XML at the end: {e}")
            } else {
                format!("malformed XML near byte {at}: {e}")
            }
        })?;
        match ev {
            Event::Start(ref e) => p.start(e, false)?,
            Event::Empty(ref e) => p.start(e, true)?,
            Event::Text(t) => p.text(t.into_inner()),
            Event::CData(t) => p.text(t.into_inner()),
            Event::End(e) => p.end(e.name().as_ref())?,
            Event::Eof => break,
            _ => {}
        }
    }
    p.finish(appended)
}

/// The state of [`parse`] between XML events.
#[derive(Default)]
struct Parser<'a> {
    file: XmlFile,
    enc: Encoding,
    seen_root: bool,
    closed_root: bool,
    pieces: usize,
    /// The names of the open elements.
    stack: Vec<String>,
    /// The `DataArray` being read.
    pending: Option<Pending<'a>>,
    /// Arrays whose data is in the `<AppendedData>` block.
    deferred: Vec<Pending<'a>>,
}

impl<'a> Parser<'a> {
    /// An opening (or empty) element.
    fn start(&mut self, e: &BytesStart, is_empty: bool) -> Result<(), String> {
        let name = String::from_utf8_lossy(e.name().as_ref()).into_owned();
        let a = attrs(e)?;
        if !self.seen_root {
            if name != "VTKFile" {
                return Err(format!("not a VTK XML file (root element <{name}>)"));
            }
            self.seen_root = true;
            self.file.kind = a.get("type").cloned().unwrap_or_default();
            self.enc = Encoding::of_root(&a)?;
        } else if name == "Piece" {
            self.pieces += 1;
            if self.pieces > 1 {
                return Err("files with several pieces are not supported".into());
            }
            self.file.piece = a;
        } else if name == self.file.kind {
            self.file.dataset = a;
        } else if name == "PointData" {
            self.file.point_data = a;
        } else if name == "DataArray" {
            let section = self.stack.last().cloned().unwrap_or_default();
            let p = Pending::of_attributes(section, &a)?;
            if is_empty {
                finish_array(p, self.enc, &mut self.file, &mut self.deferred)?;
            } else {
                self.pending = Some(p);
            }
        }
        if !is_empty {
            self.stack.push(name);
        }
        Ok(())
    }

    /// Text or CDATA: data only directly inside a `DataArray` (VTK nests `<InformationKey>`s
    /// there).
    fn text(&mut self, t: Cow<'a, [u8]>) {
        if self.stack.last().is_some_and(|n| n == "DataArray") {
            if let Some(p) = self.pending.as_mut() {
                if p.text.is_empty() {
                    p.text = t;
                } else {
                    p.text.to_mut().extend_from_slice(&t);
                }
            }
        }
    }

    /// A closing element.
    fn end(&mut self, name: &[u8]) -> Result<(), String> {
        if name == b"DataArray" {
            if let Some(p) = self.pending.take() {
                finish_array(p, self.enc, &mut self.file, &mut self.deferred)?;
            }
        }
        if name == b"VTKFile" {
            self.closed_root = true;
        }
        self.stack.pop();
        Ok(())
    }

    /// After the last event: the checks of the whole file and the appended arrays.
    fn finish(mut self, appended: Option<&[u8]>) -> Result<XmlFile, String> {
        if !self.seen_root {
            return Err("not a VTK XML file (no <VTKFile> element)".into());
        }
        if self.pieces == 0 {
            return Err("the file has no <Piece>".into());
        }
        match appended {
            None => {
                if !self.closed_root {
                    return Err("file ends early (truncated: no closing </VTKFile>)".into());
                }
                if let Some(p) = self.deferred.first() {
                    return Err(format!(
                        "array '{}' is in appended format but the file has no <AppendedData>",
                        p.name
                    ));
                }
            }
            Some(app) => read_appended(app, self.deferred, self.enc, &mut self.file)?,
        }
        Ok(self.file)
    }
}

impl Encoding {
    /// The encoding the `VTKFile` element's attributes announce.
    fn of_root(a: &HashMap<String, String>) -> Result<Encoding, String> {
        let big_endian = match a.get("byte_order").map(String::as_str) {
            None | Some("LittleEndian") => false,
            Some("BigEndian") => true,
            Some(o) => return Err(format!("unknown byte_order \"{o}\"")),
        };
        let header64 = match a.get("header_type").map(String::as_str) {
            None | Some("UInt32") => false,
            Some("UInt64") => true,
            Some(h) => return Err(format!("unsupported header_type \"{h}\"")),
        };
        let zlib = match a.get("compressor").map(String::as_str) {
            None | Some("") => false,
            Some("vtkZLibDataCompressor") => true,
            Some(c) => {
                return Err(format!(
                    "unsupported compressor \"{c}\" (only vtkZLibDataCompressor is read)"
                ))
            }
        };
        Ok(Encoding {
            header64,
            big_endian,
            zlib,
        })
    }
}

impl Pending<'_> {
    /// A `DataArray` of `section` from its attributes, before its data.
    fn of_attributes<'a>(
        section: String,
        a: &HashMap<String, String>,
    ) -> Result<Pending<'a>, String> {
        let ncomp = match a.get("NumberOfComponents") {
            None => 1,
            Some(s) => s.trim().parse().ok().filter(|&n| n > 0).ok_or_else(|| {
                format!("DataArray NumberOfComponents=\"{s}\" is not a positive count")
            })?,
        };
        let format = a.get("format").cloned().unwrap_or_else(|| "ascii".into());
        let offset = match a.get("offset") {
            None => None,
            Some(s) => Some(
                s.trim()
                    .parse()
                    .map_err(|_| format!("DataArray offset=\"{s}\" is not a number"))?,
            ),
        };
        Ok(Pending {
            section,
            name: a.get("Name").cloned().unwrap_or_default(),
            ty: a
                .get("type")
                .cloned()
                .ok_or("a DataArray has no type attribute")?,
            ncomp,
            format,
            offset,
            text: Cow::Borrowed(&[]),
        })
    }
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    memchr::memmem::find(hay, needle)
}

fn finish_array<'a>(
    p: Pending<'a>,
    enc: Encoding,
    file: &mut XmlFile,
    deferred: &mut Vec<Pending<'a>>,
) -> Result<(), String> {
    let values = match p.format.as_str() {
        "ascii" => parse_ascii(&p.text, &p.ty, &p.name)?,
        "binary" => {
            let raw = decode_base64(&p.text).map_err(|e| format!("array '{}': {e}", p.name))?;
            let data = unpack(&raw, enc).map_err(|e| format!("array '{}': {e}", p.name))?;
            convert(&data, &p.ty, enc.big_endian, &p.name)?
        }
        "appended" => {
            deferred.push(p);
            return Ok(());
        }
        f => return Err(format!("array '{}': unknown format \"{f}\"", p.name)),
    };
    check_tuples(&values, p.ncomp, &p.name)?;
    file.arrays.push(Array {
        section: p.section,
        name: p.name,
        ncomp: p.ncomp,
        values,
    });
    Ok(())
}

fn check_tuples(v: &Values, ncomp: usize, name: &str) -> Result<(), String> {
    if v.len() % ncomp != 0 {
        return Err(format!(
            "array '{name}' has {} values, not a multiple of its {ncomp} components",
            v.len()
        ));
    }
    Ok(())
}

fn read_appended(
    app: &[u8],
    deferred: Vec<Pending<'_>>,
    enc: Encoding,
    file: &mut XmlFile,
) -> Result<(), String> {
    let tag_end = app
        .iter()
        .position(|&b| b == b'>')
        .ok_or("file ends early inside <AppendedData>")?;
    let tag = String::from_utf8_lossy(&app[..tag_end]).into_owned();
    let base64 = if tag.contains("\"base64\"") {
        true
    } else if tag.contains("\"raw\"") {
        false
    } else {
        return Err("<AppendedData> has no encoding=\"raw\" or \"base64\"".into());
    };
    let underscore = app[tag_end..]
        .iter()
        .position(|&b| b == b'_')
        .ok_or("file ends early: <AppendedData> has no '_' marker")?;
    let data = &app[tag_end + underscore + 1..];
    let mut offsets: Vec<usize> = deferred.iter().filter_map(|p| p.offset).collect();
    offsets.sort_unstable();
    for p in deferred {
        let off = p
            .offset
            .ok_or_else(|| format!("appended array '{}' has no offset", p.name))?;
        if off > data.len() {
            return Err(format!(
                "file ends early (truncated): array '{}' starts at offset {off}, past the end of the appended data",
                p.name
            ));
        }
        let bytes = if base64 {
            // The array's characters run to the next array's offset (or the closing tag).
            let end = offsets
                .iter()
                .copied()
                .find(|&o| o > off)
                .unwrap_or_else(|| {
                    find(&data[off..], b"</AppendedData")
                        .map(|e| off + e)
                        .unwrap_or(data.len())
                });
            let raw =
                decode_base64(&data[off..end]).map_err(|e| format!("array '{}': {e}", p.name))?;
            let data = unpack(&raw, enc).map_err(|e| format!("array '{}': {e}", p.name))?;
            Cow::Owned(data.into_owned())
        } else {
            unpack(&data[off..], enc).map_err(|e| format!("array '{}': {e}", p.name))?
        };
        let values = convert(&bytes, &p.ty, enc.big_endian, &p.name)?;
        check_tuples(&values, p.ncomp, &p.name)?;
        file.arrays.push(Array {
            section: p.section,
            name: p.name,
            ncomp: p.ncomp,
            values,
        });
    }
    Ok(())
}

/// Decodes base64 text that may be several concatenated streams (VTK encodes the header and the
/// data of compressed arrays separately, each padded), ignoring whitespace.
fn decode_base64(text: &[u8]) -> Result<Vec<u8>, String> {
    let text = text.trim_ascii();
    // Copy without whitespace only when there is whitespace inside (line-wrapped data).
    let spaced = text
        .par_chunks(1 << 16)
        .any(|c| c.iter().any(|b| b.is_ascii_whitespace()));
    let clean: Cow<[u8]> = if spaced {
        text.iter()
            .copied()
            .filter(|b| !b.is_ascii_whitespace())
            .collect::<Vec<u8>>()
            .into()
    } else {
        text.into()
    };
    let mut out = Vec::with_capacity(clean.len() / 4 * 3);
    let mut start = 0;
    while start < clean.len() {
        // A stream ends at the quad holding its first '='.
        let end = match memchr::memchr(b'=', &clean[start..]) {
            Some(p) => (start + (p / 4 + 1) * 4).min(clean.len()),
            None => clean.len(),
        };
        decode_stream(&clean[start..end], &mut out)
            .map_err(|e| format!("bad base64 data ({e}); the file is truncated or corrupt"))?;
        start = end;
    }
    Ok(out)
}

/// Decodes one padded base64 stream, appending to `out`; large streams in parallel chunks (only
/// the last chunk can hold padding, so every other chunk decodes to exactly 3/4 of its size).
fn decode_stream(s: &[u8], out: &mut Vec<u8>) -> Result<(), base64::DecodeSliceError> {
    const QUADS: usize = 1 << 16;
    let engine = &base64::engine::general_purpose::STANDARD;
    if s.len() < 8 * QUADS || s.len() % 4 != 0 {
        let start = out.len();
        out.resize(start + s.len().div_ceil(4) * 3, 0);
        let n = engine.decode_slice(s, &mut out[start..])?;
        out.truncate(start + n);
        return Ok(());
    }
    let start = out.len();
    out.resize(start + s.len() / 4 * 3, 0);
    let written = s
        .par_chunks(4 * QUADS)
        .zip(out[start..].par_chunks_mut(3 * QUADS))
        .map(|(i, o)| engine.decode_slice(i, o))
        .collect::<Result<Vec<usize>, _>>()?;
    out.truncate(start + written.iter().sum::<usize>());
    Ok(())
}

fn read_uint(b: &[u8], at: usize, enc: Encoding) -> Result<usize, String> {
    let n = if enc.header64 { 8 } else { 4 };
    let s = b
        .get(at..at + n)
        .ok_or("data ends inside its header (truncated)")?;
    let v = match (enc.header64, enc.big_endian) {
        (true, false) => u64::from_le_bytes(s.try_into().map_err(|_| "header")?),
        (true, true) => u64::from_be_bytes(s.try_into().map_err(|_| "header")?),
        (false, false) => u32::from_le_bytes(s.try_into().map_err(|_| "header")?) as u64,
        (false, true) => u32::from_be_bytes(s.try_into().map_err(|_| "header")?) as u64,
    };
    usize::try_from(v).map_err(|_| "header size out of range".to_string())
}

/// Strips the binary header: `[nbytes] data` uncompressed (borrowed from `b`), `[nblocks,
/// block, last, sizes..] blocks` with zlib.
fn unpack(b: &[u8], enc: Encoding) -> Result<Cow<'_, [u8]>, String> {
    let w: usize = if enc.header64 { 8 } else { 4 };
    if !enc.zlib {
        let n = read_uint(b, 0, enc)?;
        let data = b.get(w..w.saturating_add(n)).ok_or_else(|| {
            format!(
                "the header announces {n} bytes but only {} follow (truncated)",
                b.len().saturating_sub(w)
            )
        })?;
        return Ok(Cow::Borrowed(data));
    }
    let nblocks = read_uint(b, 0, enc)?;
    let block = read_uint(b, w, enc)?;
    let last = read_uint(b, 2 * w, enc)?;
    if nblocks > b.len() {
        return Err(format!("bad compression header ({nblocks} blocks)"));
    }
    let mut sizes = Vec::with_capacity(nblocks);
    for i in 0..nblocks {
        sizes.push(read_uint(b, (3 + i) * w, enc)?);
    }
    // Locate every block first, then inflate them in parallel.
    let mut pos = (3 + nblocks) * w;
    let mut chunks = Vec::with_capacity(nblocks);
    for (i, &s) in sizes.iter().enumerate() {
        let chunk = b
            .get(pos..pos.saturating_add(s))
            .ok_or("compressed data ends early (truncated)")?;
        let expect = if i + 1 == nblocks && last != 0 {
            last
        } else {
            block
        };
        chunks.push((chunk, expect));
        pos += s;
    }
    let blocks: Vec<Vec<u8>> = chunks
        .par_iter()
        .enumerate()
        .map(|(i, &(chunk, expect))| {
            // Never inflate more than the header announces (a corrupt header or a zip bomb).
            let mut out = Vec::with_capacity(expect.min(chunk.len().saturating_mul(1032)));
            flate2::read::ZlibDecoder::new(chunk)
                .take(expect as u64 + 1)
                .read_to_end(&mut out)
                .map_err(|e| format!("zlib: {e}"))?;
            if out.len() != expect {
                return Err(format!(
                    "compressed block {i} holds {} bytes, the header says {expect}",
                    out.len()
                ));
            }
            Ok(out)
        })
        .collect::<Result<_, String>>()?;
    Ok(Cow::Owned(blocks.concat()))
}

fn type_size(ty: &str) -> Option<usize> {
    Some(match ty {
        "Int8" | "UInt8" => 1,
        "Int16" | "UInt16" => 2,
        "Int32" | "UInt32" | "Float32" => 4,
        "Int64" | "UInt64" | "Float64" => 8,
        _ => return None,
    })
}

fn convert(b: &[u8], ty: &str, big: bool, name: &str) -> Result<Values, String> {
    let size = type_size(ty).ok_or_else(|| format!("array '{name}': unsupported type \"{ty}\""))?;
    if b.len() % size != 0 {
        return Err(format!(
            "array '{name}': {} bytes is not a whole number of {ty} values",
            b.len()
        ));
    }
    macro_rules! conv {
        ($t:ty, $variant:ident, $to:ty) => {
            Values::$variant(
                b.par_chunks_exact(size)
                    .with_min_len(1 << 14)
                    .map(|c| {
                        // chunks_exact yields slices of exactly `size` bytes.
                        let a: [u8; std::mem::size_of::<$t>()] = c.try_into().unwrap_or_default();
                        (if big {
                            <$t>::from_be_bytes(a)
                        } else {
                            <$t>::from_le_bytes(a)
                        }) as $to
                    })
                    .collect(),
            )
        };
    }
    Ok(match ty {
        "Float32" => conv!(f32, F, f64),
        "Float64" => conv!(f64, F, f64),
        "Int8" => conv!(i8, I, i64),
        "UInt8" => conv!(u8, I, i64),
        "Int16" => conv!(i16, I, i64),
        "UInt16" => conv!(u16, I, i64),
        "Int32" => conv!(i32, I, i64),
        "UInt32" => conv!(u32, I, i64),
        "Int64" => conv!(i64, I, i64),
        // Values above i64::MAX wrap negative and are rejected as indices later.
        _ => conv!(u64, I, i64),
    })
}

fn parse_ascii(text: &[u8], ty: &str, name: &str) -> Result<Values, String> {
    type_size(ty).ok_or_else(|| format!("array '{name}': unsupported type \"{ty}\""))?;
    let s = std::str::from_utf8(text).map_err(|_| format!("array '{name}': not text"))?;
    let bad = |t: &str| {
        format!(
            "array '{name}': '{}' is not a {ty} number",
            short(t.as_bytes())
        )
    };
    if ty.starts_with("Float") {
        s.split_ascii_whitespace()
            .map(|t| t.parse::<f64>().map_err(|_| bad(t)))
            .collect::<Result<_, _>>()
            .map(Values::F)
    } else {
        s.split_ascii_whitespace()
            .map(|t| t.parse::<i64>().map_err(|_| bad(t)))
            .collect::<Result<_, _>>()
            .map(Values::I)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_streams_concatenated() {
        let e = &base64::engine::general_purpose::STANDARD;
        let mut s = e.encode([1u8, 2, 3, 4]);
        s.push_str(&e.encode([5u8, 6, 7, 8, 9]));
        assert_eq!(
            decode_base64(s.as_bytes()).unwrap(),
            vec![1, 2, 3, 4, 5, 6, 7, 8, 9]
        );
        assert!(decode_base64(b"AQID!").is_err());
        // Large streams take the parallel path; lengths not a multiple of 3 end in padding.
        for n in [1_000_000usize, 1_000_001, 1_000_002] {
            let data: Vec<u8> = (0..n).map(|i| (i * 7919 % 251) as u8).collect();
            let mut s = e.encode(&data[..n / 2]);
            s.push_str("\n  ");
            s.push_str(&e.encode(&data[n / 2..]));
            assert_eq!(decode_base64(s.as_bytes()).unwrap(), data, "n = {n}");
            let mut bad = e.encode(&data).into_bytes();
            bad[700_000] = b'#';
            assert!(decode_base64(&bad).is_err());
        }
    }

    #[test]
    fn lying_compression_header_is_an_error() {
        let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::fast());
        std::io::Write::write_all(&mut z, &[7u8; 100]).unwrap();
        let comp = z.finish().unwrap();
        let enc = Encoding {
            header64: true,
            big_endian: false,
            zlib: true,
        };
        for (block, last) in [(1u64 << 40, 1u64 << 40), (50, 0), (100, 99)] {
            let mut b: Vec<u8> = [1, block, last, comp.len() as u64]
                .iter()
                .flat_map(|x| x.to_le_bytes())
                .collect();
            b.extend_from_slice(&comp);
            let e = unpack(&b, enc).unwrap_err();
            assert!(e.contains("the header says"), "{e}");
        }
        let mut b: Vec<u8> = [1u64, 100, 100, comp.len() as u64]
            .iter()
            .flat_map(|x| x.to_le_bytes())
            .collect();
        b.extend_from_slice(&comp);
        assert_eq!(unpack(&b, enc).unwrap(), vec![7u8; 100]);
    }

    #[test]
    fn ascii_and_compressed_arrays() {
        let e = &base64::engine::general_purpose::STANDARD;
        let data: Vec<u8> = [1.5f32, -2.0]
            .iter()
            .flat_map(|x| x.to_le_bytes())
            .collect();
        let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
        std::io::Write::write_all(&mut z, &data).unwrap();
        let comp = z.finish().unwrap();
        let header: Vec<u8> = [1u32, 8, 8, comp.len() as u32]
            .iter()
            .flat_map(|x| x.to_le_bytes())
            .collect();
        let xml = format!(
            "<VTKFile type=\"PolyData\" compressor=\"vtkZLibDataCompressor\"><PolyData><Piece NumberOfPoints=\"2\">\
             <PointData><DataArray type=\"Float32\" Name=\"a\" format=\"binary\">{}{}</DataArray>\
             <DataArray type=\"Int32\" Name=\"b\" format=\"ascii\">3 -4</DataArray></PointData>\
             </Piece></PolyData></VTKFile>",
            e.encode(&header),
            e.encode(&comp)
        );
        let mut f = parse(xml.as_bytes()).unwrap();
        let Values::F(a) = f.take("PointData", Some("a")).unwrap().values else {
            panic!("float expected")
        };
        assert_eq!(a, vec![1.5, -2.0]);
        let b = f
            .take("PointData", Some("b"))
            .unwrap()
            .values
            .into_i64("b")
            .unwrap();
        assert_eq!(b, vec![3, -4]);
        assert_eq!(f.count("NumberOfPoints").unwrap(), 2);
        // Truncation anywhere is an error, never a panic.
        for cut in [10, 60, 150, xml.len() - 12] {
            assert!(parse(&xml.as_bytes()[..cut]).is_err(), "cut at {cut}");
        }
    }
}
