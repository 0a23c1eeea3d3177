//! Topology control of the ventricle front from one time to the next: the scenario's
//! `[boundary] topology`, and the topology-preserving evolution of its `"preserve"` policy.
//!
//! The preserving evolution follows Han, Xu and Prince (IEEE TPAMI 2003): the front moves from
//! the previous time's inside toward the current segmentation, but a voxel changes side only
//! when it is a *simple point*, one whose change keeps the number of components, cavities
//! and tunnels of the inside and of the outside. The inside is 8-connected and the outside
//! 4-connected in 2D, 26- and 6-connected in 3D (a dual pair, so that the digital topology
//! is well defined). Where the segmentation's topology differs from the previous time's (a
//! septum opened, two horns merged, a horn vanished) the preserved front stops short of it;
//! [`Preserved`] says where and by how much.

use crate::image::Volume;

/// What happens when a ventricle component splits, merges, vanishes or appears between two
/// times: the scenario's `[boundary] topology`.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Topology {
    /// Remesh from the current time's level set at the event, transfer what is tracked to the
    /// new mesh and go on (the mesh generation grows by one).
    #[default]
    Adapt,
    /// Keep the first scan's topology: the front changes side only at simple points.
    Preserve,
}

/// The front after a topology-preserving evolution toward a target mask.
#[derive(Debug, Clone)]
pub struct Preserved {
    /// The inside (1) and outside (0), of the start's topology.
    pub mask: Volume,
    /// Passes over the front until no voxel could change.
    pub passes: usize,
    /// Voxels where the preserved front and the target differ.
    pub differ: usize,
    /// Voxels of the target that differed from the start.
    pub start_differ: usize,
    /// Where they differ: the grid-index bounding box (low and high corner, inclusive) and the
    /// centroid, in voxel indices; `None` when they agree.
    pub region: Option<([usize; 3], [usize; 3], [f64; 3])>,
}

/// The neighbourhood of a voxel as a 3x3x3 block (the middle slice only in 2D), index
/// `dx + 3 dy + 9 dz` with offsets in `0..3`.
type Block = [bool; 27];

/// Whether the centre of `block` is a simple point: changing it keeps the topology of the
/// inside (full connectivity) and the outside (face connectivity). Han, Xu and Prince's
/// topological numbers: one full-connected inside component among the neighbours, and one
/// face-connected outside component among the neighbours (the 18-neighbourhood in 3D) that is
/// face-adjacent to the centre.
pub fn is_simple(block: &Block, is_2d: bool) -> bool {
    let zr: &[usize] = if is_2d { &[1] } else { &[0, 1, 2] };
    let cells: Vec<usize> = zr
        .iter()
        .flat_map(|&z| (0..9).map(move |xy| xy + 9 * z))
        .filter(|&i| i != 13)
        .collect();
    let fg = count_components(block, &cells, true, false, |_| true);
    if fg != 1 {
        return false;
    }
    // The outside: the 18-neighbourhood (no corners) in 3D, the 8-neighbourhood in 2D, and
    // only the components that touch one of the face neighbours of the centre.
    let is_corner = |i: usize| [i % 3, (i / 3) % 3, i / 9].iter().all(|&c| c != 1);
    let bg_cells: Vec<usize> = cells
        .iter()
        .copied()
        .filter(|&i| is_2d || !is_corner(i))
        .collect();
    let face = |i: usize| {
        [i % 3, (i / 3) % 3, i / 9]
            .iter()
            .filter(|&&c| c != 1)
            .count()
            == 1
    };
    count_components(block, &bg_cells, false, true, face) == 1
}

