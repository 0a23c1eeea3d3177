//! PNG and TIFF images: grey slices read with the screen geometry of the module notes of
//! [`read_volume`](super::read_volume) (one PNG, every page of a TIFF, or a stack of slice
//! files), and 2D volumes and masks written as grey PNG.

use std::io::BufReader;
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Vector3};

use super::volume::{extension, is_slice_name};
use super::{write_atomic, FormatError, VolumeReadOptions};
use crate::image::Volume;
use crate::{budget, Error, Result};

/// A volume from slices stored with rows downward (PNG, TIFF): see the module notes.
fn screen_volume(dims: [usize; 3], data: Vec<f32>, opts: &VolumeReadOptions) -> Volume {
    let spacing = opts.spacing.unwrap_or([1.0; 3]);
    Volume {
        dims,
        spacing,
        origin: [0.0, (dims[1] as f64 - 1.0) * spacing[1], 0.0],
        direction: Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0)),
        data,
    }
}

/// One grey slice as read from a PNG or TIFF page.
struct Slice {
    width: usize,
    height: usize,
    bit_depth: u8,
    data: Vec<f32>,
}

/// A `.png` (one slice) or a `.tif`/`.tiff` (every page, as a stack) as a volume.
pub(super) fn read_image(path: &Path, opts: &VolumeReadOptions) -> Result<Volume> {
    let slices = read_slices(path)?;
    let (w, h, n) = (slices[0].width, slices[0].height, slices.len());
    let data = slices.into_iter().flat_map(|s| s.data).collect();
    Ok(screen_volume([w, h, n], data, opts))
}

/// Every page of a PNG (one) or TIFF (one or more) file.
fn read_slices(path: &Path) -> Result<Vec<Slice>> {
    let slices = match extension(path).as_str() {
        "png" => vec![read_png(path)?],
        _ => read_tiff(path)?,
    };
    if slices[0].width == 0 || slices[0].height == 0 {
        return Err(FormatError::EmptyImage.in_file(path));
    }
    Ok(slices)
}

/// A PNG as one grey slice: grey images as they are, colour ones through their luma.
fn read_png(path: &Path) -> Result<Slice> {
    use image::DynamicImage as D;
    let (file, _) = super::input::open_input(path)?;
    let reader = image::ImageReader::new(BufReader::new(file));
    let img = reader
        .with_guessed_format()
        .map_err(|e| super::input::unreadable(path, &e))?
        .decode()
        .map_err(|e| Error::bad_file(path, format!("not a readable PNG image: {e}")))?;
    let (width, height) = (img.width() as usize, img.height() as usize);
    // Grey images are taken as they are; colour ones through their luma (what a viewer shows).
    let (bit_depth, data): (u8, Vec<f32>) = match img {
        D::ImageLuma8(b) => (8, b.into_raw().into_iter().map(f32::from).collect()),
        D::ImageLuma16(b) => (16, b.into_raw().into_iter().map(f32::from).collect()),
        D::ImageLumaA8(_) | D::ImageRgb8(_) | D::ImageRgba8(_) => (
            8,
            img.to_luma8()
                .into_raw()
                .into_iter()
                .map(f32::from)
                .collect(),
        ),
        _ => (
            16,
            img.to_luma16()
                .into_raw()
                .into_iter()
                .map(f32::from)
                .collect(),
        ),
    };
    Ok(Slice {
        width,
        height,
        bit_depth,
        data,
    })
}

/// Every page of a grey TIFF.
fn read_tiff(path: &Path) -> Result<Vec<Slice>> {
    use tiff::decoder::Decoder;
    let bad = |e: tiff::TiffError| Error::bad_file(path, format!("not a readable TIFF image: {e}"));
    let (file, _) = super::input::open_input(path)?;
    let mut dec = Decoder::new(BufReader::new(file)).map_err(bad)?;
    let mut slices = Vec::new();
    loop {
        let page = slices.len();
        let (w, h) = dec.dimensions().map_err(bad)?;
        let color = dec.colortype().map_err(bad)?;
        if !matches!(color, tiff::ColorType::Gray(_)) {
            return Err(FormatError::TiffColour {
                page,
                colour: format!("{color:?}"),
            }
            .in_file(path));
        }
        let bits = match color {
            tiff::ColorType::Gray(b) => b,
            _ => 0,
        };
        let (w, h) = (w as usize, h as usize);
        let d = [w as u64, h as u64];
        budget::check_dims(&format!("{}: page {page}", path.display()), &d, 8)?;
        let data = page_values(path, page, bits, dec.read_image().map_err(bad)?, [w, h])?;
        let s = Slice {
            width: w,
            height: h,
            bit_depth: bits,
            data,
        };
        if let Some(first) = slices.first() {
            check_same(path, &format!("page {page}"), first, &s)?;
        }
        slices.push(s);
        if !dec.more_images() {
            break;
        }
        dec.next_image().map_err(bad)?;
    }
    Ok(slices)
}

