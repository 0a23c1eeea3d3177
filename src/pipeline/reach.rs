//! The refusal of a ventricle segmentation that touches the outer boundary (the box, the brain
//! mask or the image border): the meshed domain lies between the two surfaces, so where they
//! touch the mesh joins them into one, and the ventricle is no longer a hole of the domain (its
//! volume is lost). A crop too tight around enlarged ventricles does this; the remedy is a
//! larger crop (more margin around the ventricles) or, with a box, a smaller box margin.
//!
//! "Touches" is any of the `3^D - 1` neighbours of a ventricle voxel (a face, an edge or a
//! corner) outside the outer mask or outside the grid: at a corner the interpolated domain
//! already pinches to a point.

use super::scan::Segmented;
use super::{Outer, Scan, TrackConfig, TrackError};
use crate::image::{self, Connectivity, Volume};
use crate::{Error, Result};

/// The scans up to the first whose ventricles touch the outer boundary, with that scan's
/// refusal (bad input naming the scan, the time and the component) in place of `error`;
/// `segmented` and `error` (of [`super::scan::segment_all`]) unchanged when none does.
pub(super) fn refuse_reaching<const D: usize>(
    scans: &[Scan<D>],
    config: &TrackConfig,
    (mut segmented, error): (Vec<Segmented>, Option<Error>),
) -> (Vec<Segmented>, Option<Error>) {
    for (t, s) in segmented.iter().enumerate() {
        if let Err(e) = check_clear(s, config) {
            segmented.truncate(t);
            return (segmented, Some(super::track::at_time(e, t, &scans[t].name)));
        }
    }
    (segmented, error)
}

/// Refuses `s` when a ventricle voxel (of the segmentation or of the level set the mesh is
/// made from) touches a voxel outside the outer mask or the grid.
fn check_clear(s: &Segmented, config: &TrackConfig) -> Result<()> {
    let inside = s.ventricles.with_data(
        s.ventricles
            .data
            .iter()
            .zip(&s.phi.data)
            .map(|(&m, &p)| f32::from(u8::from(m > 0.5 || p < 0.0)))
            .collect(),
    );
    let Some((voxel, on_grid)) = first_touch(&inside, &s.outer) else {
        return Ok(());
    };
    let comps = image::components(&inside, Connectivity::Face);
    let label = comps.labels[inside.index(voxel[0], voxel[1], voxel[2])] as usize;
    let (outer, remedy) = describe(config, on_grid);
    Err(TrackError::VentricleTouchesOuter {
        component: label,
        components: comps.sizes.len(),
        voxels: comps.sizes.get(label.wrapping_sub(1)).copied().unwrap_or(0),
        voxel,
        outer,
        remedy,
    }
    .into())
}

/// The first ventricle voxel (in storage order) with a neighbour outside `outer`, and whether
/// that neighbour is on the grid (else the image border is what it touches).
fn first_touch(inside: &Volume, outer: &Volume) -> Option<([usize; 3], bool)> {
    let dims = inside.dims;
    // An axis of extent 1 (the depth of a 2D image) has no neighbours along it.
    let reach = |a: usize| if dims[a] > 1 { 1isize } else { 0 };
    let (rx, ry, rz) = (reach(0), reach(1), reach(2));
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                if inside.get(i, j, k) <= 0.0 {
                    continue;
                }
                for dz in -rz..=rz {
                    for dy in -ry..=ry {
                        for dx in -rx..=rx {
                            let q = [i as isize + dx, j as isize + dy, k as isize + dz];
                            match on_grid(q, dims) {
                                None => return Some(([i, j, k], false)),
                                Some([a, b, c]) if outer.get(a, b, c) <= 0.5 => {
                                    return Some(([i, j, k], true))
                                }
                                Some(_) => {}
                            }
                        }
                    }
                }
            }
        }
    }
    None
}

/// `q` as a voxel when it is on the grid.
fn on_grid(q: [isize; 3], dims: [usize; 3]) -> Option<[usize; 3]> {
    let mut v = [0usize; 3];
    for a in 0..3 {
        v[a] = usize::try_from(q[a]).ok().filter(|&x| x < dims[a])?;
    }
    Some(v)
}

