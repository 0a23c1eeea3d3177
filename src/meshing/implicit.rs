//! Implicit domains for 3D meshing: a level set `phi` with `phi < 0` inside, as a trait so that
//! analytic shapes (exact, for tests) and grid volumes (trilinear, in practice) feed the same
//! mesher.

use super::MeshingError;
use crate::geometry::Point;
use crate::image::Volume;
use nalgebra::Matrix3;

/// A level set function in world coordinates: negative inside the domain, positive outside,
/// ideally a signed distance (world units) near the zero level.
pub trait LevelSet: Sync {
    /// The value at `x`.
    fn eval(&self, x: &Point<3>) -> f64;
    /// An axis-aligned box `(lo, hi)` that contains the whole domain `phi < 0`.
    fn bounds(&self) -> (Point<3>, Point<3>);
}

/// A level set given by a closure and a bounding box (analytic domains).
pub struct FnLevelSet<F> {
    /// The function, negative inside.
    pub f: F,
    /// Lower corner of a box containing the domain.
    pub lo: Point<3>,
    /// Upper corner.
    pub hi: Point<3>,
}

impl<F: Fn(&Point<3>) -> f64 + Sync> LevelSet for FnLevelSet<F> {
    fn eval(&self, x: &Point<3>) -> f64 {
        (self.f)(x)
    }
    fn bounds(&self) -> (Point<3>, Point<3>) {
        (self.lo, self.hi)
    }
}

/// The ball of radius `r` around `c`, as an exact signed distance.
pub fn sphere(c: Point<3>, r: f64) -> FnLevelSet<impl Fn(&Point<3>) -> f64 + Sync> {
    let d = Point::<3>::repeat(r);
    FnLevelSet {
        f: move |x: &Point<3>| (x - c).norm() - r,
        lo: c - d,
        hi: c + d,
    }
}

/// The axis-aligned ellipsoid with semi-axes `r` around `c`. The value is the scaled radial
/// function `(|(x - c) / r| - 1) * min(r)`: exact zero level, close to a distance near it.
pub fn ellipsoid(c: Point<3>, r: Point<3>) -> FnLevelSet<impl Fn(&Point<3>) -> f64 + Sync> {
    let m = r.min();
    FnLevelSet {
        f: move |x: &Point<3>| ((x - c).component_div(&r).norm() - 1.0) * m,
        lo: c - r,
        hi: c + r,
    }
}

/// The domain of `outer` with the domain of `cavity` removed: `max(outer, -cavity)`.
pub struct Difference<'a> {
    /// The outer domain.
    pub outer: &'a dyn LevelSet,
    /// The cavity taken out of it.
    pub cavity: &'a dyn LevelSet,
}

impl LevelSet for Difference<'_> {
    fn eval(&self, x: &Point<3>) -> f64 {
        self.outer.eval(x).max(-self.cavity.eval(x))
    }
    fn bounds(&self) -> (Point<3>, Point<3>) {
        self.outer.bounds()
    }
}

/// The union of two domains: `min(a, b)` (e.g. the brain tissue and the ventricles it holds).
pub struct Union<'a>(pub &'a dyn LevelSet, pub &'a dyn LevelSet);

impl LevelSet for Union<'_> {
    fn eval(&self, x: &Point<3>) -> f64 {
        self.0.eval(x).min(self.1.eval(x))
    }
    fn bounds(&self) -> (Point<3>, Point<3>) {
        let (a, b) = (self.0.bounds(), self.1.bounds());
        (a.0.inf(&b.0), a.1.sup(&b.1))
    }
}

/// Where a region `inner` (a level set sampled on its grid, negative inside) reaches the
/// outside of `outer`: the first grid point one step out of `inner` that lies outside `outer`
/// as well, and how many there are. There the region's surface would be part of the outer
/// boundary, which a second region meshed inside the first (the CSF in the tissue) cannot
/// have at any lattice size. Points beyond the grid count as outside `inner`.
pub fn region_reaches_outside(outer: &dyn LevelSet, inner: &Volume) -> Option<(Point<3>, usize)> {
    let [nx, ny, nz] = inner.dims;
    let mut first = None;
    let mut count = 0;
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                if inner.get(i, j, k) > 0.0 {
                    continue;
                }
                let at = [i as i64, j as i64, k as i64];
                for axis in 0..3 {
                    for step in [-1i64, 1] {
                        let mut q = at;
                        q[axis] += step;
                        let in_grid = (0..3).all(|a| q[a] >= 0 && (q[a] as usize) < inner.dims[a]);
                        if in_grid && inner.get(q[0] as usize, q[1] as usize, q[2] as usize) <= 0.0
                        {
                            continue;
                        }
                        let x = inner.world([q[0] as f64, q[1] as f64, q[2] as f64]);
                        if outer.eval(&x) > 0.0 {
                            count += 1;
                            first.get_or_insert(x);
                        }
                    }
                }
            }
        }
    }
    first.map(|x| (x, count))
}

