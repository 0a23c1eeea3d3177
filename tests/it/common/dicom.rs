//! A minimal DICOM slice writer for the tests: one grey, 16-bit, uncompressed (explicit VR
//! little endian) image per file, with the geometry and rescale a reader must honour.

use std::path::Path;

use dicom_core::value::PrimitiveValue;
use dicom_core::{dicom_value, Tag, VR};
use dicom_object::mem::InMemElement;
use dicom_object::meta::FileMetaTableBuilder;
use dicom_object::InMemDicomObject;

/// One slice: its size, geometry, identifiers and stored values (row by row).
pub struct Slice<'a> {
    /// SOP class UID (CT or MR image storage).
    pub sop_class: &'a str,
    /// Series instance UID.
    pub series: String,
    /// SOP instance UID.
    pub instance: String,
    /// Columns and rows.
    pub size: [usize; 2],
    /// Pixel spacing as DICOM orders it: between rows, then between columns (mm).
    pub pixel_spacing: [f64; 2],
    /// Image position (patient) of the first voxel (mm).
    pub position: [f64; 3],
    /// Rescale intercept and slope.
    pub rescale: [f64; 2],
    /// Stored values, `size[0] * size[1]`, row by row.
    pub stored: Vec<u16>,
    /// Further elements (patient tags, say).
    pub extra: Vec<InMemElement>,
}

fn ds(values: &[f64]) -> PrimitiveValue {
    PrimitiveValue::Strs(values.iter().map(|v| format!("{v}")).collect())
}

/// Writes `s` to `path` as a DICOM file with its file meta group.
pub fn write_slice(path: &Path, s: Slice<'_>) {
    let el = |tag: Tag, vr: VR, v: PrimitiveValue| InMemElement::new(tag, vr, v);
    let us = |tag: Tag, v: u16| el(tag, VR::US, dicom_value!(U16, v));
    let mut elements = vec![
        el(
            Tag(0x0008, 0x0016),
            VR::UI,
            PrimitiveValue::from(s.sop_class),
        ),
        el(
            Tag(0x0008, 0x0018),
            VR::UI,
            PrimitiveValue::from(s.instance.clone()),
        ),
        el(Tag(0x0020, 0x000E), VR::UI, PrimitiveValue::from(s.series)),
        el(Tag(0x0020, 0x0032), VR::DS, ds(&s.position)),
        el(
            Tag(0x0020, 0x0037),
            VR::DS,
            ds(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0]),
        ),
        us(Tag(0x0028, 0x0002), 1),
        el(
            Tag(0x0028, 0x0004),
            VR::CS,
            dicom_value!(Str, "MONOCHROME2"),
        ),
        us(Tag(0x0028, 0x0010), s.size[1] as u16),
        us(Tag(0x0028, 0x0011), s.size[0] as u16),
        el(Tag(0x0028, 0x0030), VR::DS, ds(&s.pixel_spacing)),
        us(Tag(0x0028, 0x0100), 16),
        us(Tag(0x0028, 0x0101), 16),
        us(Tag(0x0028, 0x0102), 15),
        us(Tag(0x0028, 0x0103), 0),
        el(Tag(0x0028, 0x1052), VR::DS, ds(&[s.rescale[0]])),
        el(Tag(0x0028, 0x1053), VR::DS, ds(&[s.rescale[1]])),
        el(
            Tag(0x7FE0, 0x0010),
            VR::OW,
            PrimitiveValue::U16(s.stored.into()),
        ),
    ];
    elements.extend(s.extra);
    InMemDicomObject::from_element_iter(elements)
        .with_meta(
            FileMetaTableBuilder::new()
                .transfer_syntax("1.2.840.10008.1.2.1")
                .media_storage_sop_class_uid(s.sop_class)
                .media_storage_sop_instance_uid(s.instance),
        )
        .unwrap()
        .write_to_file(path)
        .unwrap();
}
