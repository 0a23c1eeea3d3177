//! Simplex Jacobians and the dimension-specific kernel.

use super::{Jacobian, Point};

/// What a boundary facet (a simplex of `D` vertices) is, and so how a boundary is written and
/// checked: closed polylines in 2D, a triangle surface in 3D.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FacetShape {
    /// A segment: the boundary is made of closed polylines (VTK lines, OBJ `l`).
    Segment,
    /// A triangle: the boundary is a triangle surface (VTK polygons, OBJ `f`).
    Triangle,
}

/// Marker type for the spatial dimension `D`; [`Dimension`] is implemented for `Dim<2>` and
/// `Dim<3>` only, so generic code states `where Dim<D>: Dimension<D>`.
#[derive(Debug, Clone, Copy, Default)]
pub struct Dim<const D: usize>;

/// The few formulas that differ between triangles (`D = 2`) and tetrahedra (`D = 3`), so that
/// generic code never asks which dimension it is in.
pub trait Dimension<const D: usize>: Send + Sync + 'static {
    /// Vertices per cell, `D + 1`.
    const CELL_VERTICES: usize;
    /// VTK cell type code of the cell (5 = triangle, 10 = tetrahedron).
    const VTK_CELL: u8;
    /// VTK cell type code of a boundary facet (3 = line, 5 = triangle).
    const VTK_FACET: u8;
    /// Local vertex indices of the `D + 1` facets of a cell; facet `i` is opposite vertex `i` and
    /// is ordered so that its orientation points out of a positively oriented cell.
    const FACETS: &'static [&'static [usize]];
    /// Local vertex index pairs of the edges of a cell.
    const EDGES: &'static [[usize; 2]];
    /// What a boundary facet is: a segment or a triangle.
    const FACET_SHAPE: FacetShape;
    /// Local vertex index pairs of the edges of a facet: the segment itself, or the three sides
    /// of a triangle in facet order.
    const FACET_EDGES: &'static [[usize; 2]];

    /// Determinant of a `D x D` matrix.
    fn det(a: &Jacobian<D>) -> f64;
    /// Cofactor matrix `cof(A) = det(A) A^-T`, the derivative of `det A` with respect to `A`.
    fn cofactor(a: &Jacobian<D>) -> Jacobian<D>;
    /// Inverse of the Jacobian `W` of the equilateral reference simplex with unit edges.
    fn reference_inverse() -> Jacobian<D>;
    /// Determinant of `W`.
    fn reference_det() -> f64;
    /// Signed measure (area, volume) of the simplex with Jacobian `a`: `det(a) / D!`.
    fn measure_from_det(det: f64) -> f64;
    /// `d^(-2/D)` for `d > 0`: the power of a Jacobian determinant that makes `|A|^2` scale-free
    /// (the mean ratio's normalisation).
    fn det_scale(d: f64) -> f64;
    /// The smallest and largest angle of the simplex with corners `x`, in degrees: the interior
    /// angles of a triangle, the dihedral angles of a tetrahedron.
    fn angle_range(x: &[Point<D>]) -> (f64, f64);

    /// Normal (unnormalised) of facet `f` of the points `p`, outward for the orientation
    /// convention of [`super::Surface`]: the segment's right-hand normal, the triangle's cross
    /// product (length twice its area).
    fn facet_normal(p: &[Point<D>], f: &[u32]) -> Point<D>;
    /// Signed measure of the simplex spanned by the origin and facet `f` of the points `p`;
    /// summed over a closed surface it is the measure the surface encloses.
    fn cone_measure(p: &[Point<D>], f: &[u32]) -> f64;
    /// Pushes the oriented `(D - 2)`-faces (ridges) of facet `f` as `(key, key, sign)`: the
    /// point of a segment's end (second key `u32::MAX`; -1 at the start, +1 at the end), the
    /// sorted ends of a triangle's side (+1 when the side runs from the smaller index). On a
    /// closed, consistently oriented surface every key appears twice with opposite signs.
    fn facet_ridges(f: &[u32], out: &mut Vec<(u32, u32, i8)>);

    /// The interpolant of a grid cell's corner values at local coordinates `t` (the first `D`
    /// entries, in `[0, 1]`), with its gradient in local coordinates: bilinear on a square,
    /// piecewise linear on the six Kuhn tetrahedra of a cube (the interpolant whose zero set
    /// marching tetrahedra extracts). `corner(bits)` is the value at the corner whose axis-`a`
    /// coordinate is bit `a` of `bits`.
    fn cell_interpolant(t: &[f64; 3], corner: impl Fn(usize) -> f64) -> (f64, Point<D>);
}