/// A level set sampled on a [`Volume`] (negative inside, world units), interpolated
/// trilinearly. Outside the grid the domain is cut by the grid's box, so the mesh never leaves
/// the image.
pub struct GridLevelSet<'a> {
    vol: &'a Volume,
    /// World to continuous grid index: `ijk = inv * (x - origin)`.
    inv: Matrix3<f64>,
    /// Smallest voxel size, to turn index distances into world distances.
    hmin: f64,
}

impl<'a> GridLevelSet<'a> {
    /// Wraps a volume of level set values. Errors when the volume is empty, not 3D, or has a
    /// singular direction matrix or a non-positive spacing.
    pub fn new(vol: &'a Volume) -> crate::Result<Self> {
        if vol.is_empty() || vol.dims.iter().any(|&n| n < 2) {
            return Err(MeshingError::GridTooSmall { dims: vol.dims }.into());
        }
        if vol.data.len() != vol.dims.iter().product::<usize>() {
            return Err(MeshingError::DataLength.into());
        }
        if vol.spacing.iter().any(|&s| !(s > 0.0 && s.is_finite())) {
            return Err(MeshingError::BadSpacing {
                spacing: vol.spacing,
            }
            .into());
        }
        let m = vol.direction * Matrix3::from_diagonal(&Point::<3>::from(vol.spacing));
        let inv = m.try_inverse().ok_or(MeshingError::SingularDirection)?;
        let hmin = vol.spacing.iter().cloned().fold(f64::INFINITY, f64::min);
        Ok(GridLevelSet { vol, inv, hmin })
    }

    /// Trilinear value at continuous index `g` (clamped to the grid).
    fn sample(&self, g: [f64; 3]) -> f64 {
        let d = self.vol.dims;
        let mut i0 = [0usize; 3];
        let mut t = [0f64; 3];
        for a in 0..3 {
            let x = g[a].clamp(0.0, (d[a] - 1) as f64);
            let f = (x.floor() as usize).min(d[a] - 2);
            i0[a] = f;
            t[a] = x - f as f64;
        }
        let v = |i: usize, j: usize, k: usize| {
            self.vol.data[(i0[0] + i) + d[0] * ((i0[1] + j) + d[1] * (i0[2] + k))] as f64
        };
        let lerp = |a: f64, b: f64, s: f64| a + (b - a) * s;
        let c00 = lerp(v(0, 0, 0), v(1, 0, 0), t[0]);
        let c10 = lerp(v(0, 1, 0), v(1, 1, 0), t[0]);
        let c01 = lerp(v(0, 0, 1), v(1, 0, 1), t[0]);
        let c11 = lerp(v(0, 1, 1), v(1, 1, 1), t[0]);
        lerp(lerp(c00, c10, t[1]), lerp(c01, c11, t[1]), t[2])
    }
}

impl LevelSet for GridLevelSet<'_> {
    fn eval(&self, x: &Point<3>) -> f64 {
        let g = self.inv * (x - Point::<3>::from(self.vol.origin));
        let d = self.vol.dims;
        // Signed distance (in index units, scaled to world by the smallest voxel) to the box
        // [0, n - 1]^3 of grid indices: the domain is intersected with the image.
        let mut outside: f64 = 0.0;
        let mut inside = f64::INFINITY;
        for a in 0..3 {
            let hi = (d[a] - 1) as f64;
            let e = (-g[a]).max(g[a] - hi);
            if e > 0.0 {
                outside += e * e;
            }
            inside = inside.min(-e);
        }
        let box_sd = if outside > 0.0 {
            outside.sqrt()
        } else {
            -inside
        } * self.hmin;
        self.sample([g[0], g[1], g[2]]).max(box_sd)
    }

    fn bounds(&self) -> (Point<3>, Point<3>) {
        let mut lo = Point::<3>::repeat(f64::INFINITY);
        let mut hi = Point::<3>::repeat(f64::NEG_INFINITY);
        for c in 0..8 {
            let ijk = [
                if c & 1 == 0 {
                    0.0
                } else {
                    (self.vol.dims[0] - 1) as f64
                },
                if c & 2 == 0 {
                    0.0
                } else {
                    (self.vol.dims[1] - 1) as f64
                },
                if c & 4 == 0 {
                    0.0
                } else {
                    (self.vol.dims[2] - 1) as f64
                },
            ];
            let w = self.vol.world(ijk);
            lo = lo.inf(&w);
            hi = hi.sup(&w);
        }
        (lo, hi)
    }
}