/// The grey values of one decoded page of `bits`-bit samples: 1-bit pages unpacked (rows
/// padded to whole bytes, first pixel in the high bit, values 0 and 1), 8 to 64-bit ones as
/// they are; other depths are refused, and so is a page that does not decode to one sample
/// per pixel.
fn page_values(
    path: &Path,
    page: usize,
    bits: u8,
    decoded: tiff::decoder::DecodingResult,
    [w, h]: [usize; 2],
) -> Result<Vec<f32>> {
    use tiff::decoder::DecodingResult as R;
    let refuse = || {
        FormatError::TiffSampleType {
            page,
            detail: format!(" ({bits}-bit grey)"),
        }
        .in_file(path)
    };
    let data: Vec<f32> = match (bits, decoded) {
        (1, R::U8(v)) => unpack_bits(&v, w, h).ok_or_else(|| {
            FormatError::TiffSampleCount {
                page,
                samples: v.len() * 8,
                width: w,
                height: h,
            }
            .in_file(path)
        })?,
        (8, R::U8(v)) => v.into_iter().map(f32::from).collect(),
        (8, R::I8(v)) => v.into_iter().map(f32::from).collect(),
        (16, R::U16(v)) => v.into_iter().map(f32::from).collect(),
        (16, R::I16(v)) => v.into_iter().map(f32::from).collect(),
        (32, R::U32(v)) => v.into_iter().map(|x| x as f32).collect(),
        (32, R::I32(v)) => v.into_iter().map(|x| x as f32).collect(),
        (32, R::F32(v)) => v,
        (64, R::F64(v)) => v.into_iter().map(|x| x as f32).collect(),
        _ => return Err(refuse()),
    };
    if data.len() != w * h {
        return Err(FormatError::TiffSampleCount {
            page,
            samples: data.len(),
            width: w,
            height: h,
        }
        .in_file(path));
    }
    Ok(data)
}

/// 1-bit rows (each padded to a whole byte, high bit first) as values 0 and 1; `None` when
/// `packed` is too short.
fn unpack_bits(packed: &[u8], w: usize, h: usize) -> Option<Vec<f32>> {
    let row = w.div_ceil(8);
    if packed.len() < row * h {
        return None;
    }
    let mut out = Vec::with_capacity(w * h);
    for r in packed.chunks_exact(row).take(h) {
        out.extend((0..w).map(|i| f32::from((r[i / 8] >> (7 - i % 8)) & 1)));
    }
    Some(out)
}

/// Every slice of a stack must have the first one's size and bit depth.
fn check_same(path: &Path, what: &str, first: &Slice, s: &Slice) -> Result<()> {
    if (s.width, s.height) != (first.width, first.height) {
        return Err(FormatError::SliceSize {
            what: what.to_string(),
            width: s.width,
            height: s.height,
            first_width: first.width,
            first_height: first.height,
        }
        .in_file(path));
    }
    if s.bit_depth != first.bit_depth {
        return Err(FormatError::SliceDepth {
            what: what.to_string(),
            bits: s.bit_depth,
            first_bits: first.bit_depth,
        }
        .in_file(path));
    }
    Ok(())
}

/// Reads PNG/TIFF slices (in the given order) as one volume.
pub(super) fn read_stack(
    source: &Path,
    files: &[PathBuf],
    opts: &VolumeReadOptions,
) -> Result<Volume> {
    let files: Vec<&PathBuf> = files.iter().filter(|f| is_slice_name(f)).collect();
    if files.is_empty() {
        return Err(FormatError::NoSlices.in_file(source));
    }
    let mut first: Option<Slice> = None;
    let mut data = Vec::new();
    let mut n = 0;
    for f in files {
        for s in read_slices(f)? {
            data.extend_from_slice(&s.data);
            n += 1;
            match &first {
                Some(fs) => check_same(f, "this slice", fs, &s)?,
                None => {
                    first = Some(Slice {
                        data: Vec::new(),
                        ..s
                    })
                }
            }
        }
    }
    let first = first.ok_or_else(|| FormatError::EmptyStack.in_file(source))?;
    Ok(screen_volume([first.width, first.height, n], data, opts))
}

