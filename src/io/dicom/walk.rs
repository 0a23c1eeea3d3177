//! A walk over the elements of a DICOM Part 10 file before the parser reads it: every declared
//! length must end inside the file. The parser allocates what an element declares, so a
//! length of 0xEFFFFFFE in a small file would otherwise ask for 3.9 GB before failing.
//!
//! The walk knows only the element headers (PS3.5 section 7.1): tag, VR (explicit syntaxes)
//! and length; an undefined length (0xFFFFFFFF, a sequence or encapsulated pixel data) is
//! entered, its items and delimiters walked like elements.

use std::io::Read as _;
use std::path::Path;

use crate::io::FormatError;
use crate::{budget, Error, Result};

/// VRs whose length is 4 bytes after 2 reserved ones in explicit syntaxes.
const LONG_VRS: [&[u8; 2]; 13] = [
    b"OB", b"OD", b"OF", b"OL", b"OV", b"OW", b"SQ", b"SV", b"UC", b"UN", b"UR", b"UT", b"UV",
];

/// How the data set is encoded.
#[derive(Clone, Copy)]
struct Encoding {
    explicit: bool,
    big_endian: bool,
}

/// One element header: tag, value start and declared length.
struct Header {
    group: u16,
    element: u16,
    value_at: usize,
    length: u32,
}

fn u16_at(b: &[u8], at: usize, big: bool) -> u16 {
    let x = [b[at], b[at + 1]];
    if big {
        u16::from_be_bytes(x)
    } else {
        u16::from_le_bytes(x)
    }
}

fn u32_at(b: &[u8], at: usize, big: bool) -> u32 {
    let x = [b[at], b[at + 1], b[at + 2], b[at + 3]];
    if big {
        u32::from_be_bytes(x)
    } else {
        u32::from_le_bytes(x)
    }
}

/// The element header at `at`, or `None` when fewer bytes than a header remain (the parser
/// then says what is wrong).
fn header(b: &[u8], at: usize, enc: Encoding) -> Option<Header> {
    if at + 8 > b.len() {
        return None;
    }
    let (group, element) = (
        u16_at(b, at, enc.big_endian),
        u16_at(b, at + 2, enc.big_endian),
    );
    let (value_at, length) = if group == 0xFFFE || !enc.explicit {
        (at + 8, u32_at(b, at + 4, enc.big_endian))
    } else if LONG_VRS.iter().any(|vr| b[at + 4..at + 6] == vr[..]) {
        if at + 12 > b.len() {
            return None;
        }
        (at + 12, u32_at(b, at + 8, enc.big_endian))
    } else {
        (at + 8, u32::from(u16_at(b, at + 6, enc.big_endian)))
    };
    Some(Header {
        group,
        element,
        value_at,
        length,
    })
}

/// Walks the elements of `b` from `at`, checking each declared length against the end; stops
/// at the first element of another group than `only_group` when one is given. Returns where
/// it stopped and the value of (0002,0010) if seen.
fn walk(
    path: &Path,
    b: &[u8],
    mut at: usize,
    enc: Encoding,
    only_group: Option<u16>,
) -> Result<(usize, Option<String>)> {
    let mut syntax = None;
    while let Some(h) = header(b, at, enc) {
        if only_group.is_some_and(|g| g != h.group) {
            break;
        }
        if h.length == u32::MAX {
            at = h.value_at;
            continue;
        }
        let end = h.value_at as u64 + u64::from(h.length);
        if end > b.len() as u64 {
            return Err(FormatError::DicomLength {
                group: h.group,
                element: h.element,
                at: h.value_at,
                length: h.length.into(),
                file_len: b.len(),
            }
            .in_file(path));
        }
        if (h.group, h.element) == (0x0002, 0x0010) {
            let text = String::from_utf8_lossy(&b[h.value_at..end as usize]);
            syntax = Some(text.trim_end_matches(['\0', ' ']).to_string());
        }
        at = end as usize;
    }
    Ok((at, syntax))
}

/// Checks every declared length of a Part 10 file (preamble, `DICM`, file meta group in
/// explicit VR little endian, then the data set in its transfer syntax; a deflated data set
/// is inflated within the memory budget first). A file without the `DICM` magic is left to
/// the parser.
pub(super) fn check_lengths(path: &Path, b: &[u8]) -> Result<()> {
    if b.len() < 132 || &b[128..132] != b"DICM" {
        return Ok(());
    }
    let meta = Encoding {
        explicit: true,
        big_endian: false,
    };
    let (at, syntax) = walk(path, b, 132, meta, Some(0x0002))?;
    let syntax = syntax.unwrap_or_default();
    let enc = Encoding {
        explicit: syntax != "1.2.840.10008.1.2",
        big_endian: syntax == "1.2.840.10008.1.2.2",
    };
    if syntax == "1.2.840.10008.1.2.1.99" {
        let limit = budget::max_memory();
        let mut set = Vec::new();
        flate2::read::DeflateDecoder::new(&b[at..])
            .take(limit.saturating_add(1))
            .read_to_end(&mut set)
            .map_err(|e| Error::bad_file(path, format!("deflated data set: {e}")))?;
        budget::check(
            || format!("{}: the inflated data set", path.display()),
            set.len() as u128,
            1,
        )?;
        return walk(path, &set, 0, enc, None).map(|_| ());
    }
    walk(path, b, at, enc, None).map(|_| ())
}