/// What the ventricles touch, in words, and the remedy.
fn describe(config: &TrackConfig, on_grid: bool) -> (String, String) {
    let crop = "crop the scans with a larger margin around the ventricles";
    let b = &config.boundary;
    match (on_grid, b.outer) {
        (false, _) => ("the image border".into(), crop.into()),
        (true, Outer::Box) if b.box_margin > 1 => (
            format!("the box {} voxels inside the image border", b.box_margin),
            format!(
                "{crop}, or set a smaller [boundary] box_margin (now {}, at least 1)",
                b.box_margin
            ),
        ),
        (true, Outer::Box) => (
            format!("the box {} voxel inside the image border", b.box_margin),
            crop.into(),
        ),
        (true, Outer::Brain) => (
            "the brain mask".into(),
            format!(
                "{crop}, or bound the domain by a box ([boundary] outer = \"box\") with a margin \
                 clear of the ventricles"
            ),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 2D segmented scan of `n x n` pixels: the ventricle is the pixels of `vent`, the outer
    /// mask the box `margin` pixels inside the border.
    fn scan(n: usize, margin: usize, vent: impl Fn(usize, usize) -> bool) -> Segmented {
        let mut v = Volume::filled([n, n, 1], 0.0);
        let mut o = Volume::filled([n, n, 1], 0.0);
        for j in 0..n {
            for i in 0..n {
                v.set(i, j, 0, f32::from(u8::from(vent(i, j))));
                let in_box = (margin..n - margin).contains(&i) && (margin..n - margin).contains(&j);
                o.set(i, j, 0, f32::from(u8::from(in_box)));
            }
        }
        let phi = v.with_data(v.data.iter().map(|&m| 0.5 - m).collect());
        Segmented {
            image: v.clone(),
            ventricles: v.clone(),
            outer: o.clone(),
            phi: phi.clone(),
            psi: phi.clone(),
            domain: phi,
            threshold: 0.5,
            evolution: None,
            fronts: Vec::new(),
            registration: None,
        }
    }

    fn boxed() -> TrackConfig {
        let mut c = TrackConfig::default();
        c.boundary.outer = Outer::Box;
        c.boundary.box_margin = 2;
        c
    }

    #[test]
    fn a_ventricle_one_voxel_clear_of_the_box_passes_and_one_touching_it_is_refused() {
        // Box: pixels 2..=17 of 20. A ventricle up to pixel 16 leaves pixel 17 of domain.
        let clear = scan(20, 2, |i, j| (5..=16).contains(&i) && (8..=11).contains(&j));
        assert!(check_clear(&clear, &boxed()).is_ok());
        // Up to pixel 17: its neighbour 18 is outside the box.
        let touch = scan(20, 2, |i, j| (5..=17).contains(&i) && (8..=11).contains(&j));
        let e = check_clear(&touch, &boxed()).unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("component 1 of 1")
                && text.contains("(17, 8, 0)")
                && text.contains("52 voxels")
                && text.contains("box_margin (now 2"),
            "{text}"
        );
        assert_eq!(e.exit_code(), 2);
    }

    #[test]
    fn a_corner_contact_is_refused_and_names_the_component_that_touches() {
        // Part 1 (pixels 12..=15 x 3..=4) is clear of the box; part 2 (5..=9 x 5..=9) meets
        // the outside only at a corner: the outer mask's notch at (10, 10).
        let mut s = scan(20, 2, |i, j| {
            (12..=15).contains(&i) && (3..=4).contains(&j)
                || (5..=9).contains(&i) && (5..=9).contains(&j)
        });
        let notch = s.outer.index(10, 10, 0);
        s.outer.data[notch] = 0.0;
        let e = check_clear(&s, &boxed()).unwrap_err().to_string();
        assert!(
            e.contains("component 2 of 2") && e.contains("25 voxels") && e.contains("(9, 9, 0)"),
            "{e}"
        );
        s.outer.data[notch] = 1.0;
        assert!(check_clear(&s, &boxed()).is_ok());
    }

    #[test]
    fn the_image_border_is_named_when_the_outer_mask_reaches_it() {
        let mut s = scan(12, 0, |i, j| i <= 3 && (4..=6).contains(&j));
        s.outer.data.iter_mut().for_each(|v| *v = 1.0);
        let mut c = TrackConfig::default();
        c.boundary.outer = Outer::Brain;
        let e = check_clear(&s, &c).unwrap_err().to_string();
        assert!(
            e.contains("the image border") && e.contains("(0, 4, 0)"),
            "{e}"
        );
    }

    #[test]
    fn refusal_keeps_the_scans_before_the_first_that_touches() {
        let ok = scan(20, 2, |i, j| (6..=12).contains(&i) && (6..=12).contains(&j));
        let bad = scan(20, 2, |i, j| (6..=17).contains(&i) && (6..=12).contains(&j));
        let mk = |t: f64| Scan::<2>::new(format!("scan{t}"), t, Volume::filled([20, 20, 1], 0.0));
        let scans = vec![mk(0.0).unwrap(), mk(1.0).unwrap(), mk(2.0).unwrap()];
        let (kept, err) = refuse_reaching(&scans, &boxed(), (vec![ok.clone(), bad, ok], None));
        assert_eq!(kept.len(), 1);
        let e = err.expect("a refusal");
        assert_eq!(e.exit_code(), 2);
        let text = e.to_string();
        assert!(text.contains("scan1") && text.contains("time 1"), "{text}");
    }
}
