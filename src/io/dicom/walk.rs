//! A walk over the elements of a DICOM Part 10 file before the parser reads it: every declared
//! length must end inside the file. The parser allocates what an element declares, so a
//! length of 0xEFFFFFFE in a small file would otherwise ask for 3.9 GB before failing.
//!
//! The walk reads the element headers (PS3.5 section 7.1) exactly as the parser
//! (`dicom-encoding` 0.10) does, so that it checks every length the parser will allocate: tag,
//! VR (explicit syntaxes; a VR outside the short-length list, an unknown one too, has 2 reserved
//! bytes and a 4-byte length) or the dictionary's VR (implicit syntax), and length. It goes into
//! every sequence and item, of defined or undefined length, but not into the fragments of
//! encapsulated pixel data (bytes, not elements). The file meta group ends where its group
//! length (0002,0000) says, as for the parser.

use std::io::Read as _;
use std::path::Path;

use dicom_core::dictionary::{DataDictionary as _, DataDictionaryEntry as _};
use dicom_object::{StandardDataDictionary, Tag};

use crate::io::FormatError;
use crate::{budget, Error, Result};

/// VRs whose length is the 16-bit field right after the VR in explicit syntaxes (PS3.5 7.1.2,
/// table 7.1-2); every other VR has 2 reserved bytes and a 32-bit length (table 7.1-1).
const SHORT_VRS: [&[u8; 2]; 21] = [
    b"AE", b"AS", b"AT", b"CS", b"DA", b"DS", b"DT", b"FL", b"FD", b"IS", b"LO", b"LT", b"PN",
    b"SH", b"SL", b"SS", b"ST", b"TM", b"UI", b"UL", b"US",
];

/// The length that means "undefined" (a sequence, an item or encapsulated pixel data).
const UNDEFINED: u32 = u32::MAX;

/// How the data set is encoded.
#[derive(Clone, Copy)]
struct Encoding {
    explicit: bool,
    big_endian: bool,
}

/// One element header: tag, value start, declared length and whether the value is a sequence.
struct Header {
    group: u16,
    element: u16,
    value_at: usize,
    length: u32,
    sequence: bool,
    /// The VR as written (explicit syntaxes only).
    vr: Option<[u8; 2]>,
}

/// The size of one value of a fixed-size VR (PS3.5 6.2, table 6.2-1): a length that is no
/// multiple of it is invalid, and the parser would read on into the next header (a 578-byte
/// file so misread allocated 1.5 GB before it failed).
fn value_size(vr: &[u8; 2]) -> Option<u32> {
    match vr {
        b"US" | b"SS" | b"OW" => Some(2),
        b"UL" | b"SL" | b"FL" | b"AT" | b"OF" | b"OL" => Some(4),
        b"FD" | b"SV" | b"UV" | b"OD" | b"OV" => Some(8),
        _ => None,
    }
}

/// Refuses a length that is no multiple of its VR's value size.
fn check_value_size(path: &Path, h: &Header) -> Result<()> {
    let Some(vr) = h.vr else { return Ok(()) };
    match value_size(&vr) {
        Some(size) if h.length % size != 0 => Err(FormatError::DicomValueSize {
            group: h.group,
            element: h.element,
            at: h.value_at,
            vr: String::from_utf8_lossy(&vr).into_owned(),
            size,
            length: h.length,
        }
        .in_file(path)),
        _ => Ok(()),
    }
}