/// The level set of a volume that is either a mask or already a level set: a volume with a
/// negative value is taken as a level set (`phi < 0` inside, world units) and returned as is;
/// otherwise it is a mask (`value > 0.5` inside) and its signed distance is returned.
/// An empty or full mask is bad input.
pub fn volume_level_set(vol: &Volume) -> crate::Result<std::borrow::Cow<'_, Volume>> {
    if vol.data.iter().any(|&v| v < 0.0) {
        return Ok(std::borrow::Cow::Borrowed(vol));
    }
    let inside = vol.data.iter().filter(|&&v| v > 0.5).count();
    if inside == 0 {
        return Err(MeshingError::EmptyMask.into());
    }
    crate::levelset::signed_distance(vol)
        .map(std::borrow::Cow::Owned)
        .ok_or_else(|| MeshingError::FullMask.into())
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// A ball of radius `r` about `c` as a signed distance on a 20^3 grid of spacing 0.5.
    pub(in crate::meshing) fn ball_grid(c: Point<3>, r: f64) -> Volume {
        let mut v = Volume::filled([20, 20, 20], 0.0);
        v.spacing = [0.5; 3];
        for k in 0..20 {
            for j in 0..20 {
                for i in 0..20 {
                    let x = v.world([i as f64, j as f64, k as f64]);
                    v.set(i, j, k, ((x - c).norm() - r) as f32);
                }
            }
        }
        v
    }

    #[test]
    fn a_region_that_pokes_out_of_the_domain_is_found_where_it_does() {
        let domain = sphere(Point::<3>::repeat(5.0), 4.0);
        // Well inside: nothing.
        let inside = ball_grid(Point::<3>::repeat(5.0), 2.0);
        assert_eq!(region_reaches_outside(&domain, &inside), None);
        // Centred 3.5 from the domain's centre, radius 1.5: out by one unit along +x.
        let c = Point::<3>::new(8.5, 5.0, 5.0);
        let poking = ball_grid(c, 1.5);
        let (x, n) = region_reaches_outside(&domain, &poking).expect("pokes out");
        assert!(n > 0);
        assert!(
            domain.eval(&x) > 0.0 && (x - c).norm() <= 1.5 + 0.5 + 1e-9,
            "{x}"
        );
        // The union with the domain has the region's surface as part of its boundary there,
        // which the same region shifted inward by 2 does not.
        let shifted = ball_grid(Point::<3>::new(6.5, 5.0, 5.0), 1.5);
        assert_eq!(region_reaches_outside(&domain, &shifted), None);
        // A region cut by its grid's border, inside a domain that goes on beyond it: inside.
        let big = sphere(Point::<3>::repeat(5.0), 50.0);
        let at_border = ball_grid(Point::<3>::new(0.0, 5.0, 5.0), 2.0);
        assert_eq!(region_reaches_outside(&big, &at_border), None);
    }

    #[test]
    fn grid_level_set_interpolates_a_linear_field_exactly() {
        // phi = x + 2y - z + 10 sampled on a 5^3 grid with spacing 0.5 is reproduced exactly
        // by trilinear interpolation inside the box (where it exceeds the box's own distance).
        let mut v = Volume::filled([5, 5, 5], 0.0);
        v.spacing = [0.5; 3];
        v.origin = [1.0, -1.0, 0.0];
        let f = |p: &Point<3>| p.x + 2.0 * p.y - p.z + 10.0;
        for k in 0..5 {
            for j in 0..5 {
                for i in 0..5 {
                    let w = v.world([i as f64, j as f64, k as f64]);
                    let idx = v.index(i, j, k);
                    v.data[idx] = f(&w) as f32;
                }
            }
        }
        let g = GridLevelSet::new(&v).unwrap();
        for p in [
            Point::<3>::new(1.3, -0.2, 1.1),
            Point::<3>::new(2.9, 0.9, 0.1),
        ] {
            assert!((g.eval(&p) - f(&p)).abs() < 1e-5, "{p:?}");
        }
        // Outside the box the value is positive however negative the field is.
        let far = Point::<3>::new(-5.0, -5.0, 20.0);
        assert!(f(&far) < 0.0 && g.eval(&far) > 0.0);
        let (lo, hi) = g.bounds();
        assert!((lo - Point::<3>::new(1.0, -1.0, 0.0)).norm() < 1e-12);
        assert!((hi - Point::<3>::new(3.0, 1.0, 2.0)).norm() < 1e-12);
    }
}
