//! Intensity-based registration of a later scan to the first: rigid (or affine), mean squares,
//! multi-resolution, Levenberg-Marquardt damped Gauss-Newton. 2D and 3D through one code path.
//!
//! The transform maps points of the fixed image to points of the moving image (ITK's
//! convention): the moving image resampled on the fixed grid is `moving(T(x))`, which
//! [`resample`] computes. `T(x) = matrix (x - center) + center + translation`, world units, with
//! `center` the centre of the fixed grid. In 2D the motion stays in the image plane.
//!
//! Method: a pyramid halving the grid (2x2(x2) block means) down to about 32 voxels across; at
//! each level from coarse to fine, Gauss-Newton on the residuals `moving(T(x)) - fixed(x)` over
//! the fixed voxels that map inside the moving grid (a regular subset of at most about 2^19 of
//! them), the moving image's gradient by central differences, and Levenberg-Marquardt damping.
//! Rigid updates compose a small rotation on the left (`R <- exp(w) R`); affine updates add.
//! The start aligns the intensity centroids (moments), as ITK's centred initialiser.

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};

use super::ImageError;
use super::Volume;
use crate::Result;

/// A map of world points `x -> matrix (x - center) + center + translation`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform {
    /// Linear part (a rotation for rigid motions).
    pub matrix: Matrix3<f64>,
    /// Fixed point of the linear part.
    pub center: Vector3<f64>,
    /// Translation.
    pub translation: Vector3<f64>,
}

impl Transform {
    /// The identity about `center`.
    pub fn identity(center: Vector3<f64>) -> Self {
        Transform {
            matrix: Matrix3::identity(),
            center,
            translation: Vector3::zeros(),
        }
    }

    /// Applies the map to a point.
    pub fn apply(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.matrix * (x - self.center) + self.center + self.translation
    }

    /// Applies the inverse map to a point (the linear part must be invertible).
    pub fn apply_inverse(&self, y: &Vector3<f64>) -> Vector3<f64> {
        let inv = self
            .matrix
            .try_inverse()
            .unwrap_or_else(|| self.matrix.transpose());
        inv * (y - self.center - self.translation) + self.center
    }

    /// Rotation angle of the linear part in degrees (meaningful for rigid motions).
    pub fn angle_deg(&self) -> f64 {
        let c = ((self.matrix.trace() - 1.0) / 2.0).clamp(-1.0, 1.0);
        c.acos().to_degrees()
    }
}

/// Kind of transform to estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TransformKind {
    /// Rotation and translation (3 parameters in 2D, 6 in 3D).
    #[default]
    Rigid,
    /// General affine (6 parameters in 2D, 12 in 3D), started from the rigid result.
    Affine,
}

/// Parameters of [`register`].
#[derive(Debug, Clone)]
pub struct RegisterParams {
    /// Rigid or affine.
    pub kind: TransformKind,
    /// Pyramid levels; `None`: halve until about 32 voxels across (at most 5 levels).
    pub levels: Option<usize>,
    /// Gauss-Newton iterations per level at most.
    pub max_iterations: usize,
    /// Start by aligning the intensity centroids.
    pub init_moments: bool,
}

impl Default for RegisterParams {
    fn default() -> Self {
        RegisterParams {
            kind: TransformKind::Rigid,
            levels: None,
            max_iterations: 40,
            init_moments: true,
        }
    }
}

/// The result of [`register`].
#[derive(Debug, Clone)]
pub struct Registration {
    /// The estimated map from fixed to moving points.
    pub transform: Transform,
    /// Mean squared difference over the overlap before (identity) and after.
    pub mse_before: f64,
    /// Mean squared difference after registration (finest level).
    pub mse_after: f64,
    /// Gauss-Newton iterations done, all levels together.
    pub iterations: usize,
    /// Pyramid levels used.
    pub levels: usize,
}

