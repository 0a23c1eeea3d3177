//! Chan-Vese segmentation, eq. (2)-(3) of the paper, in 2D and 3D.
//!
//! The discretisation is scikit-image's `chan_vese` (Getreuer, IPOL 2012, eq. (22), in the
//! semi-implicit Jacobi form of R. Cohen): with `phi` the paper's level set (positive inside),
//! edge-replicated borders and `delta_eps(phi) = eps / (eps^2 + phi^2)`,
//!
//! ```text
//! C1 = 1 / sqrt(eta + (phi[i+1] - phi)^2 + phi_y0^2 (+ phi_z0^2)),  C2 with phi - phi[i-1], ...
//! K  = sum_n phi[n] C_n
//! phi' = (phi + dt delta (mu K - nu - l1 (u - c1)^2 + l2 (u - c2)^2))
//!        / (1 + mu dt delta sum_n C_n)
//! ```
//!
//! where `c1`, `c2` are the image means where `phi > 0` and `phi <= 0`, `u` is the image scaled to
//! [0, 1], and the iteration stops when the root mean square change of `phi` is at most `tol` or
//! after `max_num_iter` iterations. 3D adds the third axis (`C5`, `C6`) to the same scheme. The
//! defaults are scikit-image's (`nu = 0`, `epsilon = 1` are fixed there).

use super::distance::{min_spacing, signed_distance};
use super::LevelSetError;
use crate::image::Volume;
use crate::Result;

/// Parameters of [`chan_vese`], named as in the paper and scikit-image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChanVeseParams {
    /// Weight of the contour length.
    pub mu: f64,
    /// Weight of the inside area (pushes the contour inward when positive).
    pub nu: f64,
    /// Weight of the inside fit `(u - c1)^2`.
    pub lambda1: f64,
    /// Weight of the outside fit `(u - c2)^2`.
    pub lambda2: f64,
    /// Width of the regularised Dirac delta.
    pub epsilon: f64,
    /// Time step.
    pub dt: f64,
    /// Stop when the root mean square change of the level set per iteration is at most this.
    pub tol: f64,
    /// Iteration limit.
    pub max_num_iter: usize,
}

impl Default for ChanVeseParams {
    fn default() -> Self {
        ChanVeseParams {
            mu: 0.25,
            nu: 0.0,
            lambda1: 1.0,
            lambda2: 1.0,
            epsilon: 1.0,
            dt: 0.5,
            tol: 1e-3,
            max_num_iter: 500,
        }
    }
}

/// The starting level set of [`chan_vese`].
#[derive(Debug, Clone)]
pub enum InitLevelSet {
    /// scikit-image's `'checkerboard'`: `sin(pi x / 5) sin(pi y / 5) (sin(pi z / 5))` in voxel
    /// coordinates, positive (paper sign) where the product is positive.
    Checkerboard,
    /// A mask (`value > 0.5` inside): starts from its signed distance in voxel units.
    Mask(Volume),
    /// A level set in ventrack's sign (`phi < 0` inside).
    LevelSet(Volume),
}

/// What [`chan_vese`] returns.
#[derive(Debug, Clone)]
pub struct ChanVeseResult {
    /// The final level set, ventrack's sign (`phi < 0` on the `c1` region, the segmentation).
    pub phi: Volume,
    /// Iterations performed.
    pub iterations: usize,
    /// Whether the change fell to `tol` before the iteration limit.
    pub converged: bool,
    /// Mean of the scaled image inside (where `phi < 0`) at the last iteration.
    pub c1: f64,
    /// Mean of the scaled image outside.
    pub c2: f64,
}

impl ChanVeseResult {
    /// The segmentation as a 0/1 mask (1 inside).
    pub fn mask(&self) -> Volume {
        self.phi.with_data(
            self.phi
                .data
                .iter()
                .map(|&v| (v < 0.0) as u8 as f32)
                .collect(),
        )
    }
}

/// scikit-image's checkerboard level set on the grid of `like`, in ventrack's sign.
pub fn checkerboard(like: &Volume) -> Volume {
    let sf = std::f64::consts::PI / 5.0;
    let mut out = like.with_data(vec![0.0; like.len()]);
    let three = !like.is_2d();
    for k in 0..like.dims[2] {
        let sz = if three { (k as f64 * sf).sin() } else { 1.0 };
        for j in 0..like.dims[1] {
            let sy = (j as f64 * sf).sin();
            for i in 0..like.dims[0] {
                let idx = like.index(i, j, k);
                out.data[idx] = -((i as f64 * sf).sin() * sy * sz) as f32;
            }
        }
    }
    out
}

