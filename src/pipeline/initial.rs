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
        let h = m.size_3d(levelset::min_spacing(&t0.domain));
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

#[cfg(test)]
mod tests {
    use super::super::track::initial_mesh;
    use super::super::Scan;
    use super::*;
    use crate::image::Volume;

    /// The first scan of a 2 mm brain (the crops' voxel) of `dims` voxels: the outer mask all
    /// but a border of two voxels, the ventricles the voxels `(i, j, k)` where `inside`.
    fn scan(dims: [usize; 3], inside: impl Fn([f64; 3]) -> bool) -> Segmented {
        let mut outer = Volume::filled(dims, 0.0);
        outer.spacing = [2.0; 3];
        let mut ventricles = outer.clone();
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let brain = [(i, 0), (j, 1), (k, 2)]
                        .iter()
                        .all(|&(x, a)| x >= 2 && x + 2 < dims[a]);
                    outer.set(i, j, k, f32::from(u8::from(brain)));
                    let v = inside([i as f64, j as f64, k as f64]);
                    ventricles.set(i, j, k, f32::from(u8::from(v)));
                }
            }
        }
        let phi = levelset::signed_distance(&ventricles).expect("ventricles are not empty");
        let psi = levelset::signed_distance(&outer).expect("the brain is not empty");
        // The meshed domain: inside the brain, outside the ventricles.
        let domain = psi.with_data(
            psi.data
                .iter()
                .zip(&phi.data)
                .map(|(a, b)| a.max(-b))
                .collect(),
        );
        Segmented {
            image: outer.clone(),
            ventricles,
            outer,
            phi,
            psi,
            domain,
            threshold: 0.5,
            evolution: None,
            fronts: Vec::new(),
            registration: None,
        }
    }

    /// The boundary components of the default initial mesh and of the segmentation's domain.
    fn components(t0: &Segmented) -> (usize, usize) {
        let init = <Dim<3> as Mesher<3>>::initial_mesh(&TrackConfig::default(), t0).unwrap();
        let seg = levelset::contour::<3>(&t0.domain, 0.0).unwrap();
        (init.surface.components().1, seg.components().1)
    }

    #[test]
    fn default_mesh_keeps_apart_two_parts_two_voxels_apart() {
        // Two ventricle balls of radius 4.5 voxels whose spheres are two voxels apart, each
        // about one voxel from the brain surface, at three sub-voxel offsets of the lattice:
        // the brain surface and both ventricle walls. The former default, the uniform lattice
        // of two voxels, merges them (measured: one or two components instead of three).
        for off in [0.25, 0.5, 0.75] {
            let (r, gap, x0) = (4.5, 2.0, 12.0 + off);
            let c = [
                [x0 - r - gap / 2.0, 12.3, 11.7],
                [x0 + r + gap / 2.0, 12.6, 12.1],
            ];
            let ball = |p: [f64; 3], c: [f64; 3]| {
                (0..3).map(|a| (p[a] - c[a]).powi(2)).sum::<f64>().sqrt() < r
            };
            let t0 = scan([26, 24, 24], |p| ball(p, c[0]) || ball(p, c[1]));
            assert_eq!(components(&t0), (3, 3), "offset {off}");
        }
    }

    #[test]
    fn default_mesh_resolves_a_part_two_voxels_thick() {
        // A slab two voxels thick beside a block: both walls are kept.
        let block =
            |p: [f64; 3], lo: [f64; 3], hi: [f64; 3]| (0..3).all(|a| p[a] >= lo[a] && p[a] < hi[a]);
        let t0 = scan([24, 18, 18], |p| {
            block(p, [5.0, 5.0, 5.0], [7.0, 13.0, 13.0])
                || block(p, [12.0, 5.0, 5.0], [18.0, 13.0, 13.0])
        });
        assert_eq!(components(&t0), (3, 3));
    }

    /// Two balls joined by a staircase neck, face-connected voxels along the diagonal `x = y`
    /// (a thin horn seen obliquely): the lattice of one voxel pinches the neck (measured: 3
    /// boundary components for the segmentation's 2), half a voxel keeps it.
    fn staircase_neck() -> Segmented {
        let ball = |p: [f64; 3], c: [f64; 3]| {
            (0..3).map(|a| (p[a] - c[a]).powi(2)).sum::<f64>().sqrt() < 3.5
        };
        scan([30, 30, 24], |p| {
            let (i, j) = (p[0] as i64, p[1] as i64);
            let stair = (9..=21).contains(&i) && (j == i || j == i + 1) && p[2] as i64 == 12;
            ball(p, [7.0, 7.5, 12.0]) || ball(p, [22.5, 22.5, 12.0]) || stair
        })
    }

    #[test]
    fn a_thin_neck_the_default_lattice_pinches_is_meshed_at_a_finer_one() {
        let t0 = staircase_neck();
        let n_seg = levelset::contour::<3>(&t0.domain, 0.0)
            .unwrap()
            .components()
            .1;
        assert_eq!(n_seg, 2);
        let scan = Scan::<3>::new("neck.nii.gz", 0.0, t0.image.clone()).unwrap();
        // A size the scenario sets is kept: the mismatch is refused, naming the time.
        let mut set = TrackConfig::default();
        set.mesh.size = Some(2.0);
        let e = initial_mesh(&set, &scan, &t0, 3)
            .err()
            .expect("one voxel pinches the neck");
        assert!(
            e.to_string()
                .contains("time 3: the new mesh's boundary has 3 components"),
            "{e}"
        );
        assert_eq!(e.exit_code(), 2);
        // The default size is halved until the mesh has the segmentation's components.
        let init = initial_mesh(&TrackConfig::default(), &scan, &t0, 3).unwrap();
        assert_eq!(init.surface.components().1, n_seg);
        assert!(init.note.contains("halved 1 times"), "{}", init.note);
    }
}
