//! Topology events of a run: the ventricle components of every time with an identity kept
//! from scan to scan by overlap (which parts came from which), the area or volume of each
//! inside the tracked boundary, and the notes on the topology the segmentation chose.

use super::{Scan, Segmented, Sink};
use crate::geometry::{Dim, Dimension, Point, Surface};
use crate::image::{self, Connectivity, Segmentation, Volume};
use crate::io::record::ComponentRow;
use crate::levelset::{self, GridMap, Preserved};
use std::collections::BTreeMap;

/// The ventricle components of one time's level set (`phi < 0`), with their ids.
#[derive(Debug, Clone)]
pub struct Identity {
    /// Per voxel: 0 outside, else the component number `1..=ids.len()`.
    labels: Vec<u32>,
    /// Per component (number - 1): its id over time.
    pub ids: Vec<u32>,
    /// Per component: the ids of the previous time's components it overlaps, most overlap
    /// first.
    pub parents: Vec<Vec<u32>>,
    /// Per component: its area or volume in the level set.
    pub measure: Vec<f64>,
}

impl Identity {
    /// The components of `phi < 0`; ids from the components of `prev` by overlap: a component
    /// keeps the id of the previous one it overlaps most when it is that one's largest
    /// overlap too; every other component gets a new id from `next_id`.
    pub fn of(
        phi: &Volume,
        conn: Connectivity,
        prev: Option<&Identity>,
        next_id: &mut u32,
    ) -> Self {
        let inside = phi.with_data(
            phi.data
                .iter()
                .map(|&v| f32::from(u8::from(v < 0.0)))
                .collect(),
        );
        let comps = image::components(&inside, conn);
        let n = comps.sizes.len();
        let measure = comps
            .sizes
            .iter()
            .map(|&s| s as f64 * phi.voxel_measure())
            .collect();
        let Some(prev) = prev else {
            let ids = (0..n as u32).map(|i| *next_id + i).collect();
            *next_id += n as u32;
            return Identity {
                labels: comps.labels,
                ids,
                parents: vec![Vec::new(); n],
                measure,
            };
        };
        let mut overlap: BTreeMap<(u32, u32), usize> = BTreeMap::new();
        for (&a, &b) in prev.labels.iter().zip(&comps.labels) {
            if a != 0 && b != 0 {
                *overlap.entry((a, b)).or_default() += 1;
            }
        }
        let best_child = |a: u32| {
            overlap
                .iter()
                .filter(|((p, _), _)| *p == a)
                .max_by_key(|(_, &v)| v)
                .map(|((_, c), _)| *c)
        };
        let mut parents = vec![Vec::new(); n];
        let mut ids = vec![0u32; n];
        for (b, (slot, id)) in parents.iter_mut().zip(ids.iter_mut()).enumerate() {
            let b = b as u32 + 1;
            let mut by: Vec<(u32, usize)> = overlap
                .iter()
                .filter(|((_, c), _)| *c == b)
                .map(|((p, _), &v)| (*p, v))
                .collect();
            by.sort_by(|x, y| y.1.cmp(&x.1).then(x.0.cmp(&y.0)));
            *slot = by.iter().map(|(p, _)| prev.ids[*p as usize - 1]).collect();
            *id = match by.first() {
                Some(&(p, _)) if best_child(p) == Some(b) => prev.ids[p as usize - 1],
                _ => {
                    *next_id += 1;
                    *next_id - 1
                }
            };
        }
        Identity {
            labels: comps.labels,
            ids,
            parents,
            measure,
        }
    }

    /// The topology events from `prev` to this time, in words: splits, merges, parts that
    /// vanished or appeared. Empty when every component has one parent and one child.
    pub fn events(&self, prev: &Identity) -> Vec<String> {
        let mut out = Vec::new();
        let ids = |v: &[u32]| {
            v.iter()
                .map(u32::to_string)
                .collect::<Vec<_>>()
                .join(" and ")
        };
        for &p in &prev.ids {
            let children: Vec<u32> = (0..self.ids.len())
                .filter(|&c| self.parents[c].contains(&p))
                .map(|c| self.ids[c])
                .collect();
            match children.len() {
                0 => out.push(format!("component {p} vanished")),
                1 => {}
                _ => out.push(format!("component {p} split into {}", ids(&children))),
            }
        }
        for (c, parents) in self.parents.iter().enumerate() {
            match parents.len() {
                0 => out.push(format!("component {} appeared", self.ids[c])),
                1 => {}
                _ => out.push(format!(
                    "components {} merged into {}",
                    ids(parents),
                    self.ids[c]
                )),
            }
        }
        out
    }

    /// The rows of the record: each component's id, parents, measure in the level set and
    /// measure inside the tracked boundary `s` (its components near this component's voxels).
    pub fn rows<const D: usize>(&self, s: &Surface<D>, like: &Volume) -> Vec<ComponentRow>
    where
        Dim<D>: Dimension<D>,
    {
        let mesh = self.mesh_measures(s, like);
        (0..self.ids.len())
            .map(|c| ComponentRow {
                id: self.ids[c],
                parents: self.parents[c].clone(),
                level_set: self.measure[c],
                mesh: mesh[c],
            })
            .collect()
    }

