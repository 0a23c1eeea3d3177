//! Denoising: the paper's `k x k (x k)` mean "mask" filter in O(1) per voxel, and a median
//! filter beside it.
//!
//! # Window and border rule (both filters)
//! The window along each axis of size greater than 1 covers the offsets
//! `-(k / 2) ..= k - 1 - k / 2` (integer division): centred for odd `k`; for even `k` the anchor
//! is the voxel just after the centre, so one more voxel is taken before it than after it
//! (`k = 4`: offsets -2, -1, 0, 1). Outside the grid the image is mirrored about the edge of the
//! border voxel (`d c b a | a b c d | d c b a`, repeated as often as needed). This is
//! `scipy.ndimage.uniform_filter` and `median_filter` with their defaults (`mode="reflect"`,
//! `origin=0`), which the cross-check script compares against. A 2D image (depth 1) is filtered
//! in its plane only.

use super::ImageError;
use super::Volume;
use crate::Result;

/// The mirror index of `t` (any integer) into `0..n` (scipy's `reflect` mode).
#[inline]
fn reflect(t: isize, n: usize) -> usize {
    let n = n as isize;
    let period = 2 * n;
    let m = t.rem_euclid(period);
    (if m >= n { period - 1 - m } else { m }) as usize
}

/// The offsets `(lo, hi)` of a window of `k` voxels: see the module notes.
fn window(k: usize) -> (isize, isize) {
    let lo = -((k / 2) as isize);
    (lo, lo + k as isize - 1)
}

/// Most window values a median filter gathers over the whole image (2^32, some seconds):
/// beyond it a size from a flag or a scenario would run for minutes or hours.
pub const MEDIAN_WORK_LIMIT: u128 = 1 << 32;

/// Checks a window size against the image: at least 1, not larger than the image along
/// every axis (the mirrored border would then repeat the image inside one window), and the
/// volume's values one per voxel.
fn check_k(vol: &Volume, k: usize) -> Result<()> {
    if k == 0 {
        return Err(ImageError::FilterSize.into());
    }
    if vol.data.len() != vol.dims.iter().product::<usize>() {
        return Err(ImageError::DataLength {
            len: vol.data.len(),
            dims: vol.dims,
        }
        .into());
    }
    if vol.dims.iter().all(|&n| k > n) {
        return Err(ImageError::FilterTooLarge { k, dims: vol.dims }.into());
    }
    Ok(())
}

/// The window values a median gathers over the whole image: voxels times `k` per filtered
/// axis, refused above [`MEDIAN_WORK_LIMIT`].
fn check_median_work(vol: &Volume, k: usize) -> Result<()> {
    let per_voxel = vol
        .dims
        .iter()
        .filter(|&&n| n > 1)
        .fold(1u128, |a, _| a.saturating_mul(k as u128));
    let values = per_voxel.saturating_mul(vol.len() as u128);
    if values > MEDIAN_WORK_LIMIT {
        return Err(ImageError::FilterWork {
            k,
            voxels: vol.len(),
            values,
            limit: MEDIAN_WORK_LIMIT,
        }
        .into());
    }
    Ok(())
}

/// The mean of every `k x k` (2D) or `k x k x k` (3D) window, as in the paper's mask filters
/// (it used k = 3, 4 and 6). Separable running sums in `f64`: O(1) work per voxel whatever `k`.
pub fn mean_filter(vol: &Volume, k: usize) -> Result<Volume> {
    check_k(vol, k)?;
    // f32 between the passes (as the image), f64 in the running sums.
    let mut cur: Vec<f32> = vol.data.clone();
    let mut next = vec![0.0f32; cur.len()];
    for axis in 0..3 {
        if vol.dims[axis] > 1 && k > 1 {
            box_axis(&cur, &mut next, vol.dims, axis, k);
            std::mem::swap(&mut cur, &mut next);
        }
    }
    Ok(vol.with_data(cur))
}