/// Halves a volume (block means of 2 along each axis longer than 1), keeping its world extent.
pub fn downsample(v: &Volume) -> Volume {
    let f = |a: usize| if v.dims[a] > 1 { 2 } else { 1 };
    let fac = [f(0), f(1), f(2)];
    let dims = [
        v.dims[0].div_ceil(fac[0]),
        v.dims[1].div_ceil(fac[1]),
        v.dims[2].div_ceil(fac[2]),
    ];
    let mut data = vec![0f32; dims[0] * dims[1] * dims[2]];
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let (mut s, mut c) = (0f64, 0f64);
                for dk in 0..fac[2] {
                    for dj in 0..fac[1] {
                        for di in 0..fac[0] {
                            let (x, y, z) = (i * fac[0] + di, j * fac[1] + dj, k * fac[2] + dk);
                            if x < v.dims[0] && y < v.dims[1] && z < v.dims[2] {
                                s += v.get(x, y, z) as f64;
                                c += 1.0;
                            }
                        }
                    }
                }
                data[i + dims[0] * (j + dims[1] * k)] = (s / c) as f32;
            }
        }
    }
    let half = |a: usize| if fac[a] == 2 { 0.5 } else { 0.0 };
    let o = v.world([half(0), half(1), half(2)]);
    Volume {
        dims,
        spacing: [
            v.spacing[0] * fac[0] as f64,
            v.spacing[1] * fac[1] as f64,
            v.spacing[2] * fac[2] as f64,
        ],
        origin: [o.x, o.y, o.z],
        direction: v.direction,
        data,
    }
}

/// The moving image resampled on the grid of `grid` through `t`: value at `x` = `moving(t(x))`
/// (linear interpolation), `background` where `t(x)` falls outside the moving grid.
pub fn resample(moving: &Volume, grid: &Volume, t: &Transform, background: f32) -> Volume {
    let mut out = vec![background; grid.len()];
    for k in 0..grid.dims[2] {
        for j in 0..grid.dims[1] {
            for i in 0..grid.dims[0] {
                let x = grid.world([i as f64, j as f64, k as f64]);
                let q = moving.index_of(&t.apply(&x));
                if inside(moving, &q) {
                    out[grid.index(i, j, k)] = moving.sample(q);
                }
            }
        }
    }
    grid.with_data(out)
}

fn inside(v: &Volume, q: &[f64; 3]) -> bool {
    (0..3).all(|a| q[a] >= -1e-9 && q[a] <= (v.dims[a] - 1) as f64 + 1e-9)
}

/// Linear interpolation of several same-grid arrays at once.
fn sample_many<const N: usize>(dims: [usize; 3], arrays: [&[f32]; N], q: &[f64; 3]) -> [f64; N] {
    let mut base = [0usize; 3];
    let mut frac = [0f64; 3];
    for a in 0..3 {
        let n = dims[a];
        let c = q[a].clamp(0.0, (n - 1) as f64);
        let b = (c.floor() as usize).min(n.saturating_sub(2));
        base[a] = b;
        frac[a] = if n > 1 { c - b as f64 } else { 0.0 };
    }
    let mut out = [0f64; N];
    for corner in 0..8usize {
        let mut w = 1.0;
        let mut idx = [0usize; 3];
        let mut skip = false;
        for a in 0..3 {
            let up = (corner >> a) & 1 == 1;
            if up && dims[a] == 1 {
                skip = true;
                break;
            }
            idx[a] = base[a] + up as usize;
            w *= if up { frac[a] } else { 1.0 - frac[a] };
        }
        if skip || w == 0.0 {
            continue;
        }
        let n = idx[0] + dims[0] * (idx[1] + dims[1] * idx[2]);
        for (o, arr) in out.iter_mut().zip(arrays.iter()) {
            *o += w * arr[n] as f64;
        }
    }
    out
}

/// World gradient of a volume by central differences (one-sided at the border), as three
/// arrays (world x, y, z components).
fn world_gradient(v: &Volume) -> [Vec<f32>; 3] {
    let d = v.dims;
    let mut g = [
        vec![0f32; v.len()],
        vec![0f32; v.len()],
        vec![0f32; v.len()],
    ];
    for k in 0..d[2] {
        for j in 0..d[1] {
            for i in 0..d[0] {
                let c = [i, j, k];
                let mut gi = Vector3::zeros();
                for a in 0..3 {
                    if d[a] == 1 {
                        continue;
                    }
                    let mut lo = c;
                    let mut hi = c;
                    lo[a] = c[a].saturating_sub(1);
                    hi[a] = (c[a] + 1).min(d[a] - 1);
                    let span = (hi[a] - lo[a]) as f64 * v.spacing[a];
                    gi[a] = (v.get(hi[0], hi[1], hi[2]) - v.get(lo[0], lo[1], lo[2])) as f64 / span;
                }
                // Grid-axis derivatives (per mm) to world: the direction is orthonormal.
                let w = v.direction * gi;
                let n = v.index(i, j, k);
                g[0][n] = w.x as f32;
                g[1][n] = w.y as f32;
                g[2][n] = w.z as f32;
            }
        }
    }
    g
}