impl Header {
    fn is(&self, group: u16, element: u16) -> bool {
        (self.group, self.element) == (group, element)
    }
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

/// Whether the dictionary gives (group, element) the VR SQ (the implicit syntax's VR; pixel
/// data is OW there, as for the parser).
fn dictionary_sequence(group: u16, element: u16) -> bool {
    StandardDataDictionary
        .by_tag(Tag(group, element))
        .is_some_and(|e| e.vr().relaxed() == dicom_core::VR::SQ)
}

/// The element header at `at`, or `None` when fewer bytes than a header remain (the parser
/// then says what is wrong).
fn header(b: &[u8], at: usize, enc: Encoding) -> Option<Header> {
    if at.checked_add(8)? > b.len() {
        return None;
    }
    let big = enc.big_endian;
    let (group, element) = (u16_at(b, at, big), u16_at(b, at + 2, big));
    let (value_at, length, sequence) = if group == 0xFFFE {
        (at + 8, u32_at(b, at + 4, big), false)
    } else if !enc.explicit {
        let length = u32_at(b, at + 4, big);
        (at + 8, length, dictionary_sequence(group, element))
    } else if SHORT_VRS.iter().any(|vr| b[at + 4..at + 6] == vr[..]) {
        (at + 8, u32::from(u16_at(b, at + 6, big)), false)
    } else {
        if at + 12 > b.len() {
            return None;
        }
        (at + 12, u32_at(b, at + 8, big), &b[at + 4..at + 6] == b"SQ")
    };
    let vr = (enc.explicit && group != 0xFFFE).then(|| [b[at + 4], b[at + 5]]);
    Some(Header {
        group,
        element,
        value_at,
        length,
        sequence,
        vr,
    })
}

/// The error for an element whose declared length ends past the file.
fn too_long(path: &Path, h: &Header, file_len: usize) -> Error {
    FormatError::DicomLength {
        group: h.group,
        element: h.element,
        at: h.value_at,
        length: h.length.into(),
        file_len,
    }
    .in_file(path)
}

/// Where the value of `h` ends, or the error if past the end of `b`.
fn value_end(path: &Path, b: &[u8], h: &Header) -> Result<usize> {
    let end = h.value_at as u64 + u64::from(h.length);
    if end > b.len() as u64 {
        return Err(too_long(path, h, b.len()));
    }
    Ok(end as usize)
}

/// Walks the elements of a data set from `at` to the end of `b`, checking each declared length
/// against the end, going into sequences and items (not into pixel data fragments).
fn walk(path: &Path, b: &[u8], mut at: usize, enc: Encoding) -> Result<()> {
    // Inside encapsulated pixel data, whose items are fragments of bytes.
    let mut fragments = false;
    while let Some(h) = header(b, at, enc) {
        if h.length == UNDEFINED {
            fragments |= h.is(0x7FE0, 0x0010) && !h.sequence;
            at = h.value_at;
            continue;
        }
        let end = value_end(path, b, &h)?;
        check_value_size(path, &h)?;
        if h.is(0xFFFE, 0xE0DD) {
            fragments = false;
        }
        let nested = h.sequence || (h.is(0xFFFE, 0xE000) && !fragments);
        at = if nested { h.value_at } else { end };
    }
    Ok(())
}

/// Walks the file meta group from `at` (explicit VR little endian) as the parser reads it: the
/// group length (0002,0000) first, then elements until that many bytes are read (without a
/// group length, which the parser refuses, the elements of group 0002). Returns where the data
/// set starts and the transfer syntax, or `None` for an undefined length in the group (which
/// the parser refuses before allocating).
fn walk_meta(path: &Path, b: &[u8], mut at: usize) -> Result<Option<(usize, String)>> {
    let enc = Encoding {
        explicit: true,
        big_endian: false,
    };
    let mut group_length = None;
    if let Some(first) = header(b, at, enc).filter(|h| h.is(0x0002, 0x0000) && h.length == 4) {
        at = value_end(path, b, &first)?;
        group_length = Some(u32_at(b, first.value_at, false));
    }
    let (mut read, mut syntax) = (0u32, String::new());
    while let Some(h) = header(b, at, enc) {
        let more = group_length.map_or(h.group == 0x0002, |n| read < n);
        if !more {
            break;
        }
        if h.length == UNDEFINED {
            return Ok(None);
        }
        let end = value_end(path, b, &h)?;
        check_value_size(path, &h)?;
        if h.is(0x0002, 0x0010) {
            let text = String::from_utf8_lossy(&b[h.value_at..end]);
            syntax = text.trim_end_matches(['\0', ' ']).to_string();
        }
        read = read
            .saturating_add((h.value_at - at) as u32)
            .saturating_add(h.length);
        at = end;
    }
    Ok(Some((at, syntax)))
}

/// Checks every declared length of a Part 10 file (preamble, `DICM`, file meta group in
/// explicit VR little endian, then the data set in its transfer syntax; a deflated data set
/// is inflated within the memory budget first). A file without the `DICM` magic, or with a
/// file meta group the parser refuses anyway, is left to the parser.
pub(super) fn check_lengths(path: &Path, b: &[u8]) -> Result<()> {
    if b.len() < 132 || &b[128..132] != b"DICM" {
        return Ok(());
    }
    let Some((at, syntax)) = walk_meta(path, b, 132)? else {
        return Ok(());
    };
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
        return walk(path, &set, 0, enc);
    }
    walk(path, b, at, enc)
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXPLICIT: Encoding = Encoding {
        explicit: true,
        big_endian: false,
    };

    /// An explicit VR little endian element header with a 16-bit length.
    fn short(group: u16, element: u16, vr: &[u8; 2], length: u16) -> Vec<u8> {
        let mut b = [group.to_le_bytes(), element.to_le_bytes()].concat();
        b.extend_from_slice(vr);
        b.extend_from_slice(&length.to_le_bytes());
        b
    }