/// Mean over a window of `k` along one axis, from `src` into `dst`.
fn box_axis(src: &[f32], dst: &mut [f32], dims: [usize; 3], axis: usize, k: usize) {
    let n = dims[axis];
    let inner: usize = dims[..axis].iter().product();
    let outer: usize = dims[axis + 1..].iter().product();
    let (lo, _) = window(k);
    let inv = 1.0 / k as f64;
    // The window of output j is ext[j..j + k], with ext[m] = reflect(m + lo).
    let ext: Vec<usize> = (0..n + k - 1)
        .map(|m| reflect(m as isize + lo, n))
        .collect();
    if inner == 1 {
        // Contiguous lines: a scalar running sum per line.
        for o in 0..outer {
            let line = &src[o * n..(o + 1) * n];
            let out = &mut dst[o * n..(o + 1) * n];
            let mut acc: f64 = ext[..k].iter().map(|&q| line[q] as f64).sum();
            out[0] = (acc * inv) as f32;
            for j in 1..n {
                acc += line[ext[j + k - 1]] as f64 - line[ext[j - 1]] as f64;
                out[j] = (acc * inv) as f32;
            }
        }
        return;
    }
    // Strided lines: run the sums over whole rows of `inner` voxels at once (cache friendly).
    let mut acc = vec![0.0f64; inner];
    for o in 0..outer {
        let base = o * n * inner;
        let row = |j: usize| &src[base + j * inner..base + (j + 1) * inner];
        acc.iter_mut().for_each(|a| *a = 0.0);
        for &q in &ext[..k] {
            for (a, &v) in acc.iter_mut().zip(row(q)) {
                *a += v as f64;
            }
        }
        for j in 0..n {
            if j > 0 {
                let add = row(ext[j + k - 1]);
                let sub = row(ext[j - 1]);
                for ((a, &p), &m) in acc.iter_mut().zip(add).zip(sub) {
                    *a += p as f64 - m as f64;
                }
            }
            let out = &mut dst[base + j * inner..base + (j + 1) * inner];
            for (d, &a) in out.iter_mut().zip(&acc) {
                *d = (a * inv) as f32;
            }
        }
    }
}