/// Chan-Vese segmentation of `image` (2D or 3D) from `init`; see the module documentation for
/// the scheme. Errors (bad input, exit 2): a non-finite image value, a starting level set of
/// another size, non-positive `dt`/`epsilon`, or a level set that vanishes (no inside or no
/// outside left at the end).
pub fn chan_vese(
    image: &Volume,
    params: &ChanVeseParams,
    init: &InitLevelSet,
) -> Result<ChanVeseResult> {
    let p = params;
    check_chan_vese(image, p)?;
    // The paper's sign (positive inside) internally.
    let phi64 = paper_start(image, init)?;
    // Image scaled to [0, 1] as scikit-image does.
    let (lo, hi) = image
        .data
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v as f64), b.max(v as f64))
        });
    let scale = if hi > lo { 1.0 / (hi - lo) } else { 1.0 };
    // f32 storage and arithmetic in the iteration (vectorised); sums in f64.
    let mut phi: Vec<f32> = phi64.iter().map(|&v| v as f32).collect();
    let u: Vec<f32> = image
        .data
        .iter()
        .map(|&v| ((v as f64 - lo) * scale) as f32)
        .collect();
    let n = u.len();
    let total: f64 = u.iter().map(|&v| v as f64).sum();
    let (mut s_in, mut n_in) = (0.0, 0usize);
    for (x, &v) in phi.iter().zip(&u) {
        if *x > 0.0 {
            s_in += v as f64;
            n_in += 1;
        }
    }
    let means = |s_in: f64, n_in: usize| {
        let c1 = if n_in > 0 { s_in / n_in as f64 } else { s_in };
        let c2 = if n_in < n {
            (total - s_in) / (n - n_in) as f64
        } else {
            total - s_in
        };
        (c1, c2)
    };
    let mut next = vec![0.0f32; n];
    let mut iterations = 0;
    let mut phivar = p.tol + 1.0;
    let three = !image.is_2d();
    while phivar > p.tol && iterations < p.max_num_iter {
        let (c1, c2) = means(s_in, n_in);
        let stats = if three {
            step::<true>(&phi, &u, &mut next, image.dims, p, c1, c2)
        } else {
            step::<false>(&phi, &u, &mut next, image.dims, p, c1, c2)
        };
        std::mem::swap(&mut phi, &mut next);
        phivar = (stats.0 / n as f64).sqrt();
        s_in = stats.1;
        n_in = stats.2;
        iterations += 1;
    }
    if n_in == 0 || n_in == n {
        return Err(LevelSetError::Vanished {
            iterations,
            whole: n_in == n,
        }
        .into());
    }
    let (c1, c2) = means(s_in, n_in);
    Ok(ChanVeseResult {
        phi: image.with_data(phi.iter().map(|&v| -v).collect()),
        iterations,
        converged: phivar <= p.tol,
        c1,
        c2,
    })
}

/// The input checks of [`chan_vese`].
fn check_chan_vese(image: &Volume, p: &ChanVeseParams) -> Result<()> {
    if image.is_empty() {
        return Err(LevelSetError::EmptyImage.into());
    }
    if image.data.iter().any(|v| !v.is_finite()) {
        return Err(LevelSetError::NonFiniteImage.into());
    }
    if !(p.dt > 0.0 && p.epsilon > 0.0 && p.mu >= 0.0 && p.tol >= 0.0) {
        return Err(LevelSetError::BadChanVeseParams { params: *p }.into());
    }
    Ok(())
}

/// The starting level set of [`chan_vese`] on `image`'s grid, in the paper's sign (positive
/// inside).
fn paper_start(image: &Volume, init: &InitLevelSet) -> Result<Vec<f64>> {
    Ok(match init {
        InitLevelSet::Checkerboard => checkerboard(image)
            .data
            .iter()
            .map(|&v| -(v as f64))
            .collect(),
        InitLevelSet::Mask(m) | InitLevelSet::LevelSet(m) => {
            if m.dims != image.dims {
                return Err(LevelSetError::InitSize {
                    init: m.dims,
                    image: image.dims,
                }
                .into());
            }
            if let InitLevelSet::Mask(_) = init {
                let sd = signed_distance(m).ok_or(LevelSetError::EmptyMask)?;
                let h = min_spacing(m);
                sd.data.iter().map(|&v| -(v as f64) / h).collect()
            } else {
                if m.data.iter().any(|v| !v.is_finite()) {
                    return Err(LevelSetError::NonFiniteInit.into());
                }
                m.data.iter().map(|&v| -(v as f64)).collect()
            }
        }
    })
}