    /// Per component: the measure enclosed by the boundary components of `s` whose points lie
    /// mostly next to its voxels.
    fn mesh_measures<const D: usize>(&self, s: &Surface<D>, like: &Volume) -> Vec<Option<f64>>
    where
        Dim<D>: Dimension<D>,
    {
        let mut out = vec![None; self.ids.len()];
        let Some(map) = GridMap::<D>::of(like) else {
            return out;
        };
        let (per_facet, n) = s.components();
        let (point_comp, _) = crate::adapt::remesh::point_components(s);
        let mut votes = vec![BTreeMap::<u32, usize>::new(); n];
        for (i, p) in s.points.iter().enumerate() {
            if let Some(l) = self.label_near(like, &map, p) {
                *votes[point_comp[i] as usize].entry(l).or_default() += 1;
            }
        }
        let mut enclosed = vec![0.0f64; n];
        for (f, &c) in per_facet.iter().enumerate() {
            enclosed[c as usize] += <Dim<D>>::cone_measure(&s.points, s.facet(f));
        }
        for (c, v) in votes.iter().enumerate() {
            if let Some((&l, _)) = v.iter().max_by_key(|(_, &n)| n) {
                let slot = &mut out[l as usize - 1];
                *slot = Some(slot.unwrap_or(0.0) + enclosed[c]);
            }
        }
        out.into_iter().map(|m| m.map(f64::abs)).collect()
    }

    /// The component of a voxel at a corner of the grid cell holding `p`, if any.
    fn label_near<const D: usize>(
        &self,
        like: &Volume,
        map: &GridMap<D>,
        p: &Point<D>,
    ) -> Option<u32>
    where
        Dim<D>: Dimension<D>,
    {
        let v = map.voxel(p);
        (0..1usize << D).find_map(|bits| {
            let mut ijk = [0usize; 3];
            for a in 0..D {
                let c = v[a].floor() + ((bits >> a) & 1) as f64;
                if c < 0.0 || c >= like.dims[a] as f64 {
                    return None;
                }
                ijk[a] = c as usize;
            }
            let l = self.labels[like.index(ijk[0], ijk[1], ijk[2])];
            (l != 0).then_some(l)
        })
    }
}

/// The identity of the ventricle components at every time.
pub fn identities(segmented: &[Segmented], conn: Connectivity) -> Vec<Identity> {
    let mut next = 1;
    let mut out: Vec<Identity> = Vec::with_capacity(segmented.len());
    for d in segmented {
        let id = Identity::of(&d.phi, conn, out.last(), &mut next);
        out.push(id);
    }
    out
}

/// Notes on the topology the segmentation of time `t` chose: regions split between seeds,
/// seeds found in one part (one component), and components the filter merged from separate
/// parts, with the remedy.
pub fn note_segmentation<const D: usize>(
    t: usize,
    scan: &Scan<D>,
    seg: &Segmentation,
    sink: &mut dyn Sink<D>,
) {
    let k = scan.segmentation.filter.unwrap_or(1);
    let voxel = |v: &[usize; 3]| format!("({},{},{})", v[0], v[1], v[2]);
    for s in &seg.splits {
        let seeds: Vec<String> = s.seeds.iter().map(voxel).collect();
        sink.note(&format!(
            "time {t} ({}): seeds {} fell in one connected region; split between them along its \
             thinnest neck ({:.2} wide near voxel {} against {:.2} at the centre of the \
             narrower part; {} voxels taken out)",
            scan.name,
            seeds.join(", "),
            s.neck,
            voxel(&s.at),
            s.centres,
            s.removed
        ));
    }
    for j in &seg.joined {
        sink.note(&format!(
            "time {t} ({}): seeds {} and {} lie in one ventricle part: no neck between them \
             (narrowest {:.2} wide against {:.2} at their centres); tracked as one component \
             (it splits, a topology event, when a septum opens)",
            scan.name,
            voxel(&j.seeds[0]),
            voxel(&j.seeds[1]),
            j.narrowest,
            j.centres
        ));
    }
    for m in &seg.merged {
        sink.note(&format!(
            "time {t} ({}): the component at voxel ({},{},{}) joins {} parts of the unfiltered \
             threshold mask: a septum thinner than the {k}-voxel filter merged them; remedy: a \
             seed in each part (ventrack splits them along the neck), or a smaller filter",
            scan.name, m.at[0], m.at[1], m.at[2], m.parts
        ));
    }
}

/// The topology-preserving front from the previous time's ventricles toward this time's
/// segmentation `mask`, and a note on where and by how much it differs from the segmentation.
pub fn preserved<const D: usize>(
    t: usize,
    scan: &Scan<D>,
    prev: &Segmented,
    mask: &Volume,
    sink: &mut dyn Sink<D>,
) -> Volume {
    let p: Preserved = levelset::preserve_topology(&prev.ventricles, mask);
    let line = match p.region {
        None => format!(
            "time {t} ({}): topology preserved from time {}: the front reaches the segmentation \
             ({} voxels changed side, {} passes)",
            scan.name,
            t - 1,
            p.start_differ,
            p.passes
        ),
        Some((lo, hi, c)) => format!(
            "time {t} ({}): topology preserved from time {}: the front differs from the \
             segmentation in {} voxels ({:.1} in area or volume) within voxels ({},{},{})-({},{},{}), \
             centred near ({:.1},{:.1},{:.1}); the segmentation's topology differs there",
            scan.name,
            t - 1,
            p.differ,
            p.differ as f64 * mask.voxel_measure(),
            lo[0],
            lo[1],
            lo[2],
            hi[0],
            hi[1],
            hi[2],
            c[0],
            c[1],
            c[2]
        ),
    };
    sink.note(&line);
    p.mask
}
