//! DICOM element lengths are checked as the parser reads them, before it allocates: the slow
//! fuzz case (an explicit VR that is no VR, whose 4-byte length declared 2 GiB in a 200-byte
//! file; the reader took 15 s and 2 GiB before refusing it) is refused at once, and the largest
//! allocation made while reading it is measured by a counting allocator.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use ventrack::io::{read_volume, VolumeReadOptions};

/// The system allocator, recording the largest single allocation of a thread while armed.
struct Largest;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

fn record(size: usize) {
    if ARMED.with(Cell::get) {
        LARGEST.with(|l| l.set(l.get().max(size)));
    }
}

// SAFETY: every call is forwarded to the system allocator unchanged; the recording touches
// only const-initialised thread-locals, which never allocate.
unsafe impl GlobalAlloc for Largest {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        record(layout.size());
        System.alloc(layout)
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        record(layout.size());
        System.alloc_zeroed(layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        record(new_size);
        System.realloc(ptr, layout, new_size)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
}

#[global_allocator]
static ALLOCATOR: Largest = Largest;

/// The largest allocation `f` makes on this thread, and its result.
fn largest_allocation<T>(f: impl FnOnce() -> T) -> (usize, T) {
    LARGEST.with(|l| l.set(0));
    ARMED.with(|a| a.set(true));
    let out = f();
    ARMED.with(|a| a.set(false));
    (LARGEST.with(Cell::get), out)
}

/// Appends an explicit VR element with a 16-bit length.
fn short(b: &mut Vec<u8>, group: u16, element: u16, vr: &[u8; 2], value: &[u8]) {
    b.extend_from_slice(&group.to_le_bytes());
    b.extend_from_slice(&element.to_le_bytes());
    b.extend_from_slice(vr);
    b.extend_from_slice(&(value.len() as u16).to_le_bytes());
    b.extend_from_slice(value);
}

/// A Part 10 file in explicit VR little endian (meta group with its group length, Rows and
/// Columns), then element (FF28,00FF) with the VR bytes `00 53` ("\0S", no VR) and, as the
/// parser reads an unknown VR, 2 reserved bytes and the 4-byte length `length`, then 4 bytes.
fn unknown_vr_declaring(length: u32) -> Vec<u8> {
    let mut meta = Vec::new();
    short(&mut meta, 0x0002, 0x0010, b"UI", b"1.2.840.10008.1.2.1\0");
    let mut b = vec![0u8; 128];
    b.extend_from_slice(b"DICM");
    short(
        &mut b,
        0x0002,
        0x0000,
        b"UL",
        &(meta.len() as u32).to_le_bytes(),
    );
    b.extend_from_slice(&meta);
    short(&mut b, 0x0028, 0x0010, b"US", &5u16.to_le_bytes());
    short(&mut b, 0x0028, 0x0011, b"US", &6u16.to_le_bytes());
    b.extend_from_slice(&[0x28, 0xFF, 0xFF, 0x00, 0x00, b'S', 0x02, 0x00]);
    b.extend_from_slice(&length.to_le_bytes());
    b.extend_from_slice(&[1, 2, 3, 4]);
    b
}

#[test]
fn an_unknown_vr_with_a_long_length_is_refused_before_the_parser_allocates_it() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("unknown_vr.dcm");
    let bytes = unknown_vr_declaring(0x7FE0_0000);
    std::fs::write(&p, &bytes).unwrap();
    let (largest, read) = largest_allocation(|| read_volume(&p, &VolumeReadOptions::default()));
    let e = read.unwrap_err();
    let msg = e.to_string();
    assert_eq!(e.exit_code(), 2, "{msg}");
    for words in ["unknown_vr.dcm", "(FF28,00FF)", "2145386496", "file ends"] {
        assert!(msg.contains(words), "'{words}' not in: {msg}");
    }
    // Nothing near the declared 2 GiB: the file itself (read whole for the walk) is the
    // largest thing allocated, give or take the path buffers.
    assert!(largest < 64 << 10, "largest allocation {largest} B");
}

/// libFuzzer's slowest DICOM cases (578 bytes each, kept in `tests/fuzz/regressions`): Columns
/// written as FL with 2 bytes, Image Position as AT with 6. The parser read on into the next
/// header and allocated 0.76 and 1.5 GB before it failed; the walk now refuses a length that is
/// no multiple of its VR's value size, before the parser runs.
#[test]
fn a_value_length_that_splits_a_value_is_refused_before_the_parser_runs() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, &[u8], &str); 2] = [
        (
            "fl.dcm",
            include_bytes!("../fuzz/regressions/dicom_fl_of_2_bytes.dcm"),
            "(0028,0011) at byte 448 has VR FL of 4-byte values but declares 2 bytes",
        ),
        (
            "at.dcm",
            include_bytes!("../fuzz/regressions/dicom_at_of_6_bytes.dcm"),
            "(0020,0032) at byte 384 has VR AT of 4-byte values but declares 6 bytes",
        ),
    ];
    for (name, bytes, said) in cases {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        let (largest, read) = largest_allocation(|| read_volume(&p, &VolumeReadOptions::default()));
        let e = read.unwrap_err();
        let msg = e.to_string();
        assert_eq!(e.exit_code(), 2, "{msg}");
        assert!(msg.contains(name) && msg.contains(said), "{msg}");
        assert!(largest < 64 << 10, "{name}: largest allocation {largest} B");
    }
}
