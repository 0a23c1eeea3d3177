//! Images and volumes (steps 1-4 of Algorithm 1): [`Volume`], readers and writers
//! ([`read_volume`], [`write_volume`], [`write_mask`]), denoising ([`mean_filter`],
//! [`median_filter`]) and segmentation ([`threshold`], [`otsu`], [`components`],
//! [`segment_ventricles`], [`brain_mask`], [`mask_measure`]).

mod error;
pub use error::ImageError;

mod dicom;
mod distance;
mod filter;
mod io;
mod phantom;
mod register;
mod segment;
mod volume;

pub use dicom::read_dicom_series;
pub use distance::{distance_transform_edt, signed_distance_values};
pub use filter::{mean_filter, median_filter};
pub use io::{
    natural_cmp, read_volume, write_mask, write_mask_png, write_nifti, write_png, write_volume,
    write_vti, write_vti_arrays, ReadOptions, VtiArray,
};
pub use phantom::{phantom, Noise, PhantomParams, PhantomScan};
pub use register::{
    downsample, register, resample, RegisterParams, Registration, Transform, TransformKind,
};
pub use segment::{
    brain_mask, close, components, dilate, erode, fill_holes, largest_component, mask_measure,
    otsu, segment_ventricles, select_largest_inner, select_seeded, threshold, Components,
    Connectivity, SegmentParams, Side,
};
pub use volume::Volume;