/// Intensity centroid (world) of a volume, values shifted to be non-negative.
fn centroid(v: &Volume) -> Vector3<f64> {
    let lo = v.data.iter().fold(f32::INFINITY, |a, &b| a.min(b)) as f64;
    let mut c = Vector3::zeros();
    let mut w = 0.0;
    for k in 0..v.dims[2] {
        for j in 0..v.dims[1] {
            for i in 0..v.dims[0] {
                let m = v.get(i, j, k) as f64 - lo;
                if m > 0.0 {
                    c += v.world([i as f64, j as f64, k as f64]) * m;
                    w += m;
                }
            }
        }
    }
    if w > 0.0 {
        c / w
    } else {
        v.world([
            (v.dims[0] - 1) as f64 / 2.0,
            (v.dims[1] - 1) as f64 / 2.0,
            (v.dims[2] - 1) as f64 / 2.0,
        ])
    }
}

/// The optimiser's state: local frame `E` (orthonormal, columns spanning the image space first),
/// linear part `L` (local), translation `tau` (local).
#[derive(Clone, Copy)]
struct State {
    l: Matrix3<f64>,
    tau: Vector3<f64>,
}

struct Frame {
    e: Matrix3<f64>,
    d: usize,
    center: Vector3<f64>,
}

impl Frame {
    fn transform(&self, s: &State) -> Transform {
        Transform {
            matrix: self.e * s.l * self.e.transpose(),
            center: self.center,
            translation: self.e * s.tau,
        }
    }

    fn n_params(&self, kind: TransformKind) -> usize {
        match (kind, self.d) {
            (TransformKind::Rigid, 2) => 3,
            (TransformKind::Rigid, _) => 6,
            (TransformKind::Affine, 2) => 6,
            (TransformKind::Affine, _) => 12,
        }
    }

    /// The state after a step `p` (see [`Frame::jacobian_row`] for the parameter order).
    fn step(&self, s: &State, kind: TransformKind, p: &DVector<f64>) -> State {
        let d = self.d;
        match kind {
            TransformKind::Rigid => {
                let w = if d == 2 {
                    Vector3::new(0.0, 0.0, p[0])
                } else {
                    Vector3::new(p[0], p[1], p[2])
                };
                let r = Rotation3::new(w);
                let mut tau = s.tau;
                for a in 0..d {
                    tau[a] += p[if d == 2 { 1 } else { 3 } + a];
                }
                State {
                    l: r.matrix() * s.l,
                    tau,
                }
            }
            TransformKind::Affine => {
                let mut l = s.l;
                let mut tau = s.tau;
                for a in 0..d {
                    for b in 0..d {
                        l[(a, b)] += p[a * d + b];
                    }
                    tau[a] += p[d * d + a];
                }
                State { l, tau }
            }
        }
    }

    /// Derivatives of the residual at local point `xi` with local moving gradient `gamma`.
    fn jacobian_row(
        &self,
        s: &State,
        kind: TransformKind,
        xi: &Vector3<f64>,
        gamma: &Vector3<f64>,
        row: &mut [f64],
    ) {
        let d = self.d;
        match kind {
            TransformKind::Rigid => {
                let y = s.l * xi;
                let c = y.cross(gamma);
                if d == 2 {
                    row[0] = c.z;
                    row[1] = gamma.x;
                    row[2] = gamma.y;
                } else {
                    row[..3].copy_from_slice(&[c.x, c.y, c.z]);
                    row[3..6].copy_from_slice(&[gamma.x, gamma.y, gamma.z]);
                }
            }
            TransformKind::Affine => {
                for a in 0..d {
                    for b in 0..d {
                        row[a * d + b] = gamma[a] * xi[b];
                    }
                    row[d * d + a] = gamma[a];
                }
            }
        }
    }
}

/// One pyramid level: fixed sample points (world) with values, and the moving image with its
/// gradient.
struct Level {
    points: Vec<(Vector3<f64>, f64)>,
    moving: Volume,
    grad: [Vec<f32>; 3],
}