/// The components of the voxels of `cells` whose value is `value`, connected by faces
/// (`face_only`) or fully; only the components holding a voxel where `counts` holds are counted.
fn count_components(
    block: &Block,
    cells: &[usize],
    value: bool,
    face_only: bool,
    counts: impl Fn(usize) -> bool,
) -> usize {
    let member = |i: usize| block[i] == value && cells.contains(&i);
    let mut seen = [false; 27];
    let mut n = 0;
    for &s in cells {
        if seen[s] || !member(s) {
            continue;
        }
        let (mut stack, mut counted) = (vec![s], false);
        seen[s] = true;
        while let Some(p) = stack.pop() {
            counted |= counts(p);
            let c = [p % 3, (p / 3) % 3, p / 9];
            let next: Vec<usize> = cells
                .iter()
                .copied()
                .filter(|&q| !seen[q] && member(q))
                .collect();
            for q in next {
                let d = [q % 3, (q / 3) % 3, q / 9];
                let steps = (0..3).filter(|&a| c[a] != d[a]).count();
                let near = (0..3).all(|a| c[a].abs_diff(d[a]) <= 1);
                if near && (!face_only || steps == 1) {
                    seen[q] = true;
                    stack.push(q);
                }
            }
        }
        n += usize::from(counted);
    }
    n
}

/// The 3x3x3 block of `inside` around voxel `(x, y, z)`; outside the grid counts as outside.
fn block_at(inside: &[bool], dims: [usize; 3], x: usize, y: usize, z: usize) -> Block {
    let mut b = [false; 27];
    let is_2d = dims[2] == 1;
    for (i, v) in b.iter_mut().enumerate() {
        let (dx, dy, dz) = (i % 3, (i / 3) % 3, i / 9);
        if is_2d && dz != 1 {
            continue;
        }
        let q = [x + dx, y + dy, z + dz];
        let ok = (0..3).all(|a| q[a] >= 1 && q[a] <= dims[a])
            || (is_2d && q[0] >= 1 && q[0] <= dims[0] && q[1] >= 1 && q[1] <= dims[1]);
        if ok {
            let (qx, qy, qz) = (q[0] - 1, q[1] - 1, if is_2d { 0 } else { q[2] - 1 });
            *v = inside[qx + dims[0] * (qy + dims[1] * qz)];
        }
    }
    b
}

/// Moves the front of `start` (a mask, values > 0 inside) toward `target` (same grid) while
/// keeping the start's digital topology: in each pass, every voxel where the two differ and
/// that touches the front by a face changes side if it is a simple point, until a pass
/// changes nothing. The voxels on the grid's border never change (they stay as in `start`).
pub fn preserve_topology(start: &Volume, target: &Volume) -> Preserved {
    let dims = start.dims;
    let is_2d = start.is_2d();
    let mut inside: Vec<bool> = start.data.iter().map(|&v| v > 0.0).collect();
    let goal: Vec<bool> = target.data.iter().map(|&v| v > 0.0).collect();
    let start_differ = inside.iter().zip(&goal).filter(|(a, b)| a != b).count();
    let interior = |x: usize, y: usize, z: usize| {
        x > 0
            && y > 0
            && x + 1 < dims[0]
            && y + 1 < dims[1]
            && (is_2d || (z > 0 && z + 1 < dims[2]))
    };
    let mut passes = 0;
    loop {
        let candidates: Vec<usize> = (0..inside.len())
            .filter(|&p| inside[p] != goal[p] && touches_side(&inside, dims, p, goal[p]))
            .collect();
        let mut changed = 0;
        for p in candidates {
            let (x, y, z) = (
                p % dims[0],
                (p / dims[0]) % dims[1],
                p / (dims[0] * dims[1]),
            );
            if interior(x, y, z) && is_simple(&block_at(&inside, dims, x, y, z), is_2d) {
                inside[p] = goal[p];
                changed += 1;
            }
        }
        passes += 1;
        if changed == 0 {
            break;
        }
    }
    let differ: Vec<usize> = (0..inside.len())
        .filter(|&p| inside[p] != goal[p])
        .collect();
    Preserved {
        mask: start.with_data(inside.iter().map(|&b| f32::from(u8::from(b))).collect()),
        passes,
        differ: differ.len(),
        start_differ,
        region: region_of(&differ, dims),
    }
}