    /// An explicit VR little endian element header with 2 reserved bytes and a 32-bit length.
    fn long(group: u16, element: u16, vr: &[u8; 2], length: u32) -> Vec<u8> {
        let mut b = short(group, element, vr, 0);
        b.extend_from_slice(&length.to_le_bytes());
        b
    }

    /// An item header (no VR in any syntax).
    fn item(element: u16, length: u32) -> Vec<u8> {
        [0xFFFEu16.to_le_bytes(), element.to_le_bytes()]
            .concat()
            .into_iter()
            .chain(length.to_le_bytes())
            .collect()
    }

    fn refusal(b: &[u8]) -> String {
        walk(Path::new("x.dcm"), b, 0, EXPLICIT)
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn a_length_that_is_no_multiple_of_its_vr_value_size_is_refused() {
        // Image Position (Patient) written as AT with 6 bytes (a fuzz finding that made the
        // parser read on into the next header and allocate 1.5 GB).
        let mut b = short(0x0020, 0x0032, b"AT", 6);
        b.extend_from_slice(b"0\\0\\0 ");
        let msg = refusal(&b);
        assert!(msg.contains("(0020,0032)") && msg.contains("AT of 4-byte values but declares 6"));
        // Whole values of every fixed size, and a text VR of any length, pass.
        for (vr, len) in [(b"US", 4u16), (b"AT", 8), (b"FD", 16), (b"DS", 7)] {
            let mut b = short(0x0028, 0x0010, vr, len);
            b.resize(8 + len as usize, b'0');
            walk(Path::new("x.dcm"), &b, 0, EXPLICIT).unwrap();
        }
        let mut b = long(0x7FE0, 0x0010, b"OW", 3);
        b.resize(15, 0);
        assert!(refusal(&b).contains("OW of 2-byte values but declares 3"));
    }

    #[test]
    fn an_unknown_vr_has_the_long_header_as_for_the_parser() {
        let b = long(0xFF28, 0x00FF, &[0, b'S'], 0x7FE0_0000);
        let h = header(&b, 0, EXPLICIT).unwrap();
        assert_eq!((h.value_at, h.length), (12, 0x7FE0_0000));
        assert!(refusal(&b).contains("(FF28,00FF) at byte 12 declares 2145386496"));
        // A short VR keeps its 16-bit length.
        let h = header(&short(0x0028, 0x0010, b"US", 2), 0, EXPLICIT).unwrap();
        assert_eq!((h.value_at, h.length), (8, 2));
    }

    #[test]
    fn lengths_inside_sequences_and_items_of_defined_length_are_checked() {
        // SQ (defined length 20) > item (defined length 12) > an element declaring 1 GB.
        let inner = long(0x0008, 0x0100, b"OB", 1 << 30);
        let mut b = long(0x0008, 0x1140, b"SQ", 20);
        b.extend(item(0xE000, 12));
        b.extend(&inner);
        b.extend([0; 8]);
        assert!(refusal(&b).contains("(0008,0100)"), "{}", refusal(&b));
        // The same bytes inside encapsulated pixel data are a fragment, not an element.
        let mut px = long(0x7FE0, 0x0010, b"OB", UNDEFINED);
        px.extend(item(0xE000, 0));
        px.extend(item(0xE000, b.len() as u32));
        px.extend(&b);
        px.extend(item(0xE0DD, 0));
        assert!(walk(Path::new("x.dcm"), &px, 0, EXPLICIT).is_ok());
    }

    #[test]
    fn the_meta_group_ends_at_its_group_length() {
        // A group length of 0 ends the meta group at once: the next element, though of group
        // 0002, is data set (and its length checked there).
        let mut b = vec![0u8; 128];
        b.extend_from_slice(b"DICM");
        b.extend(short(0x0002, 0x0000, b"UL", 4));
        b.extend(0u32.to_le_bytes());
        let at = b.len();
        b.extend(short(0x0002, 0x0010, b"UI", 4));
        b.extend(b"1.2\0");
        assert_eq!(
            walk_meta(Path::new("x.dcm"), &b, 132).unwrap(),
            Some((at, String::new()))
        );
        // A long one takes it in, syntax and all.
        b[140..144].copy_from_slice(&12u32.to_le_bytes());
        let got = walk_meta(Path::new("x.dcm"), &b, 132).unwrap();
        assert_eq!(got, Some((b.len(), "1.2".to_string())));
    }
}