/// The median of every `k x k (x k)` window (same window and border rule as [`mean_filter`]).
/// For an even number of values it takes the upper of the two middle ones (rank `count / 2`
/// from 0, as scipy). Cost O(k^D) per voxel.
pub fn median_filter(vol: &Volume, k: usize) -> Result<Volume> {
    check_k(vol, k)?;
    check_median_work(vol, k)?;
    let (lo, hi) = window(k);
    let [nx, ny, nz] = vol.dims;
    let zr = if nz > 1 { (lo, hi) } else { (0, 0) };
    let yr = if ny > 1 { (lo, hi) } else { (0, 0) };
    let xr = if nx > 1 { (lo, hi) } else { (0, 0) };
    let mut out = vec![0.0f32; vol.len()];
    let count = |n: usize| if n > 1 { k } else { 1 };
    // check_median_work bounds this product by MEDIAN_WORK_LIMIT.
    let mut buf = Vec::with_capacity(count(nx) * count(ny) * count(nz));
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                buf.clear();
                for dz in zr.0..=zr.1 {
                    let zz = reflect(z as isize + dz, nz);
                    for dy in yr.0..=yr.1 {
                        let yy = reflect(y as isize + dy, ny);
                        let row = vol.index(0, yy, zz);
                        for dx in xr.0..=xr.1 {
                            buf.push(vol.data[row + reflect(x as isize + dx, nx)]);
                        }
                    }
                }
                let mid = buf.len() / 2;
                let (_, m, _) = buf.select_nth_unstable_by(mid, f32::total_cmp);
                out[vol.index(x, y, z)] = *m;
            }
        }
    }
    Ok(vol.with_data(out))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn noisy(dims: [usize; 3], seed: u64) -> Volume {
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut v = Volume::filled(dims, 0.0);
        v.data.iter_mut().for_each(|x| *x = r.gen_range(0.0..100.0));
        v
    }

    /// The definition, voxel by voxel.
    fn brute_mean(v: &Volume, k: usize) -> Vec<f64> {
        let (lo, hi) = window(k);
        let [nx, ny, nz] = v.dims;
        let r = |n: usize| if n > 1 { (lo, hi) } else { (0, 0) };
        let (xr, yr, zr) = (r(nx), r(ny), r(nz));
        let mut out = Vec::new();
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    let mut s = 0.0;
                    let mut c = 0.0;
                    for dz in zr.0..=zr.1 {
                        for dy in yr.0..=yr.1 {
                            for dx in xr.0..=xr.1 {
                                s += v.get(
                                    reflect(x as isize + dx, nx),
                                    reflect(y as isize + dy, ny),
                                    reflect(z as isize + dz, nz),
                                ) as f64;
                                c += 1.0;
                            }
                        }
                    }
                    out.push(s / c);
                }
            }
        }
        out
    }

    #[test]
    fn reflect_mirrors_about_the_border_edge() {
        let got: Vec<usize> = (-5..9).map(|t| reflect(t, 4)).collect();
        assert_eq!(got, [3, 3, 2, 1, 0, 0, 1, 2, 3, 3, 2, 1, 0, 0]);
        assert_eq!(window(4), (-2, 1));
        assert_eq!(window(3), (-1, 1));
    }

    #[test]
    fn mean_filter_matches_the_definition_for_odd_and_even_k() {
        for (dims, ks) in [
            ([9, 7, 1], vec![1, 2, 3, 4, 6, 8, 9]),
            ([6, 5, 4], vec![2, 3, 4, 5, 6]),
        ] {
            let v = noisy(dims, 3);
            // A window larger than the image along every axis is bad input.
            let e = mean_filter(&v, dims[0] + 1).unwrap_err();
            assert_eq!(e.exit_code(), 2);
            assert!(e.to_string().contains("larger than the image"), "{e}");
            for k in ks {
                let f = mean_filter(&v, k).unwrap();
                let b = brute_mean(&v, k);
                for (a, e) in f.data.iter().zip(&b) {
                    assert!((*a as f64 - e).abs() < 1e-4, "k={k} {a} vs {e}");
                }
            }
        }
    }

    #[test]
    fn mean_filter_keeps_constants_and_rejects_k_zero() {
        let v = Volume::filled([8, 8, 8], 42.0);
        assert!(mean_filter(&v, 5)
            .unwrap()
            .data
            .iter()
            .all(|&x| (x - 42.0).abs() < 1e-4));
        assert!(mean_filter(&v, 0).is_err());
    }

    #[test]
    fn median_filter_removes_salt_noise_and_keeps_edges() {
        let mut v = Volume::filled([10, 10, 1], 0.0);
        for y in 0..10 {
            for x in 5..10 {
                let i = v.index(x, y, 0);
                v.data[i] = 100.0;
            }
        }
        let clean = v.clone();
        let i = v.index(2, 3, 0);
        v.data[i] = 1000.0;
        let m = median_filter(&v, 3).unwrap();
        assert_eq!(m.data, clean.data);
        // Even k: the upper middle of 4 values (0, 0, 100, 100) -> 100 at the step.
        let mut line = Volume::filled([4, 1, 1], 0.0);
        line.data = vec![0.0, 0.0, 100.0, 100.0];
        let m = median_filter(&line, 4).unwrap();
        // x = 1: offsets -2..1 -> indices 0(reflect of -1), 0, 1, 2 -> [0, 0, 0, 100] -> 0.
        // x = 2: indices 0, 1, 2, 3 -> [0, 0, 100, 100] -> 100.
        assert_eq!(m.data[1], 0.0);
        assert_eq!(m.data[2], 100.0);
    }
}