impl Level {
    fn new(fixed: &Volume, moving: Volume) -> Self {
        let max_samples = 1usize << 19;
        let stride = {
            let mut s = 1usize;
            while fixed.len() / s.pow(if fixed.is_2d() { 2 } else { 3 }) > max_samples {
                s += 1;
            }
            s
        };
        let mut points = Vec::new();
        for k in (0..fixed.dims[2]).step_by(if fixed.is_2d() { 1 } else { stride }) {
            for j in (0..fixed.dims[1]).step_by(stride) {
                for i in (0..fixed.dims[0]).step_by(stride) {
                    points.push((
                        fixed.world([i as f64, j as f64, k as f64]),
                        fixed.get(i, j, k) as f64,
                    ));
                }
            }
        }
        let grad = world_gradient(&moving);
        Level {
            points,
            moving,
            grad,
        }
    }

    /// Mean squared residual over the overlap and its count.
    fn cost(&self, t: &Transform) -> (f64, usize) {
        let (mut s, mut n) = (0.0, 0usize);
        for (x, f) in &self.points {
            let q = self.moving.index_of(&t.apply(x));
            if inside(&self.moving, &q) {
                let [m] = sample_many(self.moving.dims, [&self.moving.data], &q);
                s += (m - f) * (m - f);
                n += 1;
            }
        }
        (if n > 0 { s / n as f64 } else { f64::INFINITY }, n)
    }

    /// Normal equations `J^T J`, `J^T r` at a state.
    fn normal_equations(
        &self,
        frame: &Frame,
        s: &State,
        kind: TransformKind,
    ) -> (DMatrix<f64>, DVector<f64>) {
        let np = frame.n_params(kind);
        let t = frame.transform(s);
        let mut h = DMatrix::zeros(np, np);
        let mut g = DVector::zeros(np);
        let mut row = vec![0.0; np];
        let et = frame.e.transpose();
        for (x, f) in &self.points {
            let q = self.moving.index_of(&t.apply(x));
            if !inside(&self.moving, &q) {
                continue;
            }
            let [m, gx, gy, gz] = sample_many(
                self.moving.dims,
                [
                    &self.moving.data,
                    &self.grad[0],
                    &self.grad[1],
                    &self.grad[2],
                ],
                &q,
            );
            let r = m - f;
            let gamma = et * Vector3::new(gx, gy, gz);
            let xi = et * (x - frame.center);
            frame.jacobian_row(s, kind, &xi, &gamma, &mut row);
            for a in 0..np {
                g[a] += row[a] * r;
                for b in a..np {
                    h[(a, b)] += row[a] * row[b];
                }
            }
        }
        for a in 0..np {
            for b in 0..a {
                h[(a, b)] = h[(b, a)];
            }
        }
        (h, g)
    }
}

/// Registers `moving` to `fixed` (both 2D or both 3D): see the module notes.
pub fn register(fixed: &Volume, moving: &Volume, p: &RegisterParams) -> Result<Registration> {
    if fixed.is_2d() != moving.is_2d() {
        return Err(ImageError::RegisterDimensions.into());
    }
    let is_2d = fixed.is_2d();
    let center = fixed.world([
        (fixed.dims[0] - 1) as f64 / 2.0,
        (fixed.dims[1] - 1) as f64 / 2.0,
        (fixed.dims[2] - 1) as f64 / 2.0,
    ]);
    let e = if is_2d {
        fixed.direction
    } else {
        Matrix3::identity()
    };
    let frame = Frame {
        e,
        d: if is_2d { 2 } else { 3 },
        center,
    };
    // The pyramids.
    let min_dim = |v: &Volume| {
        v.dims
            .iter()
            .filter(|&&n| n > 1)
            .copied()
            .min()
            .unwrap_or(1)
    };
    let levels = p.levels.unwrap_or_else(|| {
        let mut l = 1;
        let mut m = min_dim(fixed).min(min_dim(moving));
        while m / 2 >= 32 && l < 5 {
            m /= 2;
            l += 1;
        }
        l
    });
    let mut fixed_pyr = vec![fixed.clone()];
    let mut moving_pyr = vec![moving.clone()];
    for _ in 1..levels.max(1) {
        let f = downsample(fixed_pyr.last().unwrap_or(fixed));
        let m = downsample(moving_pyr.last().unwrap_or(moving));
        fixed_pyr.push(f);
        moving_pyr.push(m);
    }
    let mut state = State {
        l: Matrix3::identity(),
        tau: Vector3::zeros(),
    };
    if p.init_moments {
        let shift = centroid(moving) - centroid(fixed);
        let mut tau = frame.e.transpose() * shift;
        if is_2d {
            tau.z = 0.0;
        }
        state.tau = tau;
    }
    let finest_level = Level::new(fixed, moving.clone());
    let (mse_before, _) = finest_level.cost(&Transform::identity(center));
    let mut iterations = 0;
    let kinds: &[TransformKind] = match p.kind {
        TransformKind::Rigid => &[TransformKind::Rigid],
        TransformKind::Affine => &[TransformKind::Rigid, TransformKind::Affine],
    };
    for &kind in kinds {
        for lev in (0..fixed_pyr.len()).rev() {
            let level = if lev == 0 {
                None
            } else {
                Some(Level::new(&fixed_pyr[lev], moving_pyr[lev].clone()))
            };
            let level = level.as_ref().unwrap_or(&finest_level);
            iterations += optimise(level, &frame, &mut state, kind, p.max_iterations);
        }
    }
    let transform = frame.transform(&state);
    let (mse_after, overlap) = finest_level.cost(&transform);
    if overlap == 0 {
        return Err(ImageError::LostOverlap.into());
    }
    Ok(Registration {
        transform,
        mse_before,
        mse_after,
        iterations,
        levels: fixed_pyr.len(),
    })
}

