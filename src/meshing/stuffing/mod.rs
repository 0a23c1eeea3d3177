//! Isosurface stuffing (Labelle and Shewchuk, SIGGRAPH 2007): fills the domain `phi < 0` of a
//! level set with tetrahedra cut from a body-centred cubic (BCC) lattice.
//!
//! The lattice has the corners of cubes of side `h` and their centres as vertices; its
//! tetrahedra join two neighbouring centres (a *black* edge of length `h`) to two corners of the
//! square face between them (another black edge); the four other edges are *red* (length
//! `h sqrt(3) / 2`). The algorithm:
//! 1. evaluates `phi` at the lattice vertices and finds a *cut point* on every edge whose
//!    endpoints have strictly opposite signs;
//! 2. *snaps* (warps) every lattice vertex that a cut point comes closer to than `alpha` times
//!    the edge length (`alpha_long` for black, `alpha_short` for red edges) onto the closest
//!    such cut point, where its value becomes zero;
//! 3. fills each lattice tetrahedron with the stencil of its sign pattern; quadrilateral faces
//!    shared by two lattice tetrahedra are split by rules that depend on the face alone (the
//!    paper's parity rule for faces across a black edge), so neighbours agree.
//!
//! With the paper's parameters every dihedral angle lies between about 10.7 and 164.8 degrees,
//! for any level set (the bound holds for any cut point positions the rules allow).
//!
//! With a grade, the lattice is the graded BCC lattice of [`super::graded`]: uniform within a
//! band along the surface, so the stencils, the snapping and the bound above apply there
//! unchanged, and coarser by octree levels inside, where the lattice and transition cells are
//! of a few fixed shapes with dihedral angles in [`TRANSITION_MIN_DIHEDRAL`] to
//! [`TRANSITION_MAX_DIHEDRAL`] degrees (measured over every transition pattern).

mod cut;
mod fill;
mod lattice;
mod stencils;
#[cfg(test)]
mod tests;

use super::implicit::{Difference, LevelSet};
use super::{MeshingError, CSF, TISSUE};
use crate::geometry::{Mesh, Point};
use crate::Result;
use cut::State;
use lattice::{graded_lattice, support, Lattice};

/// Parameters of [`stuff`].
#[derive(Debug, Clone, PartialEq)]
pub struct StuffingOptions {
    /// Lattice spacing `h` (world units): the cube side, the length of the black edges.
    pub size: f64,
    /// Snapping threshold on black (long) edges, as a fraction of the edge length.
    pub alpha_long: f64,
    /// Snapping threshold on red (short) edges.
    pub alpha_short: f64,
    /// Split interior edges so that no cell keeps all four vertices on the boundary (where an
    /// edge split can avoid it), as FEMWARP needs a free vertex in every cell.
    pub split_prescribed: bool,
    /// Refuse lattices with more vertices than this (memory guard).
    pub max_lattice_vertices: usize,
    /// Grading: inside the domain the cell size may grow as `size + grade * d` with the
    /// distance `d` to the surface, in octree levels of the BCC lattice (cells of `size 2^l`);
    /// 0 gives the uniform lattice. Near the surface the lattice stays uniform, so the
    /// boundary, and the cells on it, are those of the uniform lattice.
    pub grade: f64,
}

impl Default for StuffingOptions {
    fn default() -> Self {
        StuffingOptions {
            size: 1.0,
            alpha_long: ALPHA_LONG,
            alpha_short: ALPHA_SHORT,
            split_prescribed: false,
            max_lattice_vertices: 200_000_000,
            grade: 0.0,
        }
    }
}

/// The paper's black-edge threshold for the uniform lattice (dihedral angles in
/// `[10.7, 164.8]` degrees).
pub const ALPHA_LONG: f64 = 0.24462;
/// The paper's red-edge threshold for the uniform lattice.
pub const ALPHA_SHORT: f64 = 0.41189;

/// The smallest dihedral angle of the cells of a graded lattice that no surface touches
/// (degrees): lattice cells of every level and the transition cells between levels, a finite
/// set of shapes, measured over every transition pattern. It is above the uniform stencils'
/// 10.7, so a graded mesh keeps the uniform bounds.
pub const TRANSITION_MIN_DIHEDRAL: f64 = 30.0;
/// The largest dihedral angle of those cells (degrees), measured: 180 - atan(1 / sqrt 2).
pub const TRANSITION_MAX_DIHEDRAL: f64 = 144.7357;

/// The most octree levels a graded lattice uses: its largest cells are `2^5 = 32` times the
/// boundary's (and the lattice's margin grows with them).
pub const MAX_GRADED_LEVELS: u32 = 5;

/// The number of coarser levels worth building for `opts.grade` over a domain of extent `ext`:
/// the size `h 2^l` must be reachable at half the smallest extent.
fn graded_levels(opts: &StuffingOptions, ext: &Point<3>) -> u32 {
    if opts.grade.is_nan() || opts.grade <= 0.0 {
        return 0;
    }
    let reach = 1.0 + opts.grade * 0.5 * ext.min() / opts.size;
    (reach.log2().floor().max(0.0) as u32).min(MAX_GRADED_LEVELS)
}

