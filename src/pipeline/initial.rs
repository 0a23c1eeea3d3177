//! The initial mesh of the first time, the one part of the run that differs by dimension:
//! constrained Delaunay triangles from the resampled boundary loops in 2D, isosurface stuffing
//! of the domain level set in 3D.

use super::{Segmented, TrackConfig, TrackError};
use crate::boundary;
use crate::geometry::{Dim, Dimension, Mesh, Surface};
use crate::levelset;
use crate::meshing::{
    self, GridLevelSet, MeshingError, RegionMode, StuffingOptions, TriangulateOptions,
};
use crate::{Error, Result};

/// The initial mesh, the boundary surface whose points are carried to the later times, the
/// mesh vertex of every surface point, and a line for the log.
pub struct InitialMesh<const D: usize> {
    /// The mesh of the first time.
    pub mesh: Mesh<D>,
    /// Its boundary and interfaces, as carried to the later times.
    pub surface: Surface<D>,
    /// The mesh vertex of every surface point.
    pub vertex_of: Vec<u32>,
    /// How it was made, for the log and the report.
    pub note: String,
}

/// Makes the initial mesh in dimension `D`.
pub trait Mesher<const D: usize>
where
    Dim<D>: Dimension<D>,
{
    /// The initial mesh of the first time `t0`.
    fn initial_mesh(config: &TrackConfig, t0: &Segmented) -> Result<InitialMesh<D>>;
}

impl Mesher<2> for Dim<2> {
    fn initial_mesh(config: &TrackConfig, t0: &Segmented) -> Result<InitialMesh<2>> {
        let (b, m) = (&config.boundary, &config.mesh);
        let h = b.spacing_or(levelset::min_spacing(&t0.phi));
        let mut loops = boundary::loops_of(&levelset::contour::<2>(&t0.psi, 0.0)?)?;
        loops.extend(boundary::loops_of(&levelset::contour::<2>(&t0.phi, 0.0)?)?);
        // Resampled at the spacing, with narrow gaps kept open (a septum just cut, a ventricle near the
        // outline): the boundary vertices are prescribed, so a gap much narrower than the
        // spacing would force flat triangles across it.
        let apart = boundary::resample_spaced_apart(&Surface::from_loops(&loops)?, h)?;
        // Outer boundaries counter-clockwise, ventricles (holes) clockwise.
        let surface = meshing::Domain::orient_loops(&Surface::from_loops(&apart.loops)?)?;
        let opts = TriangulateOptions {
            min_angle: m.min_angle,
            max_area: m.size.map(TriangulateOptions::area_for_size),
            grade: m.grade(2),
            regions: m.regions,
            ..TriangulateOptions::default()
        };
        let r = meshing::triangulate(&surface, &opts)?;
        let apart_note = match apart.moved {
            0 => String::new(),
            n => format!(
                "; {n} boundary vertices moved apart (at most {:.3}) to keep gaps {:.3} open",
                apart.largest_move,
                boundary::MIN_GAP * h
            ),
        };
        let note = format!(
            "initial mesh (constrained Delaunay, min angle {}, size {:.3}{apart_note}): {} vertices, \
             {} triangles; {} cells below the minimum angle (forced by the input), {} cells \
             with only prescribed vertices",
            m.min_angle,
            r.size,
            r.mesh.n_points(),
            r.mesh.n_cells(),
            r.small_angles.len(),
            r.all_prescribed.len()
        );
        Ok(InitialMesh {
            vertex_of: (0..r.input_points as u32).collect(),
            mesh: r.mesh,
            surface,
            note,
        })
    }
}

impl Mesher<3> for Dim<3> {
    fn initial_mesh(config: &TrackConfig, t0: &Segmented) -> Result<InitialMesh<3>> {
        let m = &config.mesh;
        let h = m
            .size
            .unwrap_or_else(|| 2.0 * levelset::min_spacing(&t0.domain));
        let opts = StuffingOptions {
            size: h,
            split_prescribed: true,
            grade: m.grade(3),
            ..StuffingOptions::default()
        };
        // Holes: the domain level set (the max of both, taken on the grid); CSF: the outer
        // boundary with the ventricles as a second region.
        let (outer, inner) = match m.regions {
            RegionMode::Holes => (GridLevelSet::new(&t0.domain)?, None),
            RegionMode::Csf => (
                GridLevelSet::new(&t0.psi)?,
                Some(GridLevelSet::new(&t0.phi)?),
            ),
        };
        let ventricles = inner.as_ref().map(|g| (g, &t0.phi));
        let mesh =
            meshing::stuff_with_ventricles(&outer, ventricles, m.regions, &opts).map_err(|e| {
                match e {
                    Error::Meshing(MeshingError::CsfReachesOutside { faces, near }) => {
                        TrackError::CsfReachesOutside { faces, near }.into()
                    }
                    e => e,
                }
            })?;
        let (surface, vertex_of) = boundary::mesh_boundary(&mesh)?;
        let note = format!(
            "initial mesh (isosurface stuffing, lattice {h:.3}): {} vertices, {} tetrahedra, {} \
             boundary and interface vertices",
            mesh.n_points(),
            mesh.n_cells(),
            vertex_of.len()
        );
        Ok(InitialMesh {
            mesh,
            surface,
            vertex_of,
            note,
        })
    }
}
