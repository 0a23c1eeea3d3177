//! The 3D initial mesh of the tissue and its ventricles: the one place that decides how the
//! ventricles enter a stuffed mesh, as a cavity or as a CSF region, for the command line and
//! the pipeline alike.

use super::implicit::{region_reaches_outside, Difference, GridLevelSet, LevelSet, Union};
use super::stuffing::{stuff, stuff_regions, StuffingOptions};
use super::{MeshingError, RegionMode};
use crate::geometry::Mesh;
use crate::image::Volume;
use crate::Result;

/// Fills the domain `outer < 0` with tetrahedra, with the ventricles (their level set on its
/// grid, and that grid) as `regions` says:
/// - [`RegionMode::Holes`]: a cavity, the tissue `outer` less the ventricles is stuffed;
/// - [`RegionMode::Csf`]: a second region sharing a conforming interface with the tissue
///   ([`stuff_regions`] of the union of `outer` and the ventricles, so a tissue outline that
///   leaves the ventricles out works as well).
///
/// Without ventricles, `outer` alone is stuffed in either mode.
///
/// Errors: those of [`stuff`] and [`stuff_regions`], and, for a CSF region, ventricles that
/// reach the outside of `outer` ([`MeshingError::CsfReachesOutside`], bad input): their
/// surface would be part of the outer boundary, which no lattice size can mesh.
pub fn stuff_with_ventricles(
    outer: &dyn LevelSet,
    ventricles: Option<(&GridLevelSet, &Volume)>,
    regions: RegionMode,
    opts: &StuffingOptions,
) -> Result<Mesh<3>> {
    let Some((inner, grid)) = ventricles else {
        return stuff(outer, opts);
    };
    match regions {
        RegionMode::Holes => stuff(
            &Difference {
                outer,
                cavity: inner,
            },
            opts,
        ),
        RegionMode::Csf => {
            if let Some((x, faces)) = region_reaches_outside(outer, grid) {
                return Err(MeshingError::CsfReachesOutside {
                    faces,
                    near: [x.x, x.y, x.z],
                }
                .into());
            }
            stuff_regions(&Union(outer, inner), inner, opts)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Point;
    use crate::meshing::implicit::tests::ball_grid;
    use crate::meshing::{sphere, CSF, TISSUE};

    fn opts() -> StuffingOptions {
        StuffingOptions {
            size: 0.8,
            ..Default::default()
        }
    }

    #[test]
    fn ventricles_become_a_cavity_or_a_csf_region() {
        let outer = sphere(Point::<3>::repeat(5.0), 4.0);
        let vol = ball_grid(Point::<3>::repeat(5.0), 1.5);
        let inner = GridLevelSet::new(&vol).unwrap();
        let v = Some((&inner, &vol));
        // Without ventricles, or with them as holes: what stuffing gives directly.
        let alone = stuff_with_ventricles(&outer, None, RegionMode::Csf, &opts()).unwrap();
        assert_eq!(alone, stuff(&outer, &opts()).unwrap());
        let holes = stuff_with_ventricles(&outer, v, RegionMode::Holes, &opts()).unwrap();
        let d = Difference {
            outer: &outer,
            cavity: &inner,
        };
        assert_eq!(holes, stuff(&d, &opts()).unwrap());
        assert_eq!(holes.boundary_id.iter().max(), Some(&2));
        // As a CSF region: both labels, the tissue's volume that of the cavity mesh.
        let csf = stuff_with_ventricles(&outer, v, RegionMode::Csf, &opts()).unwrap();
        assert!(csf.regions.contains(&TISSUE) && csf.regions.contains(&CSF));
        let (vt, vh) = (csf.measure(Some(TISSUE)), holes.measure(None));
        assert!((vt - vh).abs() < 0.02 * vh, "{vt} vs {vh}");
    }

    #[test]
    fn a_csf_region_reaching_outside_is_refused() {
        let outer = sphere(Point::<3>::repeat(5.0), 4.0);
        let vol = ball_grid(Point::<3>::new(8.5, 5.0, 5.0), 1.5);
        let inner = GridLevelSet::new(&vol).unwrap();
        let e = stuff_with_ventricles(&outer, Some((&inner, &vol)), RegionMode::Csf, &opts())
            .unwrap_err();
        let crate::Error::Meshing(MeshingError::CsfReachesOutside { faces, near }) = e else {
            panic!("{e}");
        };
        assert!(faces > 0);
        assert!(outer.eval(&Point::<3>::from(near)) > 0.0);
        assert_eq!(e.exit_code(), 2);
        assert!(e
            .to_string()
            .starts_with("the ventricles reach the outside of the domain ("));
        // As a cavity the same ventricles are cut out of the tissue.
        let holes = stuff_with_ventricles(&outer, Some((&inner, &vol)), RegionMode::Holes, &opts());
        assert!(holes.is_ok());
    }
}