/// Writes a 2D volume as a grey PNG, rows in stored order (the reader's inverse): 8-bit if every
/// value rounds into 0..=255, else 16-bit (values rounded and clamped to 0..=65535).
pub fn write_png(path: &Path, vol: &Volume) -> Result<()> {
    if !vol.is_2d() {
        return Err(FormatError::PngSlices {
            slices: vol.dims[2],
        }
        .in_file(path));
    }
    let (w, h) = (vol.dims[0] as u32, vol.dims[1] as u32);
    let eight = vol.data.iter().all(|&v| (-0.5..255.5).contains(&v));
    let mut bytes = Vec::new();
    {
        let enc = image::codecs::png::PngEncoder::new(&mut bytes);
        use image::ImageEncoder as _;
        let res = if eight {
            let buf: Vec<u8> = vol.data.iter().map(|&v| v.round() as u8).collect();
            enc.write_image(&buf, w, h, image::ExtendedColorType::L8)
        } else {
            let buf: Vec<u8> = vol
                .data
                .iter()
                // The encoder takes 16-bit samples in native byte order.
                .flat_map(|&v| (v.round().clamp(0.0, 65535.0) as u16).to_ne_bytes())
                .collect();
            enc.write_image(&buf, w, h, image::ExtendedColorType::L16)
        };
        res.map_err(|e| FormatError::PngEncoding {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    }
    write_atomic(path, |f| f.write_all(&bytes))
}

/// Writes a mask (values > 0 are inside) as an 8-bit PNG, 255 inside and 0 outside, so it shows
/// white on black as in the paper's figures.
pub fn write_mask_png(path: &Path, mask: &Volume) -> Result<()> {
    let shown = mask.with_data(
        mask.data
            .iter()
            .map(|&v| if v > 0.0 { 255.0 } else { 0.0 })
            .collect(),
    );
    write_png(path, &shown)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::read_volume;

    fn ramp(dims: [usize; 3], scale: f32) -> Volume {
        let mut v = Volume::filled(dims, 0.0);
        for (n, x) in v.data.iter_mut().enumerate() {
            *x = ((n * 37) % 251) as f32 * scale;
        }
        v
    }

    #[test]
    fn png_round_trip_8_and_16_bit_with_screen_geometry() {
        let dir = tempfile::tempdir().unwrap();
        for scale in [1.0f32, 250.0] {
            let v = ramp([7, 5, 1], scale);
            let p = dir.path().join(format!("a{scale}.png"));
            write_png(&p, &v).unwrap();
            let opts = VolumeReadOptions {
                spacing: Some([0.5, 2.0, 1.0]),
            };
            let r = read_volume(&p, &opts).unwrap();
            assert_eq!(r.dims, v.dims);
            assert_eq!(r.data, v.data);
            // Bottom-left pixel (row ny-1) at the world origin, y upward.
            let bl = r.world([0.0, 4.0, 0.0]);
            assert!(bl.norm() < 1e-12);
            let tl = r.world([0.0, 0.0, 0.0]);
            assert!((tl.y - 8.0).abs() < 1e-12);
        }
    }

    #[test]
    fn multipage_tiff_and_folder_stack() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("stack.tif");
        {
            let f = std::fs::File::create(&p).unwrap();
            let mut enc = tiff::encoder::TiffEncoder::new(f).unwrap();
            for k in 0..3u16 {
                let page: Vec<u16> = (0..12).map(|n| n * 100 + k).collect();
                enc.write_image::<tiff::encoder::colortype::Gray16>(4, 3, &page)
                    .unwrap();
            }
        }
        let v = read_volume(&p, &VolumeReadOptions::default()).unwrap();
        assert_eq!(v.dims, [4, 3, 3]);
        assert_eq!(v.get(1, 2, 2), 9.0 * 100.0 + 2.0);
        // A folder of PNG slices in natural order.
        let sub = dir.path().join("slices");
        std::fs::create_dir(&sub).unwrap();
        for k in [1usize, 2, 10] {
            let s = Volume::filled([3, 2, 1], k as f32);
            write_png(&sub.join(format!("s{k}.png")), &s).unwrap();
        }
        let v = read_volume(&sub, &VolumeReadOptions::default()).unwrap();
        assert_eq!(v.dims, [3, 2, 3]);
        assert_eq!(
            [v.get(0, 0, 0), v.get(0, 0, 1), v.get(0, 0, 2)],
            [1.0, 2.0, 10.0]
        );
        let g = read_volume(&sub.join("s1*.png"), &VolumeReadOptions::default()).unwrap();
        assert_eq!(g.dims[2], 2);
        // A slice of another size is refused, naming the file.
        write_png(&sub.join("s11.png"), &Volume::filled([4, 2, 1], 1.0)).unwrap();
        let e = read_volume(&sub, &VolumeReadOptions::default()).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains("s11.png"), "{e}");
        // And one of another bit depth.
        std::fs::remove_file(sub.join("s11.png")).unwrap();
        write_png(&sub.join("s12.png"), &Volume::filled([3, 2, 1], 1000.0)).unwrap();
        let e = read_volume(&sub, &VolumeReadOptions::default()).unwrap_err();
        assert!(e.to_string().contains("bit depth"), "{e}");
    }
}
