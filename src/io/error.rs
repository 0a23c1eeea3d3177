//! The typed causes of this stage's errors: each variant carries the numbers of the failure,
//! its message is derived from them, and [`FormatError::exit_code`] says whose fault it is.
//!
//! A cause does not name its file: the reader adds it with [`FormatError::in_file`], so the
//! text is `<file>: <cause>`. Messages of the parsers of other crates (PNG, TIFF, NIfTI,
//! DICOM, XML) stay [`Error::BadFile`] messages.

use std::path::{Path, PathBuf};

use crate::Error;

/// What a reader or writer refuses.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FormatError {
    /// A table file (TSV) with no header row.
    #[error("empty table: no header row")]
    EmptyTable,
    /// A table row whose cell count differs from the header's.
    #[error("line {line}: {found} cells, the header has {expected}")]
    TableRowWidth {
        /// 1-based line number.
        line: usize,
        /// Cells found.
        found: usize,
        /// Cells in the header.
        expected: usize,
    },
    /// A table file whose bytes are not UTF-8 text.
    #[error("not a table: expected UTF-8 text (tab-separated)")]
    TableNotText,
    // Writing meshes and surfaces.
    /// An extra array whose length is not one tuple per point (or cell).
    #[error("{kind} array '{name}' has {len} values, expected {tuples} x {components}")]
    FieldLength {
        /// `point` or `cell`.
        kind: String,
        /// The array.
        name: String,
        /// Its values.
        len: usize,
        /// Points (or cells).
        tuples: usize,
        /// Its components.
        components: usize,
    },

    // Opening inputs.
    /// An input path that is not a regular file.
    #[error("expected a file, found {found}")]
    NotAFile {
        /// What is there (`a folder`).
        found: String,
    },
    /// An input the system cannot read (permissions, a device error).
    #[error("cannot read: {reason}")]
    Unreadable {
        /// The system's message.
        reason: String,
    },
    /// Text with bytes that are not UTF-8.
    #[error("line {line}: not UTF-8 text")]
    NotUtf8 {
        /// The line of the first bad byte (from 1).
        line: usize,
    },

    // Choosing the format.
    /// A mesh file name with an extension no mesh reader knows.
    #[error("unknown mesh format (expected .vtu, .vtk or .vtk.gz)")]
    UnknownMeshFormat,
    /// A surface file name with an extension no surface reader knows.
    #[error("unknown surface format (expected .vtp, .obj, .vtk or .vtk.gz)")]
    UnknownSurfaceFormat,
    /// A mesh output name with an extension no mesh writer knows.
    #[error("unknown mesh output format (expected .vtu or .vtk)")]
    UnknownMeshOutput,
    /// A surface output name with an extension no surface writer knows.
    #[error("unknown surface output format (expected .vtp, .obj or .vtk)")]
    UnknownSurfaceOutput,
    /// A mesh of another dimension than the one asked for.
    #[error("expected a {expected}D mesh, found a {found}D one")]
    MeshDimension {
        /// The dimension asked for.
        expected: usize,
        /// The dimension of the file's mesh.
        found: usize,
    },
    /// An image file name with an extension no image reader knows.
    #[error(
        "unknown image format '{extension}': expected .png, .tif, .tiff, .nii, .nii.gz, .vti, .dcm, a folder or a glob"
    )]
    UnknownImageFormat {
        /// The lower-case extension.
        extension: String,
    },
    /// A volume output name with an extension no volume writer knows.
    #[error("cannot write '.{extension}': use .png (2D), .vti, .nii or .nii.gz")]
    UnknownVolumeOutput {
        /// The lower-case extension.
        extension: String,
    },

    // Folders and stacks of slices.
    /// A folder or glob with both DICOM files and PNG/TIFF slices.
    #[error(
        "holds both DICOM files ({}) and image slices ({}): one kind per folder",
        .dicom.display(),
        .slice.display()
    )]
    MixedFolder {
        /// The first DICOM file.
        dicom: PathBuf,
        /// The first PNG/TIFF slice.
        slice: PathBuf,
    },
    /// A folder without (visible) files.
    #[error("folder is empty")]
    EmptyFolder,
    /// A glob that matches no file.
    #[error("no file matches this pattern")]
    NoMatch,
    /// A folder or glob without slices or DICOM files.
    #[error("no .png, .tif or .tiff slices (and no .dcm series) found")]
    NoSlices,
    /// Slice files that hold no slice.
    #[error("no slices")]
    EmptyStack,
    /// A slice whose size is not the first slice's.
    #[error(
        "{what} is {width}x{height} but the first slice is {first_width}x{first_height}: all slices of a stack must have the same size"
    )]
    SliceSize {
        /// `this slice` or `page <n>`.
        what: String,
        /// Its width.
        width: usize,
        /// Its height.
        height: usize,
        /// The first slice's width.
        first_width: usize,
        /// The first slice's height.
        first_height: usize,
    },
    /// A slice whose bit depth is not the first slice's.
    #[error(
        "{what} is {bits}-bit but the first slice is {first_bits}-bit: all slices of a stack must have the same bit depth"
    )]
    SliceDepth {
        /// `this slice` or `page <n>`.
        what: String,
        /// Its bit depth.
        bits: u8,
        /// The first slice's bit depth.
        first_bits: u8,
    },

    // PNG and TIFF.
    /// An image of width or height 0.
    #[error("image has no pixels")]
    EmptyImage,
    /// A TIFF page in colour.
    #[error("page {page} is {colour}; only grey-level TIFF images are supported")]
    TiffColour {
        /// The page (from 0).
        page: usize,
        /// The TIFF colour type.
        colour: String,
    },
    /// A TIFF page whose samples are of a type not read.
    #[error("page {page}: unsupported sample type{detail}")]
    TiffSampleType {
        /// The page (from 0).
        page: usize,
        /// What the page declares (` (4-bit grey)`), or empty.
        detail: String,
    },
    /// A TIFF page whose decoded samples are not one per pixel.
    #[error("page {page}: {samples} samples decoded for {width}x{height} pixels")]
    TiffSampleCount {
        /// The page (from 0).
        page: usize,
        /// Samples decoded.
        samples: usize,
        /// Its width.
        width: usize,
        /// Its height.
        height: usize,
    },
    /// A volume of several slices written as PNG.
    #[error("PNG holds one slice, but the volume has {slices} slices (write .vti or .nii.gz)")]
    PngSlices {
        /// The volume's number of slices.
        slices: usize,
    },
    /// The PNG encoder failed (a failure at run time).
    #[error("{}: PNG encoding failed: {message}", .path.display())]
    PngEncoding {
        /// The file being written.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },

    // NIfTI.
    /// A header whose `sizeof_hdr` is neither 348 (NIfTI-1) nor 540 (NIfTI-2), in either byte
    /// order.
    #[error("sizeof_hdr is {found}, expected 348 (NIfTI-1)")]
    NiftiHeaderSize {
        /// The field as read little-endian.
        found: i64,
    },
    /// A NIfTI-2 file (`sizeof_hdr` 540).
    #[error("is NIfTI-2 (sizeof_hdr 540), which is not read: convert it to NIfTI-1 (e.g. nibabel, `fslchfiletype NIFTI_GZ`)")]
    Nifti2,
    /// A single-file header whose magic is not `n+1`.
    #[error("magic {found:?} is not \"n+1\" (a single-file .nii)")]
    NiftiMagic {
        /// The magic bytes, as text.
        found: String,
    },
    /// A `vox_offset` that is not a byte offset inside the file, after the header.
    #[error("vox_offset {value} is {problem}")]
    NiftiVoxOffset {
        /// The field.
        value: f64,
        /// What is wrong (`beyond the file's 1000 bytes`).
        problem: String,
    },
    /// A header extension that runs past `vox_offset`.
    #[error("header extension at byte {at} declares {size} bytes, past vox_offset {vox_offset}")]
    NiftiExtension {
        /// Where it starts.
        at: usize,
        /// Its `esize`.
        size: i64,
        /// The header's `vox_offset`.
        vox_offset: usize,
    },
    /// A `bitpix` that is not the size of the data type.
    #[error("bitpix {bitpix} does not match datatype {datatype} ({bits} bits)")]
    NiftiBitpix {
        /// The field.
        bitpix: i16,
        /// The header's datatype name.
        datatype: String,
        /// The bits of that type.
        bits: usize,
    },
    /// A header whose `dim[0]` is not 1 to 7.
    #[error("bad dim[0] = {dim0}")]
    NiftiRank {
        /// The header's `dim[0]`.
        dim0: i64,
    },
    /// An image with a fourth (or higher) dimension.
    #[error("has {ndim} dimensions ({dims:?}); only 2D and 3D images are supported")]
    NiftiDimensions {
        /// The header's `dim[0]`.
        ndim: usize,
        /// `dim[1..=ndim]`.
        dims: Vec<i64>,
    },
    /// An image with a dimension of size 0.
    #[error("image has no voxels")]
    NoVoxels,
    /// An affine with a voxel axis of zero or non-finite length.
    #[error("voxel axis {axis} has zero or non-finite length in the header's affine")]
    AffineAxis {
        /// The grid axis.
        axis: usize,
    },
    /// An affine whose axes are (nearly) dependent.
    #[error("the header's affine is singular")]
    AffineSingular,
    /// Voxels of a type that is not grey levels.
    #[error("voxel type {name} is not supported (grey-level images only)")]
    VoxelType {
        /// The NIfTI data type.
        name: String,
    },
    /// Fewer voxels than the header announces.
    #[error("holds {found} voxels after vox_offset, header says {expected}")]
    VoxelCount {
        /// Voxels in the file.
        found: usize,
        /// Voxels the header announces.
        expected: usize,
    },
    /// A volume too large for a NIfTI-1 header.
    #[error("NIfTI-1 cannot hold a dimension above {max}")]
    NiftiTooLarge {
        /// The largest dimension NIfTI-1 holds.
        max: i16,
    },

    // DICOM.
    /// A required element is absent.
    #[error("no {name} {tag}")]
    MissingElement {
        /// The element's keyword.
        name: String,
        /// Its tag, `(gggg,eeee)`.
        tag: String,
    },
    /// More than one sample per pixel (colour).
    #[error("{samples} samples per pixel: only grey-level images are supported")]
    SamplesPerPixel {
        /// `SamplesPerPixel`.
        samples: i64,
    },
    /// An element whose declared length runs past the end of the file.
    #[error("element ({group:04X},{element:04X}) at byte {at} declares {length} bytes, but the file ends at byte {file_len}")]
    DicomLength {
        /// The tag's group.
        group: u16,
        /// The tag's element.
        element: u16,
        /// Where its value starts.
        at: usize,
        /// The declared length.
        length: u64,
        /// The file's size.
        file_len: usize,
    },
    /// An element of a fixed-size VR whose length is no multiple of that size (PS3.5 6.2): the
    /// parser would read past its value into the next header.
    #[error("element ({group:04X},{element:04X}) at byte {at} has VR {vr} of {size}-byte values but declares {length} bytes")]
    DicomValueSize {
        /// The tag's group.
        group: u16,
        /// The tag's element.
        element: u16,
        /// Where its value starts.
        at: usize,
        /// The VR as written.
        vr: String,
        /// The size of one value of that VR.
        size: u32,
        /// The declared length.
        length: u32,
    },
    /// Several frames in one file.
    #[error("multi-frame file ({frames} frames): only one slice per file is supported")]
    MultiFrame {
        /// `NumberOfFrames`.
        frames: i64,
    },
    /// A slice without pixels.
    #[error("image has no pixels ({cols}x{rows})")]
    NoPixels {
        /// `Columns`.
        cols: i64,
        /// `Rows`.
        rows: i64,
    },
    /// A sample width not read.
    #[error("BitsAllocated {bits} is not supported (8, 16 or 32)")]
    BitsAllocated {
        /// `BitsAllocated`.
        bits: i64,
    },
    /// Stored bits that do not fit the allocated ones.
    #[error("inconsistent BitsAllocated {bits}, BitsStored {stored}, HighBit {high}")]
    BitLayout {
        /// `BitsAllocated`.
        bits: i64,
        /// `BitsStored`.
        stored: i64,
        /// `HighBit`.
        high: i64,
    },
    /// Position, orientation or pixel spacing with the wrong number of values.
    #[error(
        "ImagePositionPatient, ImageOrientationPatient and PixelSpacing need 3, 6 and 2 values, not {position}, {orientation} and {spacing}"
    )]
    PlacementCounts {
        /// Values of `ImagePositionPatient`.
        position: usize,
        /// Values of `ImageOrientationPatient`.
        orientation: usize,
        /// Values of `PixelSpacing`.
        spacing: usize,
    },
    /// A pixel spacing that is not positive.
    #[error("PixelSpacing {spacing:?} is not positive")]
    PixelSpacing {
        /// `PixelSpacing` (row spacing first).
        spacing: [f64; 2],
    },
    /// Direction cosines that are not two orthonormal directions.
    #[error("ImageOrientationPatient {cosines:?} is not two orthonormal directions")]
    Orientation {
        /// `ImageOrientationPatient`.
        cosines: [f64; 6],
    },
    /// A rescale that loses the values.
    #[error("RescaleSlope {slope} / RescaleIntercept {intercept} are unusable")]
    Rescale {
        /// `RescaleSlope`.
        slope: f64,
        /// `RescaleIntercept`.
        intercept: f64,
    },
    /// No pixel data element.
    #[error("no PixelData (7FE0,0010): not an image")]
    NoPixelData,
    /// Compressed (encapsulated) pixel data.
    #[error(
        "pixel data is compressed (transfer syntax {syntax}); only uncompressed DICOM is read: decompress it first (e.g. `gdcmconv --raw` or `dcmdjpeg`)"
    )]
    Compressed {
        /// The transfer syntax UID.
        syntax: String,
    },
    /// Less pixel data than rows x columns samples.
    #[error("PixelData holds {bytes} bytes, Rows x Columns x BitsAllocated / 8 = {needed}")]
    PixelDataShort {
        /// Bytes of pixel data.
        bytes: usize,
        /// Bytes needed.
        needed: usize,
    },
    /// A series without files.
    #[error("no DICOM (.dcm) files")]
    NoDicomFiles,
    /// A slice of another series than the first file's.
    #[error(
        "belongs to series '{series}' but {} to series '{first_series}': one series per folder",
        .first.display()
    )]
    OtherSeries {
        /// This slice's `SeriesInstanceUID`.
        series: String,
        /// The first file.
        first: PathBuf,
        /// Its `SeriesInstanceUID`.
        first_series: String,
    },
    /// A slice of another size than the first file's.
    #[error(
        "is {cols}x{rows} but {} is {first_cols}x{first_rows} (columns x rows)",
        .first.display()
    )]
    OtherSize {
        /// This slice's columns.
        cols: usize,
        /// This slice's rows.
        rows: usize,
        /// The first file.
        first: PathBuf,
        /// Its columns.
        first_cols: usize,
        /// Its rows.
        first_rows: usize,
    },
    /// A slice of another pixel spacing than the first file's.
    #[error(
        "has pixel spacing {spacing:?} but {} has {first_spacing:?} (dx, dy)",
        .first.display()
    )]
    OtherPixelSpacing {
        /// This slice's `[dx, dy]`.
        spacing: [f64; 2],
        /// The first file.
        first: PathBuf,
        /// Its `[dx, dy]`.
        first_spacing: [f64; 2],
    },
    /// A slice of another orientation than the first file's.
    #[error("has another slice orientation than {}", .first.display())]
    OtherOrientation {
        /// The first file.
        first: PathBuf,
    },
    /// Two slices at one position.
    #[error("has the same position as {}", .other.display())]
    SamePosition {
        /// The other slice's file.
        other: PathBuf,
    },
    /// A gap between slices unlike the usual one.
    #[error(
        "is {gap:.4} mm from the previous slice ({}) but the usual slice spacing is {typical:.4} mm: uneven spacing (missing or extra slice?)",
        .previous.display()
    )]
    UnevenSpacing {
        /// The gap to the previous slice (mm).
        gap: f64,
        /// The previous slice's file.
        previous: PathBuf,
        /// The usual gap (mm).
        typical: f64,
    },
    /// A slice off the normal through the first one.
    #[error(
        "lies {off:.4} mm off the slice normal through {}: sheared (tilted-gantry) series are not supported",
        .first.display()
    )]
    Sheared {
        /// The distance off the normal (mm).
        off: f64,
        /// The first slice's file.
        first: PathBuf,
    },

    // VTK image data.
    /// A required `ImageData` attribute is absent.
    #[error("ImageData has no {key} attribute")]
    VtiAttributeMissing {
        /// The attribute.
        key: String,
    },
    /// An attribute that is not a list of numbers.
    #[error("{key}=\"{text}\" is not a list of numbers")]
    VtiAttributeNotNumbers {
        /// The attribute.
        key: String,
        /// Its text.
        text: String,
    },
    /// An attribute with another number of values, or non-finite ones.
    #[error("{key}=\"{text}\": expected {count} finite numbers")]
    VtiAttributeCount {
        /// The attribute.
        key: String,
        /// Its text.
        text: String,
        /// The number of values expected.
        count: usize,
    },
    /// A VTK XML file that is not image data.
    #[error("a VTK XML file of type '{kind}', expected ImageData")]
    NotImageData {
        /// Its `type`.
        kind: String,
    },
    /// An extent that is not an index range.
    #[error("{key} {extent:?} is not an index range")]
    VtiExtent {
        /// `Extent` or `WholeExtent`.
        key: String,
        /// Its values.
        extent: [f64; 6],
    },
    /// A spacing that is not positive.
    #[error("Spacing {spacing:?} must be positive")]
    VtiSpacing {
        /// The `Spacing` attribute.
        spacing: [f64; 3],
    },
    /// No scalar point array.
    #[error("no scalar point array (PointData) to read")]
    VtiNoScalars,
    /// The active scalars have several components.
    #[error("point array '{name}' has {components} components, expected 1")]
    VtiComponents {
        /// The array.
        name: String,
        /// Its components.
        components: usize,
    },
    /// A point array of another length than the extent's voxels.
    #[error(
        "point array '{name}' has {len} values, the extent {}x{}x{} needs {expected}",
        .dims[0], .dims[1], .dims[2]
    )]
    VtiValues {
        /// The array.
        name: String,
        /// Its values.
        len: usize,
        /// The extent's size.
        dims: [usize; 3],
        /// Values needed.
        expected: usize,
    },
    /// An array to write whose length is not components x voxels.
    #[error("array '{name}' has {len} values, expected {components} x {voxels}")]
    VtiArrayLength {
        /// The array.
        name: String,
        /// Its values.
        len: usize,
        /// Its components.
        components: usize,
        /// The grid's voxels.
        voxels: usize,
    },

    // Polyline CSV.
    /// The first line is not the header.
    #[error("line {line}: expected the header 'loop,x,y', found '{found}'")]
    CsvHeader {
        /// Line number (from 1).
        line: usize,
        /// The line.
        found: String,
    },
    /// A row without three fields.
    #[error("line {line}: expected 3 fields (loop,x,y), found {found}")]
    CsvFields {
        /// Line number (from 1).
        line: usize,
        /// Its fields.
        found: usize,
    },
    /// A loop label that is not an integer.
    #[error("line {line}: loop label '{label}' is not an integer")]
    CsvLabel {
        /// Line number (from 1).
        line: usize,
        /// The label.
        label: String,
    },
    /// A coordinate that is not a finite number.
    #[error("line {line}: '{text}' is not a finite number")]
    CsvNumber {
        /// Line number (from 1).
        line: usize,
        /// The field.
        text: String,
    },
    /// The rows of a loop are not together.
    #[error("line {line}: the rows of loop {label} are not consecutive")]
    CsvLoopSplit {
        /// Line number (from 1).
        line: usize,
        /// The loop.
        label: i64,
    },
    /// No header.
    #[error("empty file: expected the header 'loop,x,y'")]
    CsvEmpty,
    /// A header but no rows.
    #[error("no boundary points")]
    CsvNoPoints,
    /// A loop of fewer than 3 points.
    #[error("loop {label} has {points} points (at least 3 needed)")]
    CsvShortLoop {
        /// The loop.
        label: i64,
        /// Its points.
        points: usize,
    },
    /// A surface to write as loops that is not closed loops.
    #[error("the surface is not made of closed loops")]
    NotLoops,

    // Point tables.
    /// No header.
    #[error("empty file (expected a header id,x,y[,z])")]
    TableEmpty,
    /// A header that is not `id,x,y[,z]`.
    #[error("the header must be id,x,y or id,x,y,z, found '{found}'")]
    TableHeader {
        /// The header line.
        found: String,
    },
    /// A row with another number of fields than the header.
    #[error("line {line}: {found} fields, expected {expected}")]
    TableFields {
        /// Line number (from 1).
        line: usize,
        /// Its fields.
        found: usize,
        /// The header's fields.
        expected: usize,
    },
    /// A vertex index that is not one.
    #[error("line {line}: '{text}' is not a vertex index")]
    TableIndex {
        /// Line number (from 1).
        line: usize,
        /// The field.
        text: String,
    },
    /// A coordinate that is not a number.
    #[error("line {line}: '{text}' is not a number")]
    TableNumber {
        /// Line number (from 1).
        line: usize,
        /// The field.
        text: String,
    },
    /// A header but no rows.
    #[error("no rows after the header")]
    TableNoRows,
}

impl FormatError {
    /// 2 when the input is at fault, 1 for a limit or a failure at run time.
    pub fn exit_code(&self) -> i32 {
        match self {
            FormatError::PngEncoding { .. } => 1,
            _ => 2,
        }
    }

    /// This cause found in (or about) the file `path`: `<path>: <cause>`, the cause kept typed.
    pub fn in_file(self, path: impl AsRef<Path>) -> Error {
        Error::from(self).in_file(path)
    }
}