impl Dimension<2> for Dim<2> {
    const CELL_VERTICES: usize = 3;
    const VTK_CELL: u8 = 5;
    const VTK_FACET: u8 = 3;
    // Edge opposite vertex i, counter-clockwise around a counter-clockwise triangle.
    const FACETS: &'static [&'static [usize]] = &[&[1, 2], &[2, 0], &[0, 1]];
    const EDGES: &'static [[usize; 2]] = &[[0, 1], [1, 2], [2, 0]];
    const FACET_SHAPE: FacetShape = FacetShape::Segment;
    const FACET_EDGES: &'static [[usize; 2]] = &[[0, 1]];

    #[inline]
    fn det(a: &Jacobian<2>) -> f64 {
        a[(0, 0)] * a[(1, 1)] - a[(0, 1)] * a[(1, 0)]
    }
    #[inline]
    fn cofactor(a: &Jacobian<2>) -> Jacobian<2> {
        Jacobian::<2>::new(a[(1, 1)], -a[(1, 0)], -a[(0, 1)], a[(0, 0)])
    }
    #[inline]
    fn reference_inverse() -> Jacobian<2> {
        // W = [[1, 1/2], [0, sqrt(3)/2]].
        let s = 3f64.sqrt();
        Jacobian::<2>::new(1.0, -1.0 / s, 0.0, 2.0 / s)
    }
    #[inline]
    fn reference_det() -> f64 {
        3f64.sqrt() / 2.0
    }
    #[inline]
    fn measure_from_det(det: f64) -> f64 {
        det / 2.0
    }
    #[inline]
    fn det_scale(d: f64) -> f64 {
        1.0 / d
    }
    fn angle_range(x: &[Point<2>]) -> (f64, f64) {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for i in 0..3 {
            let a = x[(i + 1) % 3] - x[i];
            let b = x[(i + 2) % 3] - x[i];
            let ang = angle_between(&a, &b);
            lo = lo.min(ang);
            hi = hi.max(ang);
        }
        (lo, hi)
    }

    #[inline]
    fn facet_normal(p: &[Point<2>], f: &[u32]) -> Point<2> {
        let t = p[f[1] as usize] - p[f[0] as usize];
        Point::<2>::new(t[1], -t[0])
    }
    #[inline]
    fn cone_measure(p: &[Point<2>], f: &[u32]) -> f64 {
        let (a, b) = (p[f[0] as usize], p[f[1] as usize]);
        0.5 * (a[0] * b[1] - b[0] * a[1])
    }
    #[inline]
    fn facet_ridges(f: &[u32], out: &mut Vec<(u32, u32, i8)>) {
        out.push((f[0], u32::MAX, -1));
        out.push((f[1], u32::MAX, 1));
    }

    fn cell_interpolant(t: &[f64; 3], corner: impl Fn(usize) -> f64) -> (f64, Point<2>) {
        let mut val = 0.0;
        let mut g = Point::<2>::zeros();
        for c in 0..4 {
            let mut w = 1.0;
            let mut dw = [1.0f64; 2];
            for (a, &ta) in t.iter().enumerate().take(2) {
                let (wa, da) = if (c >> a) & 1 == 1 {
                    (ta, 1.0)
                } else {
                    (1.0 - ta, -1.0)
                };
                for (b, d) in dw.iter_mut().enumerate() {
                    *d *= if a == b { da } else { wa };
                }
                w *= wa;
            }
            let f = corner(c);
            val += w * f;
            for a in 0..2 {
                g[a] += dw[a] * f;
            }
        }
        (val, g)
    }
}