/// Levenberg-Marquardt iterations at one level; returns the number of iterations.
fn optimise(
    level: &Level,
    frame: &Frame,
    state: &mut State,
    kind: TransformKind,
    max_iterations: usize,
) -> usize {
    let mut lambda = 1e-3;
    let (mut cost, mut overlap) = level.cost(&frame.transform(state));
    let mut it = 0;
    while it < max_iterations {
        it += 1;
        let (h, g) = level.normal_equations(frame, state, kind);
        let mut accepted = false;
        for _ in 0..8 {
            let mut a = h.clone();
            for i in 0..a.nrows() {
                a[(i, i)] += lambda * h[(i, i)].max(1e-12);
            }
            let Some(ch) = a.cholesky() else {
                lambda *= 10.0;
                continue;
            };
            let step = -ch.solve(&g);
            let trial = frame.step(state, kind, &step);
            let (c, n) = level.cost(&frame.transform(&trial));
            // Compare means over comparable overlaps (do not reward sliding out of view).
            if c < cost && n * 2 >= overlap {
                let rel = (cost - c) / cost.max(1e-30);
                *state = trial;
                cost = c;
                overlap = n;
                lambda = (lambda / 3.0).max(1e-7);
                accepted = true;
                if rel < 1e-6 || step.norm() < 1e-7 {
                    return it;
                }
                break;
            }
            lambda *= 4.0;
        }
        if !accepted {
            break;
        }
    }
    it
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth 2D or 3D test image: a few Gaussian blobs of different sizes (no symmetry).
    fn blobs(dims: [usize; 3], spacing: f64) -> Volume {
        let mut v = Volume::filled(dims, 0.0);
        v.spacing = [spacing; 3];
        let c: Vec<([f64; 3], f64, f64)> = vec![
            ([0.5, 0.5, 0.5], 0.22, 100.0),
            ([0.3, 0.6, 0.45], 0.08, 80.0),
            ([0.65, 0.35, 0.55], 0.1, -60.0),
            ([0.55, 0.7, 0.4], 0.06, 50.0),
        ];
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let p = [
                        i as f64 / dims[0] as f64,
                        j as f64 / dims[1] as f64,
                        if dims[2] > 1 {
                            k as f64 / dims[2] as f64
                        } else {
                            0.5
                        },
                    ];
                    let mut s = 0.0;
                    for (q, r, a) in &c {
                        let d2: f64 = (0..3).map(|x| (p[x] - q[x]).powi(2)).sum();
                        s += a * (-d2 / (2.0 * r * r)).exp();
                    }
                    v.set(i, j, k, s as f32);
                }
            }
        }
        v
    }

    fn moved(fixed: &Volume, t: &Transform) -> Volume {
        // moving(y) = fixed(t^-1(y)), so that moving(t(x)) = fixed(x).
        let mut out = fixed.clone();
        for k in 0..fixed.dims[2] {
            for j in 0..fixed.dims[1] {
                for i in 0..fixed.dims[0] {
                    let y = fixed.world([i as f64, j as f64, k as f64]);
                    let q = fixed.index_of(&t.apply_inverse(&y));
                    out.set(i, j, k, fixed.sample(q));
                }
            }
        }
        out
    }

    #[test]
    fn recovers_a_known_rigid_motion_in_2d_with_flipped_rows() {
        let mut f = blobs([96, 96, 1], 1.0);
        // The PNG convention: rows downward, world y upward.
        f.direction = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
        f.origin = [0.0, 95.0, 0.0];
        let c = f.world([47.5, 47.5, 0.0]);
        let truth = Transform {
            matrix: *Rotation3::from_axis_angle(&Vector3::z_axis(), 0.12).matrix(),
            center: c,
            translation: Vector3::new(3.0, -2.0, 0.0),
        };
        let m = moved(&f, &truth);
        let r = register(&f, &m, &RegisterParams::default()).unwrap();
        let t = r.transform;
        assert!(
            (t.angle_deg() - 0.12f64.to_degrees()).abs() < 0.2,
            "{}",
            t.angle_deg()
        );
        for x in [c, c + Vector3::new(30.0, 20.0, 0.0)] {
            assert!((t.apply(&x) - truth.apply(&x)).norm() < 0.3);
        }
        assert!(r.mse_after < 0.05 * r.mse_before);
        // The resampled moving image matches the fixed one inside.
        let back = resample(&m, &f, &t, 0.0);
        let mut worst = 0f32;
        for j in 20..76 {
            for i in 20..76 {
                worst = worst.max((back.get(i, j, 0) - f.get(i, j, 0)).abs());
            }
        }
        assert!(worst < 3.0, "{worst}");
    }

    #[test]
    fn recovers_a_known_rigid_motion_in_3d() {
        let f = blobs([40, 40, 40], 2.0);
        let c = f.world([19.5, 19.5, 19.5]);
        let truth = Transform {
            matrix: *Rotation3::new(Vector3::new(0.05, -0.08, 0.1)).matrix(),
            center: c,
            translation: Vector3::new(2.0, -3.0, 1.5),
        };
        let m = moved(&f, &truth);
        let r = register(&f, &m, &RegisterParams::default()).unwrap();
        for x in [c, c + Vector3::new(20.0, -15.0, 10.0)] {
            let e = (r.transform.apply(&x) - truth.apply(&x)).norm();
            assert!(e < 0.5, "{e}");
        }
    }

    #[test]
    fn affine_recovers_a_scaling_that_rigid_cannot() {
        let f = blobs([80, 80, 1], 1.0);
        let c = f.world([39.5, 39.5, 0.0]);
        let truth = Transform {
            matrix: Matrix3::new(1.08, 0.03, 0.0, -0.02, 0.95, 0.0, 0.0, 0.0, 1.0),
            center: c,
            translation: Vector3::new(1.0, 0.5, 0.0),
        };
        let m = moved(&f, &truth);
        let rigid = register(&f, &m, &RegisterParams::default()).unwrap();
        let affine = register(
            &f,
            &m,
            &RegisterParams {
                kind: TransformKind::Affine,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(affine.mse_after < 0.2 * rigid.mse_after);
        let x = c + Vector3::new(25.0, -20.0, 0.0);
        assert!((affine.transform.apply(&x) - truth.apply(&x)).norm() < 0.4);
    }

    #[test]
    fn downsample_keeps_the_world_extent_and_the_mean() {
        let f = blobs([9, 8, 1], 1.0);
        let d = downsample(&f);
        assert_eq!(d.dims, [5, 4, 1]);
        assert_eq!(d.spacing[0], 2.0);
        assert!((d.world([0.0, 0.0, 0.0]) - f.world([0.5, 0.5, 0.0])).norm() < 1e-12);
        let m = |v: &Volume| v.data.iter().map(|&x| x as f64).sum::<f64>() / v.len() as f64;
        // Even dimension 8 -> exact mean along y; x has a partial last block, so approximate.
        assert!((m(&d) - m(&f)).abs() < 2.0);
        assert!(register(&f, &blobs([5, 5, 5], 1.0), &RegisterParams::default()).is_err());
    }
}