/// Whether voxel `p` has a face neighbour whose side is `side`.
fn touches_side(inside: &[bool], dims: [usize; 3], p: usize, side: bool) -> bool {
    let (x, y, z) = (
        p % dims[0],
        (p / dims[0]) % dims[1],
        p / (dims[0] * dims[1]),
    );
    let c = [x, y, z];
    (0..3).any(|a| {
        let stride = [1, dims[0], dims[0] * dims[1]][a];
        (c[a] > 0 && inside[p - stride] == side)
            || (c[a] + 1 < dims[a] && inside[p + stride] == side)
    })
}

/// The bounding box and centroid of the voxels `at` (flat indices).
fn region_of(at: &[usize], dims: [usize; 3]) -> Option<([usize; 3], [usize; 3], [f64; 3])> {
    if at.is_empty() {
        return None;
    }
    let (mut lo, mut hi, mut sum) = ([usize::MAX; 3], [0usize; 3], [0.0f64; 3]);
    for &p in at {
        let c = [
            p % dims[0],
            (p / dims[0]) % dims[1],
            p / (dims[0] * dims[1]),
        ];
        for a in 0..3 {
            lo[a] = lo[a].min(c[a]);
            hi[a] = hi[a].max(c[a]);
            sum[a] += c[a] as f64;
        }
    }
    let n = at.len() as f64;
    Some((lo, hi, [sum[0] / n, sum[1] / n, sum[2] / n]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn disc(n: usize, discs: &[(f64, f64, f64)]) -> Volume {
        let mut m = Volume::filled([n, n, 1], 0.0);
        for j in 0..n {
            for i in 0..n {
                let inside = discs
                    .iter()
                    .any(|&(cx, cy, r)| (i as f64 - cx).powi(2) + (j as f64 - cy).powi(2) < r * r);
                m.set(i, j, 0, f32::from(u8::from(inside)));
            }
        }
        m
    }

    fn count(m: &Volume) -> usize {
        crate::image::components(m, crate::image::Connectivity::Full)
            .sizes
            .len()
    }

    #[test]
    fn simple_points_in_2d() {
        let mut b = [false; 27];
        // A lone voxel: removing it removes a component.
        assert!(!is_simple(&b, true));
        // An end of a line: simple.
        b[12] = true;
        assert!(is_simple(&b, true));
        // The middle of a line: removing it splits the line.
        b[14] = true;
        assert!(!is_simple(&b, true));
    }

    #[test]
    fn two_discs_do_not_merge_and_a_disc_does_not_split() {
        // Two discs grow into one: the preserved front keeps a gap.
        let start = disc(48, &[(14.0, 24.0, 6.0), (34.0, 24.0, 6.0)]);
        let target = disc(48, &[(14.0, 24.0, 11.0), (34.0, 24.0, 11.0)]);
        assert_eq!(count(&target), 1);
        let p = preserve_topology(&start, &target);
        assert_eq!(count(&p.mask), 2);
        assert!(p.differ > 0 && p.differ < 20, "{}", p.differ);
        let (lo, hi, _) = p.region.unwrap();
        assert!(lo[0] >= 20 && hi[0] <= 28, "{lo:?} {hi:?}");
        // The reverse: one blob splits into two in the target; the front keeps a bridge.
        let q = preserve_topology(&target, &start);
        assert_eq!(count(&q.mask), 1);
        // A disc that vanishes leaves a voxel.
        let r = preserve_topology(&start, &disc(48, &[(14.0, 24.0, 6.0)]));
        assert_eq!(count(&r.mask), 2);
        // Without a topology change the target is reached.
        let s = preserve_topology(&start, &disc(48, &[(15.0, 24.0, 8.0), (33.0, 23.0, 5.0)]));
        assert_eq!(s.differ, 0);
        assert!(s.start_differ > 0);
    }
}