impl Dimension<3> for Dim<3> {
    const CELL_VERTICES: usize = 4;
    const VTK_CELL: u8 = 10;
    const VTK_FACET: u8 = 5;
    // Face opposite vertex i, counter-clockwise seen from outside a positive tetrahedron.
    const FACETS: &'static [&'static [usize]] = &[&[1, 2, 3], &[0, 3, 2], &[0, 1, 3], &[0, 2, 1]];
    const EDGES: &'static [[usize; 2]] = &[[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]];
    const FACET_SHAPE: FacetShape = FacetShape::Triangle;
    const FACET_EDGES: &'static [[usize; 2]] = &[[0, 1], [1, 2], [2, 0]];

    #[inline]
    fn det(a: &Jacobian<3>) -> f64 {
        a[(0, 0)] * (a[(1, 1)] * a[(2, 2)] - a[(1, 2)] * a[(2, 1)])
            - a[(0, 1)] * (a[(1, 0)] * a[(2, 2)] - a[(1, 2)] * a[(2, 0)])
            + a[(0, 2)] * (a[(1, 0)] * a[(2, 1)] - a[(1, 1)] * a[(2, 0)])
    }
    #[inline]
    fn cofactor(a: &Jacobian<3>) -> Jacobian<3> {
        // Column j of cof(A) is the cross product of the other two columns of A.
        let c0 = a.column(1).cross(&a.column(2));
        let c1 = a.column(2).cross(&a.column(0));
        let c2 = a.column(0).cross(&a.column(1));
        Jacobian::<3>::from_columns(&[c0, c1, c2])
    }
    #[inline]
    fn reference_inverse() -> Jacobian<3> {
        // W = [[1, 1/2, 1/2], [0, sqrt(3)/2, sqrt(3)/6], [0, 0, sqrt(2/3)]].
        let s3 = 3f64.sqrt();
        let s2 = 2f64.sqrt();
        Jacobian::<3>::new(
            1.0,
            -1.0 / s3,
            -1.0 / (s2 * s3),
            0.0,
            2.0 / s3,
            -1.0 / (s2 * s3),
            0.0,
            0.0,
            s3 / s2,
        )
    }
    #[inline]
    fn reference_det() -> f64 {
        // (sqrt(3)/2) * sqrt(2/3) = 1/sqrt(2).
        1.0 / 2f64.sqrt()
    }
    #[inline]
    fn measure_from_det(det: f64) -> f64 {
        det / 6.0
    }
    #[inline]
    fn det_scale(d: f64) -> f64 {
        let r = inverse_cbrt(d);
        r * r
    }
    fn angle_range(x: &[Point<3>]) -> (f64, f64) {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        // The dihedral angle at edge (i, j) is pi minus the angle between the outward normals
        // of the two faces that share the edge; a face normal is the gradient of the
        // barycentric coordinate of the opposite vertex (up to a positive factor).
        let a = jacobian(x);
        let Some(inv) = a.try_inverse() else {
            return (0.0, 180.0);
        };
        // Gradients of barycentric coordinates 1..3 are the rows of A^-1; that of 0 is minus
        // their sum. Outward normal of the face opposite k is minus that gradient.
        let mut g: Vec<Point<3>> = (0..3).map(|r| inv.row(r).transpose()).collect();
        let g0 = -g.iter().fold(Point::<3>::zeros(), |s, v| s + v);
        g.insert(0, g0);
        for i in 0..4 {
            for j in i + 1..4 {
                // Faces opposite i and j share the edge made of the other two vertices.
                let cos = -(g[i].dot(&g[j])) / (g[i].norm() * g[j].norm());
                let ang = cos.clamp(-1.0, 1.0).acos().to_degrees();
                lo = lo.min(ang);
                hi = hi.max(ang);
            }
        }
        (lo, hi)
    }

    #[inline]
    fn facet_normal(p: &[Point<3>], f: &[u32]) -> Point<3> {
        let (a, b, c) = (p[f[0] as usize], p[f[1] as usize], p[f[2] as usize]);
        let (u, v) = (b - a, c - a);
        Point::<3>::new(
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        )
    }
    #[inline]
    fn cone_measure(p: &[Point<3>], f: &[u32]) -> f64 {
        let (a, b, c) = (p[f[0] as usize], p[f[1] as usize], p[f[2] as usize]);
        // a . (b x c) / 6
        (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
            + a[2] * (b[0] * c[1] - b[1] * c[0]))
            / 6.0
    }
    #[inline]
    fn facet_ridges(f: &[u32], out: &mut Vec<(u32, u32, i8)>) {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            out.push((a.min(b), a.max(b), if a < b { 1 } else { -1 }));
        }
    }

    fn cell_interpolant(t: &[f64; 3], corner: impl Fn(usize) -> f64) -> (f64, Point<3>) {
        // The tetrahedron holding the point is the one whose path 0 -> e_a -> e_a + e_b ->
        // (1,1,1) follows the fractional coordinates in decreasing order.
        let mut order = [0usize, 1, 2];
        order.sort_by(|&a, &b| t[b].total_cmp(&t[a]));
        let b1 = 1usize << order[0];
        let b2 = b1 | (1 << order[1]);
        let f = [corner(0), corner(b1), corner(b2), corner(7)];
        let mut g = Point::<3>::zeros();
        g[order[0]] = f[1] - f[0];
        g[order[1]] = f[2] - f[1];
        g[order[2]] = f[3] - f[2];
        let val = f[0]
            + t[order[0]] * g[order[0]]
            + t[order[1]] * g[order[1]]
            + t[order[2]] * g[order[2]];
        (val, g)
    }
}