/// The update of one voxel from its value `f`, its axis neighbours and its image value `v`
/// (see the module documentation).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn update<const THREE: bool>(
    k: &Consts,
    f: f32,
    fxp: f32,
    fxm: f32,
    fyp: f32,
    fym: f32,
    fzp: f32,
    fzm: f32,
    v: f32,
) -> f32 {
    const ETA: f32 = 1e-16;
    let dxp = fxp - f;
    let dxn = f - fxm;
    let dx0 = 0.5 * (fxp - fxm);
    let dyp = fyp - f;
    let dyn_ = f - fym;
    let dy0 = 0.5 * (fyp - fym);
    let (dz0s, mut kz, mut cz) = if THREE {
        let dzp = fzp - f;
        let dzn = f - fzm;
        let dz0 = 0.5 * (fzp - fzm);
        let b = dx0 * dx0 + dy0 * dy0 + ETA;
        let c5 = 1.0 / (b + dzp * dzp).sqrt();
        let c6 = 1.0 / (b + dzn * dzn).sqrt();
        (dz0 * dz0, fzp * c5 + fzm * c6, c5 + c6)
    } else {
        (0.0, 0.0, 0.0)
    };
    let ax = dy0 * dy0 + dz0s + ETA;
    let ay = dx0 * dx0 + dz0s + ETA;
    let c1 = 1.0 / (ax + dxp * dxp).sqrt();
    let c2 = 1.0 / (ax + dxn * dxn).sqrt();
    let c3 = 1.0 / (ay + dyp * dyp).sqrt();
    let c4 = 1.0 / (ay + dyn_ * dyn_).sqrt();
    kz += fxp * c1 + fxm * c2 + fyp * c3 + fym * c4;
    cz += c1 + c2 + c3 + c4;
    let delta = k.eps / (k.eps2 + f * f);
    let fit = -k.l1 * (v - k.c1) * (v - k.c1) + k.l2 * (v - k.c2) * (v - k.c2);
    (f + k.dt * delta * (k.mu * kz - k.nu + fit)) / (1.0 + k.mu * k.dt * delta * cz)
}

/// The scalars of one iteration.
struct Consts {
    mu: f32,
    nu: f32,
    dt: f32,
    eps: f32,
    eps2: f32,
    l1: f32,
    l2: f32,
    c1: f32,
    c2: f32,
}

