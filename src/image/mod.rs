//! Images and volumes (steps 1-4 of Algorithm 1): [`Volume`], denoising ([`mean_filter`],
//! [`median_filter`]), segmentation ([`threshold`], [`otsu`], [`components`],
//! [`segment_ventricles`], [`brain_mask`], [`mask_measure`]), registration ([`register`],
//! [`resample`]), distance transforms and the [`phantom`] series. Reading and writing image
//! files is [`crate::io`]'s ([`crate::io::read_volume`], [`crate::io::write_volume`], ...).

mod error;
pub use error::ImageError;

mod distance;
mod filter;
mod phantom;
mod register;
mod segment;
mod volume;

pub use distance::{distance_transform_edt, signed_distance_values};
pub use filter::{mean_filter, median_filter};
pub use phantom::{phantom, synthetic_head, Noise, PhantomParams, PhantomScan};
pub use register::{
    downsample, register, resample, RegisterParams, Registration, Transform, TransformKind,
};
pub use segment::{
    brain_mask, close, components, confine, denoised, dilate, erode, fill_holes, largest_component,
    mask_measure, otsu, seeded_candidate, segment_filtered, segment_ventricles,
    segment_ventricles_split, select_largest_inner, select_seeded, split_by_seeds, threshold,
    Components, Confined, Confinement, Connectivity, Joined, Leak, LeakTest, SeedParts,
    SegmentParams, Segmentation, Side, Split, NECK_RATIO,
};
pub use volume::Volume;