/// `d^(-1/3)` for `d > 0` within a few ulp: a first guess from the bits of `d` (a third of its
/// exponent, negated), then four Newton steps on `r^-3 = d`, which need no division. The
/// libm `cbrt` took a tenth of feasible Newton's time in 3D; this is twice its throughput.
#[inline]
fn inverse_cbrt(d: f64) -> f64 {
    if !d.is_normal() {
        return 1.0 / d.cbrt();
    }
    let mut r = f64::from_bits(0x553E_F0FF_289D_D796_u64.wrapping_sub(d.to_bits() / 3));
    for _ in 0..4 {
        r = r * (4.0 - d * (r * r * r)) * (1.0 / 3.0);
    }
    r
}

/// The Jacobian `A = [x1 - x0, ..., xD - x0]` of the simplex with corners `x`.
#[inline]
pub fn jacobian<const D: usize>(x: &[Point<D>]) -> Jacobian<D> {
    debug_assert_eq!(x.len(), D + 1);
    Jacobian::<D>::from_fn(|r, c| x[c + 1][r] - x[0][r])
}

/// Signed measure (area or volume) of the simplex with corners `x`; positive when the simplex
/// is positively oriented (counter-clockwise triangle, right-handed tetrahedron).
#[inline]
pub fn simplex_measure<const D: usize>(x: &[Point<D>]) -> f64
where
    Dim<D>: Dimension<D>,
{
    <Dim<D>>::measure_from_det(<Dim<D>>::det(&jacobian(x)))
}

/// Jacobian determinant of the cell `cell` (its `D + 1` point indices) of `points`: twice the
/// area, six times the volume; positive for a positively oriented cell.
#[inline]
pub fn cell_det<const D: usize>(points: &[Point<D>], cell: &[u32]) -> f64
where
    Dim<D>: Dimension<D>,
{
    // Fixed size 4 covers D = 2 and 3; only the first D + 1 entries are meaningful.
    let mut x = [Point::<D>::zeros(); 4];
    for (k, &v) in cell.iter().enumerate() {
        x[k] = points[v as usize];
    }
    <Dim<D>>::det(&jacobian(&x[..D + 1]))
}

/// The validity test of every stage: a cell is inverted when its determinant is not positive
/// (zero, negative, or NaN from a non-finite point).
#[inline]
pub fn is_inverted<const D: usize>(points: &[Point<D>], cell: &[u32]) -> bool
where
    Dim<D>: Dimension<D>,
{
    cell_det(points, cell).partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
}