/// One iteration over the whole grid; returns (sum of squared change, image sum inside, voxels
/// inside) of the new level set.
#[allow(clippy::too_many_arguments)]
fn step<const THREE: bool>(
    phi: &[f32],
    u: &[f32],
    out: &mut [f32],
    dims: [usize; 3],
    p: &ChanVeseParams,
    c1: f64,
    c2: f64,
) -> (f64, f64, usize) {
    let [nx, ny, nz] = dims;
    let k = Consts {
        mu: p.mu as f32,
        nu: p.nu as f32,
        dt: p.dt as f32,
        eps: p.epsilon as f32,
        eps2: (p.epsilon * p.epsilon) as f32,
        l1: p.lambda1 as f32,
        l2: p.lambda2 as f32,
        c1: c1 as f32,
        c2: c2 as f32,
    };
    let mut var = 0.0;
    let mut s_in = 0.0;
    let mut n_in = 0usize;
    for kk in 0..nz {
        let kp = (kk + 1).min(nz - 1);
        let km = kk.saturating_sub(1);
        for j in 0..ny {
            let jp = (j + 1).min(ny - 1);
            let jm = j.saturating_sub(1);
            let row = |jj: usize, kq: usize| (jj + ny * kq) * nx;
            let (r, ryp, rym) = (row(j, kk), row(jp, kk), row(jm, kk));
            let (rzp, rzm) = (row(j, kp), row(j, km));
            let c = &phi[r..r + nx];
            let yp = &phi[ryp..ryp + nx];
            let ym = &phi[rym..rym + nx];
            let zp = &phi[rzp..rzp + nx];
            let zm = &phi[rzm..rzm + nx];
            let ur = &u[r..r + nx];
            let o = &mut out[r..r + nx];
            let at = |i: usize, im: usize, ip: usize| {
                update::<THREE>(&k, c[i], c[ip], c[im], yp[i], ym[i], zp[i], zm[i], ur[i])
            };
            if nx == 1 {
                o[0] = at(0, 0, 0);
            } else {
                o[0] = at(0, 0, 1);
                o[nx - 1] = at(nx - 1, nx - 2, nx - 1);
                // The interior as equal-length slices, so the loop has no bounds checks and
                // vectorises.
                let m = nx - 2;
                let (cm, c0, cp) = (&c[..m], &c[1..m + 1], &c[2..m + 2]);
                let (yp1, ym1) = (&yp[1..m + 1], &ym[1..m + 1]);
                let (zp1, zm1) = (&zp[1..m + 1], &zm[1..m + 1]);
                let u1 = &ur[1..m + 1];
                let o1 = &mut o[1..m + 1];
                for q in 0..m {
                    o1[q] = update::<THREE>(
                        &k, c0[q], cp[q], cm[q], yp1[q], ym1[q], zp1[q], zm1[q], u1[q],
                    );
                }
            }
            // Row sums in f32 lanes (vectorised), accumulated in f64.
            let mut acc_var = [0.0f32; 8];
            let mut acc_in = [0.0f32; 8];
            let mut acc_n = [0u32; 8];
            let chunks = nx / 8;
            for ch in 0..chunks {
                let (oc, cc, uc) = (
                    &o[ch * 8..ch * 8 + 8],
                    &c[ch * 8..ch * 8 + 8],
                    &ur[ch * 8..ch * 8 + 8],
                );
                for l in 0..8 {
                    let d = oc[l] - cc[l];
                    acc_var[l] += d * d;
                    let inside = (oc[l] > 0.0) as u32;
                    acc_in[l] += uc[l] * inside as f32;
                    acc_n[l] += inside;
                }
            }
            for i in chunks * 8..nx {
                let d = o[i] - c[i];
                acc_var[0] += d * d;
                let inside = (o[i] > 0.0) as u32;
                acc_in[0] += ur[i] * inside as f32;
                acc_n[0] += inside;
            }
            var += acc_var.iter().map(|&x| x as f64).sum::<f64>();
            s_in += acc_in.iter().map(|&x| x as f64).sum::<f64>();
            n_in += acc_n.iter().map(|&x| x as usize).sum::<usize>();
        }
    }
    (var, s_in, n_in)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Error;

    /// Two-level image with noise: a bright disk (2D) or ball (3D) on a dark background.
    fn phantom(dims: [usize; 3], r: f64) -> (Volume, Vec<bool>) {
        let mut v = Volume::filled(dims, 0.0);
        let mut truth = vec![false; v.len()];
        let c = dims.map(|n| (n as f64 - 1.0) / 2.0);
        let mut s: u64 = 12345;
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let mut d2 = (i as f64 - c[0]).powi(2) + (j as f64 - c[1]).powi(2);
                    if dims[2] > 1 {
                        d2 += (k as f64 - c[2]).powi(2);
                    }
                    let idx = v.index(i, j, k);
                    truth[idx] = d2.sqrt() < r;
                    s = s
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    let noise = ((s >> 33) as f64 / (1u64 << 31) as f64 - 0.5) * 0.4;
                    v.data[idx] = (if truth[idx] { 1.0 } else { 0.0 } + noise) as f32;
                }
            }
        }
        (v, truth)
    }

    fn dice(a: &[bool], b: &[bool]) -> f64 {
        let inter = a.iter().zip(b).filter(|(x, y)| **x && **y).count();
        2.0 * inter as f64
            / (a.iter().filter(|x| **x).count() + b.iter().filter(|x| **x).count()) as f64
    }

    #[test]
    fn segments_noisy_disk_and_ball() {
        for dims in [[48, 40, 1], [24, 22, 20]] {
            let (img, truth) = phantom(dims, 8.0);
            let r = chan_vese(
                &img,
                &ChanVeseParams::default(),
                &InitLevelSet::Checkerboard,
            )
            .unwrap();
            let seg: Vec<bool> = r.phi.data.iter().map(|&v| v < 0.0).collect();
            // The checkerboard may settle with either region as c1; compare with the closer one.
            let d =
                dice(&seg, &truth).max(dice(&seg, &truth.iter().map(|b| !b).collect::<Vec<_>>()));
            assert!(d > 0.97, "dims {dims:?}: dice {d}");
            assert!(r.iterations > 1);
        }
    }

    #[test]
    fn mask_start_keeps_bright_region_inside() {
        let (img, truth) = phantom([40, 40, 1], 9.0);
        let mut m = img.with_data(vec![0.0; img.len()]);
        for j in 15..25 {
            for i in 15..25 {
                let idx = m.index(i, j, 0);
                m.data[idx] = 1.0;
            }
        }
        let r = chan_vese(&img, &ChanVeseParams::default(), &InitLevelSet::Mask(m)).unwrap();
        let seg: Vec<bool> = r.phi.data.iter().map(|&v| v < 0.0).collect();
        assert!(dice(&seg, &truth) > 0.97);
        assert!(r.c1 > r.c2);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let img = Volume::filled([8, 8, 1], 0.0);
        let other = Volume::filled([8, 7, 1], 0.0);
        let p = ChanVeseParams::default();
        assert!(matches!(
            chan_vese(&img, &p, &InitLevelSet::LevelSet(other)),
            Err(Error::LevelSet(LevelSetError::InitSize { .. }))
        ));
        let mut nan = img.clone();
        nan.data[3] = f32::NAN;
        assert!(chan_vese(&nan, &p, &InitLevelSet::Checkerboard).is_err());
        // A strong area term on a flat image empties the level set.
        let q = ChanVeseParams { nu: 50.0, ..p };
        let e = chan_vese(&img, &q, &InitLevelSet::Checkerboard).unwrap_err();
        assert!(e.to_string().contains("vanished"), "{e}");
    }
}