/// Fills the domain `phi < 0` with tetrahedra by isosurface stuffing on a uniform BCC lattice
/// of spacing `opts.size`. The boundary vertices (those on the zero level) get
/// `boundary_id > 0`.
///
/// Errors (bad input): a non-positive or non-finite size, a lattice size larger than the
/// domain, a domain with no inside (empty mask), or a lattice beyond `max_lattice_vertices`.
pub fn stuff(phi: &dyn LevelSet, opts: &StuffingOptions) -> Result<Mesh<3>> {
    check_grade(opts)?;
    let levels = graded_levels(opts, &(phi.bounds().1 - phi.bounds().0));
    finish(stuff_levels(phi, opts, levels)?, opts)
}

/// Fills the domain `outer < 0` with two labelled regions sharing a conforming interface:
/// region [`TISSUE`] where `inner > 0`, region [`CSF`] (the ventricles) where `inner < 0`, the same
/// labels as the 2D mesher's.
/// Both regions are stuffed on one lattice with one snapping pass, so the interface is made of
/// the same triangles on both sides; its vertices, like the outer boundary's, get
/// `boundary_id > 0` (one id per connected component).
///
/// Each region's cells come from the single-region stencils, so the single-region angle bounds
/// hold for them, except where a cut quad could not be split the same way from both sides:
/// there a Steiner point cones both prisms (counted in the cells' quality, not proven). With a
/// grade, both surfaces lie in the uniform band and the regions coarsen away from them.
/// Errors as [`stuff`], and when the two surfaces cross the same lattice edge (closer than
/// about one lattice cell: use a smaller size).
pub fn stuff_regions(
    outer: &dyn LevelSet,
    inner: &dyn LevelSet,
    opts: &StuffingOptions,
) -> Result<Mesh<3>> {
    check_grade(opts)?;
    let levels = graded_levels(opts, &(outer.bounds().1 - outer.bounds().0));
    stuff_regions_levels(outer, inner, opts, levels)
}

/// [`stuff_regions`] on the lattice with `levels` octree levels above the finest.
fn stuff_regions_levels(
    outer: &dyn LevelSet,
    inner: &dyn LevelSet,
    opts: &StuffingOptions,
    levels: u32,
) -> Result<Mesh<3>> {
    let lattice = Lattice::around(outer, opts, levels)?;
    let tissue = Difference {
        outer,
        cavity: inner,
    };
    let csf = Intersection(outer, inner);
    let (st, a, b) = if levels == 0 {
        let st = State::new_regions(&lattice, outer, inner, opts, None)?;
        let a = st.fill(&st.sign, &st.sign2, &tissue)?;
        let b = st.fill(&st.sign2, &st.sign, &csf)?;
        (st, a, b)
    } else {
        // Both surfaces in the uniform band.
        let graded = graded_lattice(&lattice, levels, opts, &[outer, inner]);
        let (used, fine) = support(&lattice, &graded);
        let st = State::new_regions(&lattice, outer, inner, opts, Some((&used, &fine)))?;
        let a = st.fill_graded(&graded, &fine, &st.sign, &st.sign2, &tissue)?;
        let b = st.fill_graded(&graded, &fine, &st.sign2, &st.sign, &csf)?;
        (st, a, b)
    };
    let mut regions = vec![TISSUE; a.cells.len()];
    regions.resize(a.cells.len() + b.cells.len(), CSF);
    let mut cells = a.cells;
    cells.extend(b.cells);
    let mut steiner = a.steiner;
    steiner.extend(b.steiner);
    finish(st.into_mesh(cells, &steiner, Some(regions))?, opts)
}

/// The stuffed mesh as asked: with its all-prescribed cells split when
/// `opts.split_prescribed`.
fn finish(mesh: Mesh<3>, opts: &StuffingOptions) -> Result<Mesh<3>> {
    if opts.split_prescribed {
        super::split::split_prescribed_cells(&mesh)
    } else {
        Ok(mesh)
    }
}

/// Stuffing on the lattice with `levels` octree levels above the finest (0: uniform).
fn stuff_levels(phi: &dyn LevelSet, opts: &StuffingOptions, levels: u32) -> Result<Mesh<3>> {
    let lattice = Lattice::around(phi, opts, levels)?;
    if levels == 0 {
        let mut st = State::new(&lattice, phi);
        st.snap(opts, None);
        let filled = st.fill(&st.sign, &[], phi)?;
        st.into_mesh(filled.cells, &filled.steiner, None)
    } else {
        let graded = graded_lattice(&lattice, levels, opts, &[phi]);
        let (mut st, fine_vertex) = State::new_graded(&lattice, phi, &graded);
        st.snap(opts, Some(&fine_vertex));
        let filled = st.fill_graded(&graded, &fine_vertex, &st.sign, &[], phi)?;
        st.into_mesh(filled.cells, &filled.steiner, None)
    }
}

/// A grade must be finite and non-negative.
fn check_grade(opts: &StuffingOptions) -> Result<()> {
    if opts.grade >= 0.0 && opts.grade.is_finite() {
        Ok(())
    } else {
        Err(MeshingError::Grade { grade: opts.grade }.into())
    }
}

/// The intersection of two domains: `max(a, b)`.
struct Intersection<'a>(&'a dyn LevelSet, &'a dyn LevelSet);

impl LevelSet for Intersection<'_> {
    fn eval(&self, x: &Point<3>) -> f64 {
        self.0.eval(x).max(self.1.eval(x))
    }
    fn bounds(&self) -> (Point<3>, Point<3>) {
        self.0.bounds()
    }
}