/// Points of the simplex with corners `corners` at the barycentric weights of denominator `n`
/// (`corners.len()` weights `w_k / n`, summing to 1), in lexicographic order of the weights:
/// `sum_k corners[k] * (w_k / n)`, accumulated from the first corner.
pub fn barycentric_lattice<const D: usize>(corners: &[Point<D>], n: usize) -> Vec<Point<D>> {
    fn fill<const D: usize>(
        corners: &[Point<D>],
        n: usize,
        w: &mut Vec<usize>,
        left: usize,
        out: &mut Vec<Point<D>>,
    ) {
        if w.len() + 1 == corners.len() {
            w.push(left);
            let mut p = corners[0] * (w[0] as f64 / n as f64);
            for (c, &wk) in corners.iter().zip(w.iter()).skip(1) {
                p += c * (wk as f64 / n as f64);
            }
            out.push(p);
            w.pop();
            return;
        }
        for a in 0..=left {
            w.push(a);
            fill(corners, n, w, left - a, out);
            w.pop();
        }
    }
    let mut out = Vec::new();
    if !corners.is_empty() {
        fill(
            corners,
            n,
            &mut Vec::with_capacity(corners.len()),
            n,
            &mut out,
        );
    }
    out
}

/// The smallest and largest angle of a simplex, in degrees: the interior angles of a triangle,
/// the dihedral angles of a tetrahedron (as VTK's `MinAngle` and `MinDihedralAngle`).
pub fn simplex_angles<const D: usize>(x: &[Point<D>]) -> (f64, f64)
where
    Dim<D>: Dimension<D>,
{
    <Dim<D>>::angle_range(x)
}

