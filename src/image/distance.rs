//! Exact Euclidean distance transforms of masks (Felzenszwalb and Huttenlocher's separable
//! lower envelope of parabolas, O(n) per axis), with the voxel spacing, in world units.

use super::Volume;

/// Squared distance transform along one line: `d[q] = min_p (w (q - p))^2 + f[p]`, the lower
/// envelope of parabolas (Felzenszwalb and Huttenlocher 2012). `f` may hold `f64::INFINITY`.
/// `v` and `z` are work space of length `n` and `n + 1`.
fn edt_1d(f: &[f64], w: f64, d: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    let w2 = w * w;
    let mut k: usize = 0;
    let mut started = false;
    for q in 0..n {
        if !f[q].is_finite() {
            continue;
        }
        if !started {
            v[0] = q;
            z[0] = f64::NEG_INFINITY;
            z[1] = f64::INFINITY;
            started = true;
            continue;
        }
        loop {
            let p = v[k];
            let s = ((f[q] + w2 * (q * q) as f64) - (f[p] + w2 * (p * p) as f64))
                / (2.0 * w2 * (q as f64 - p as f64));
            if s <= z[k] && k > 0 {
                k -= 1;
                continue;
            }
            if s <= z[k] {
                // k == 0 and the new parabola dominates from -inf: replace it.
                v[0] = q;
                z[0] = f64::NEG_INFINITY;
                z[1] = f64::INFINITY;
            } else {
                k += 1;
                v[k] = q;
                z[k] = s;
                z[k + 1] = f64::INFINITY;
            }
            break;
        }
    }
    if !started {
        d.iter_mut().for_each(|x| *x = f64::INFINITY);
        return;
    }
    let mut k = 0;
    for (q, dq) in d.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        let t = w * (q as f64 - p as f64);
        *dq = t * t + f[p];
    }
}

/// Applies [`edt_1d`] along every axis of a `dims` grid in place. Lines along the strided axes
/// are processed in batches of adjacent lines, gathered into a contiguous buffer, so that every
/// cache line read serves the whole batch.
fn separable_pass(g: &mut [f64], dims: [usize; 3], spacing: [f64; 3]) {
    const B: usize = 16;
    let [nx, ny, nz] = dims;
    let nmax = nx.max(ny).max(nz);
    let mut f = vec![0.0; nmax * B];
    let mut d = vec![0.0; nmax * B];
    let mut v = vec![0usize; nmax];
    let mut z = vec![0.0; nmax + 1];
    if nx > 1 {
        for line in g.chunks_exact_mut(nx) {
            f[..nx].copy_from_slice(line);
            edt_1d(&f[..nx], spacing[0], line, &mut v, &mut z);
        }
    }
    for axis in 1..3 {
        let n = dims[axis];
        if n <= 1 {
            continue;
        }
        let stride = if axis == 1 { nx } else { nx * ny };
        // Offsets of the lines with i = 0.
        let bases: Vec<usize> = if axis == 1 {
            (0..nz).map(|k| k * nx * ny).collect()
        } else {
            (0..ny).map(|j| j * nx).collect()
        };
        for &ob in &bases {
            for i0 in (0..nx).step_by(B) {
                let b = B.min(nx - i0);
                for q in 0..n {
                    let row = &g[ob + q * stride + i0..ob + q * stride + i0 + b];
                    for (l, &x) in row.iter().enumerate() {
                        f[l * n + q] = x;
                    }
                }
                for l in 0..b {
                    edt_1d(
                        &f[l * n..(l + 1) * n],
                        spacing[axis],
                        &mut d[l * n..(l + 1) * n],
                        &mut v,
                        &mut z,
                    );
                }
                for q in 0..n {
                    let row = &mut g[ob + q * stride + i0..ob + q * stride + i0 + b];
                    for (l, x) in row.iter_mut().enumerate() {
                        *x = d[l * n + q];
                    }
                }
            }
        }
    }
}

/// Exact Euclidean distance from every voxel to the nearest voxel where `features` is true (0 on
/// features, `f64::INFINITY` everywhere if there is none), with per-axis `spacing`. This is
/// `scipy.ndimage.distance_transform_edt(~features, sampling=spacing)`.
pub fn distance_transform_edt(features: &[bool], dims: [usize; 3], spacing: [f64; 3]) -> Vec<f64> {
    let mut g: Vec<f64> = features
        .iter()
        .map(|&b| if b { 0.0 } else { f64::INFINITY })
        .collect();
    separable_pass(&mut g, dims, spacing);
    g.iter_mut().for_each(|x| *x = x.sqrt());
    g
}

/// Signed distance values of a mask (values > 0 inside), world units: negative inside,
/// positive outside, `d(x, inside) - d(x, outside)` (so the zero level is midway between the
/// last voxel in and the first voxel out, up to half a voxel). Plain values for the image
/// module; the level set of a mask is [`crate::levelset::signed_distance`].
pub fn signed_distance_values(mask: &Volume) -> Vec<f64> {
    let inside: Vec<bool> = mask.data.iter().map(|&v| v > 0.0).collect();
    let outside: Vec<bool> = inside.iter().map(|&b| !b).collect();
    let to_in = distance_transform_edt(&inside, mask.dims, mask.spacing);
    let to_out = distance_transform_edt(&outside, mask.dims, mask.spacing);
    to_in
        .iter()
        .zip(&to_out)
        .map(|(&a, &b)| {
            let a = if a.is_finite() { a } else { 0.0 };
            let b = if b.is_finite() { b } else { 0.0 };
            a - b
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_matches_brute_force_with_anisotropic_spacing() {
        let dims = [7, 6, 5];
        let spacing = [0.5, 1.0, 2.0];
        let n = dims[0] * dims[1] * dims[2];
        let feature: Vec<bool> = (0..n).map(|i| (i * 7919) % 23 == 0).collect();
        let d = distance_transform_edt(&feature, dims, spacing);
        let pos = |i: usize| {
            let (x, y, z) = (i % 7, (i / 7) % 6, i / 42);
            [x as f64 * 0.5, y as f64, z as f64 * 2.0]
        };
        for (i, &di) in d.iter().enumerate() {
            let p = pos(i);
            let best = (0..n)
                .filter(|&j| feature[j])
                .map(|j| {
                    let q = pos(j);
                    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
                })
                .fold(f64::INFINITY, f64::min);
            assert!((di - best).abs() < 1e-9, "{i}: {di} vs {best}");
        }
    }

    #[test]
    fn signed_distance_values_of_a_disc_are_close_to_the_radial_distance() {
        let mut m = Volume::filled([41, 41, 1], 0.0);
        for y in 0..41 {
            for x in 0..41 {
                let r = ((x as f64 - 20.0).powi(2) + (y as f64 - 20.0).powi(2)).sqrt();
                m.set(x, y, 0, (r <= 10.0) as u8 as f32);
            }
        }
        let s = signed_distance_values(&m);
        for y in 0..41 {
            for x in 0..41 {
                let r = ((x as f64 - 20.0).powi(2) + (y as f64 - 20.0).powi(2)).sqrt();
                assert!((s[m.index(x, y, 0)] - (r - 10.0)).abs() < 1.0 + 1e-9);
            }
        }
    }
}
