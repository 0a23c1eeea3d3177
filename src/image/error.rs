//! The typed causes of this stage's errors: each variant carries the numbers of the failure,
//! its message is derived from them, and [`ImageError::exit_code`] says whose fault it is.

use super::Side;

/// Why an image cannot be filtered, segmented, registered or made into a phantom.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImageError {
    /// A filter window of size 0.
    #[error("filter size k must be at least 1")]
    FilterSize,
    /// A filter window larger than the image along every axis.
    #[error("filter size k = {k} is larger than the image ({}x{}x{} voxels)", .dims[0], .dims[1], .dims[2])]
    FilterTooLarge {
        /// The window size.
        k: usize,
        /// The grid size.
        dims: [usize; 3],
    },
    /// A median filter whose work (window values gathered over all voxels) is above the limit.
    #[error("a {k}-wide median on {voxels} voxels gathers {values} values, above the limit of {limit}: use a smaller k or the mean filter")]
    FilterWork {
        /// The window size.
        k: usize,
        /// Voxels filtered.
        voxels: usize,
        /// Values gathered (saturated).
        values: u128,
        /// The limit.
        limit: u128,
    },
    /// A volume whose values are not one per voxel.
    #[error("the volume has {len} values for {}x{}x{} voxels", .dims[0], .dims[1], .dims[2])]
    DataLength {
        /// Values held.
        len: usize,
        /// The grid size.
        dims: [usize; 3],
    },
    /// A neighbour count that does not fit the dimension.
    #[error("connectivity {n} is not valid in {}: use {}", dim_name(*.is_2d), valid_counts(*.is_2d))]
    Connectivity {
        /// The neighbour count asked for.
        n: usize,
        /// Whether the image is 2D.
        is_2d: bool,
    },
    /// A threshold outside the image's intensity range.
    #[error("threshold {t} is outside the intensity range [{lo}, {hi}] of the image")]
    ThresholdOutOfRange {
        /// The threshold.
        t: f64,
        /// The smallest finite value.
        lo: f64,
        /// The largest finite value.
        hi: f64,
    },
    /// A threshold whose mask is empty or the whole image.
    #[error(
        "threshold {t} ({side:?}) gives {} segmentation: the mask must be neither empty nor the whole image",
        if *.empty { "an empty" } else { "an all-foreground" }
    )]
    ThresholdMask {
        /// The threshold.
        t: f64,
        /// Which side is inside.
        side: Side,
        /// Empty (true) or the whole image (false).
        empty: bool,
    },
    /// An image without a finite value.
    #[error("image has no finite values")]
    NoFiniteValues,
    /// A constant image, which has no Otsu threshold.
    #[error("image is constant ({value}): Otsu's threshold is undefined")]
    ConstantImage {
        /// Its value.
        value: f64,
    },
    /// A seed voxel outside the grid.
    #[error(
        "seed {},{},{} is outside the image ({}x{}x{} voxels)",
        .seed[0], .seed[1], .seed[2], .dims[0], .dims[1], .dims[2]
    )]
    SeedOutside {
        /// The seed `(i, j, k)`.
        seed: [usize; 3],
        /// The grid size.
        dims: [usize; 3],
    },
    /// A seed voxel outside the thresholded mask.
    #[error(
        "seed {},{},{} is not inside the segmented region (check the threshold and --above)",
        .seed[0], .seed[1], .seed[2]
    )]
    SeedNotInside {
        /// The seed `(i, j, k)`.
        seed: [usize; 3],
    },
    /// A seeded component that reaches the image border: the ventricles leak into the air or
    /// the crop cuts them (the mesh of the domain needs tissue around them).
    #[error(
        "seed {},{},{}: its component reaches the image border (check the threshold; in a crop, \
         the ventricles must lie inside the image)",
        .seed[0], .seed[1], .seed[2]
    )]
    SeedTouchesBorder {
        /// The seed `(i, j, k)`.
        seed: [usize; 3],
    },
    /// No component stays off the image border.
    #[error(
        "every one of the {components} segmented components touches the image border: give --seed or check the threshold"
    )]
    AllTouchBorder {
        /// The number of components.
        components: usize,
    },
    /// A mask without an inside voxel.
    #[error("the mask is empty")]
    EmptyMask,
    /// A 2D image and a 3D volume given to register.
    #[error("cannot register a 2D image with a 3D volume")]
    RegisterDimensions,
    /// The registration moved the images apart (a failure at run time).
    #[error("registration lost all overlap between the images")]
    LostOverlap,
    /// A phantom mask on another grid than the image.
    #[error(
        "the {what} is {}x{}x{} but the image is {}x{}x{}",
        .dims[0], .dims[1], .dims[2], .image_dims[0], .image_dims[1], .image_dims[2]
    )]
    PhantomMaskSize {
        /// `ventricle mask` or `brain mask`.
        what: String,
        /// The mask's grid size.
        dims: [usize; 3],
        /// The image's grid size.
        image_dims: [usize; 3],
    },
    /// A phantom mask that is empty or the whole image.
    #[error("the {what} is {}", if *.empty { "empty" } else { "the whole image" })]
    PhantomMaskCoverage {
        /// `ventricle mask` or `brain mask`.
        what: String,
        /// Empty (true) or the whole image (false).
        empty: bool,
    },
    /// Fewer than 3 phantom times.
    #[error("a phantom needs at least 3 times, got {times}")]
    PhantomTimes {
        /// The times asked for.
        times: usize,
    },
    /// A non-finite or negative enlargement, or a non-finite growth.
    #[error("enlargement and brain growth must be finite, enlargement >= 0")]
    PhantomGrowth,
    /// A shunt point outside the grid.
    #[error("shunt point {shunt:?} is outside the image")]
    ShuntOutside {
        /// The shunt voxel.
        shunt: [usize; 3],
    },
    /// A phantom event point (collapse, septum) that cannot be used.
    #[error("{what} point {point:?} is {problem}")]
    PhantomPoint {
        /// `collapse` or `septum`.
        what: String,
        /// The voxel given.
        point: [usize; 3],
        /// What is wrong with it.
        problem: String,
    },
    /// A partial-volume sub-sampling of 0 or a negative or non-finite shrink or septum radius.
    #[error("{0}")]
    PhantomSetting(String),
}

fn dim_name(is_2d: bool) -> &'static str {
    if is_2d {
        "2D"
    } else {
        "3D"
    }
}

fn valid_counts(is_2d: bool) -> &'static str {
    if is_2d {
        "4 or 8"
    } else {
        "6 or 26"
    }
}

impl ImageError {
    /// 2 when the input is at fault, 1 for a limit or a failure at run time.
    pub fn exit_code(&self) -> i32 {
        match self {
            ImageError::LostOverlap => 1,
            _ => 2,
        }
    }
}