fn angle_between<const D: usize>(a: &Point<D>, b: &Point<D>) -> f64 {
    let c = a.dot(b) / (a.norm() * b.norm());
    c.clamp(-1.0, 1.0).acos().to_degrees()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn equilateral<const D: usize>() -> Vec<Point<D>>
    where
        Dim<D>: Dimension<D>,
    {
        // Columns of W are the edges from vertex 0 of the reference simplex.
        let w = <Dim<D>>::reference_inverse().try_inverse().unwrap();
        let mut x = vec![Point::<D>::zeros()];
        for c in 0..D {
            x.push(w.column(c).into_owned());
        }
        x
    }

    fn check_reference<const D: usize>(ideal: f64)
    where
        Dim<D>: Dimension<D>,
    {
        let x = equilateral::<D>();
        for i in 0..=D {
            for j in i + 1..=D {
                assert!(((x[i] - x[j]).norm() - 1.0).abs() < 1e-14, "edge {i}-{j}");
            }
        }
        let w = jacobian(&x);
        assert!((<Dim<D>>::det(&w) - <Dim<D>>::reference_det()).abs() < 1e-14);
        let (lo, hi) = simplex_angles(&x);
        assert!(
            (lo - ideal).abs() < 1e-9 && (hi - ideal).abs() < 1e-9,
            "{lo} {hi}"
        );
    }

    fn check_cofactor<const D: usize>()
    where
        Dim<D>: Dimension<D>,
    {
        let a = Jacobian::<D>::from_fn(|r, c| ((r * 7 + c * 3) % 5) as f64 + 0.3 * r as f64 - 0.1);
        let det = <Dim<D>>::det(&a);
        let cof = <Dim<D>>::cofactor(&a);
        // A^T cof(A) = det(A) I.
        let id = a.transpose() * cof / det;
        assert!((id - Jacobian::<D>::identity()).norm() < 1e-12);
        let expect = a.try_inverse().unwrap().transpose() * det;
        assert!((cof - expect).norm() < 1e-12 * (1.0 + expect.norm()));
    }

    #[test]
    fn inverse_cbrt_is_within_a_few_ulp_of_libm() {
        let mut worst: f64 = 0.0;
        for e in -1070..1020 {
            for m in [1.0, 1.1, 1.5, 2.0, 2.9, 3.7, 5.3, 7.99] {
                let d = m * 2f64.powi(e);
                if d <= 0.0 || !d.is_finite() {
                    continue;
                }
                let want = 1.0 / d.cbrt();
                worst = worst.max(((inverse_cbrt(d) - want) / want).abs());
            }
        }
        assert!(worst < 8.0 * f64::EPSILON, "relative error {worst:e}");
        assert_eq!(inverse_cbrt(1.0), 1.0);
        assert!((inverse_cbrt(8.0) - 0.5).abs() <= f64::EPSILON);
    }
    #[test]
    fn barycentric_lattice_is_the_nested_loops_bit_for_bit() {
        let t = [
            Point::<3>::new(0.1, 0.7, -1.3),
            Point::<3>::new(2.2, 0.3, 0.9),
            Point::<3>::new(-0.4, 1.9, 0.6),
        ];
        let mut want = Vec::new();
        for a in 0..=4usize {
            for b in 0..=(4 - a) {
                let c = 4 - a - b;
                let mut p = t[0] * (a as f64 / 4.0) + t[1] * (b as f64 / 4.0);
                p += t[2] * (c as f64 / 4.0);
                want.push(p);
            }
        }
        assert_eq!(barycentric_lattice(&t, 4), want);
        let s = [Point::<2>::new(0.3, -1.1), Point::<2>::new(1.7, 0.2)];
        let want: Vec<Point<2>> = (0..=4usize)
            .map(|a| s[0] * (a as f64 / 4.0) + s[1] * ((4 - a) as f64 / 4.0))
            .collect();
        assert_eq!(barycentric_lattice(&s, 4), want);
    }

    #[test]
    fn cell_validity() {
        let p = [
            Point::<2>::new(0.0, 0.0),
            Point::<2>::new(1.0, 0.0),
            Point::<2>::new(0.0, 1.0),
            Point::<2>::new(f64::NAN, 0.0),
        ];
        assert_eq!(cell_det(&p, &[0, 1, 2]), 1.0);
        assert!(!is_inverted(&p, &[0, 1, 2]));
        assert!(is_inverted(&p, &[0, 2, 1]));
        assert!(is_inverted(&p, &[0, 1, 1]));
        assert!(is_inverted(&p, &[0, 1, 3]));
    }

    #[test]
    fn reference_simplex_is_equilateral() {
        check_reference::<2>(60.0);
        check_reference::<3>((1f64 / 3.0).acos().to_degrees());
    }

    #[test]
    fn determinants_of_known_matrices() {
        let a2 = Jacobian::<2>::new(3.0, 1.0, -2.0, 4.0);
        assert_eq!(<Dim<2>>::det(&a2), 14.0);
        let a3 = Jacobian::<3>::new(2.0, 0.0, 1.0, 1.0, 3.0, 2.0, 1.0, 1.0, 1.0);
        assert_eq!(<Dim<3>>::det(&a3), 2.0 * (3.0 - 2.0) + (1.0 - 3.0));
    }

    #[test]
    fn cofactor_is_derivative_of_det() {
        check_cofactor::<2>();
        check_cofactor::<3>();
    }

    #[test]
    fn facets_point_outward() {
        // The centroid of the cell lies on the negative side of every facet's orientation.
        // An interior point appended to an outward facet lies on its inner side: a positive
        // triangle in 2D, a negative tetrahedron in 3D (the face is counter-clockwise seen from
        // outside).
        fn check<const D: usize>(sign: f64)
        where
            Dim<D>: Dimension<D>,
        {
            let x = equilateral::<D>();
            let c = x.iter().fold(Point::<D>::zeros(), |s, p| s + p) / (D + 1) as f64;
            for f in <Dim<D>>::FACETS {
                let mut y: Vec<Point<D>> = f.iter().map(|&i| x[i]).collect();
                y.push(c);
                let m = simplex_measure(&y);
                assert!(sign * m > 0.0, "facet {f:?}: {m}");
            }
        }
        check::<2>(1.0);
        check::<3>(-1.0);
    }
}
