//! Step 1 and 2 of isosurface stuffing: the level set's values and signs at the lattice
//! vertices, the cut points on the edges whose ends have opposite signs, and the snapping of
//! the lattice vertices that a cut point comes too close to.

use super::super::graded::GradedLattice;
use super::lattice::{add, support, Lattice, NEIGHBOURS};
use super::{LevelSet, MeshingError, StuffingOptions};
use crate::geometry::Point;
use crate::Result;
use rayon::prelude::*;

/// Sign of a value: -1 inside, 0 on the surface, 1 outside.
#[inline]
fn sign(v: f64) -> i8 {
    if v < 0.0 {
        -1
    } else if v > 0.0 {
        1
    } else {
        0
    }
}

/// The root of `phi` on the segment `a b` where `phi(a) = fa` and `phi(b) = fb` have opposite
/// signs, as the parameter `t` in `(0, 1)` from `a` (Illinois variant of regula falsi).
fn root(phi: &dyn LevelSet, a: &Point<3>, fa: f64, b: &Point<3>, fb: f64) -> f64 {
    let (mut t0, mut f0, mut t1, mut f1) = (0.0f64, fa, 1.0f64, fb);
    let mut side = 0i8;
    let mut t = 0.5;
    for _ in 0..40 {
        t = (t0 * f1 - t1 * f0) / (f1 - f0);
        if !(t > t0 && t < t1) {
            t = 0.5 * (t0 + t1);
        }
        if t1 - t0 < 1e-12 {
            break;
        }
        let ft = phi.eval(&(a + (b - a) * t));
        if ft == 0.0 {
            break;
        }
        if (ft < 0.0) == (f0 < 0.0) {
            t0 = t;
            f0 = ft;
            if side == -1 {
                f1 *= 0.5;
            }
            side = -1;
        } else {
            t1 = t;
            f1 = ft;
            if side == 1 {
                f0 *= 0.5;
            }
            side = 1;
        }
        if (t1 - t0) < 1e-10 {
            t = 0.5 * (t0 + t1);
            break;
        }
    }
    t.clamp(1e-9, 1.0 - 1e-9)
}

/// Values, signs, snapped positions and cut points over a lattice.
pub(super) struct State<'a> {
    /// The lattice.
    pub(super) lat: &'a Lattice,
    /// Position of each lattice vertex (moved by snapping).
    pub(super) pos: Vec<Point<3>>,
    /// Sign of each lattice vertex: -1 inside, 0 on the surface, 1 outside (of the first
    /// region in a two-region mesh).
    pub(super) sign: Vec<i8>,
    /// The same for the second region of a two-region mesh (empty otherwise).
    pub(super) sign2: Vec<i8>,
    /// Cut parameter from the canonical endpoint, per edge; NaN where there is none.
    pub(super) cut: Cuts,
}

/// The cut points of a lattice: one per edge (uniform lattice), or only where they are
/// (graded lattice, whose finest lattice is mostly unused).
pub(super) enum Cuts {
    Dense(Vec<f64>),
    Sparse(foldhash::HashMap<usize, f64>),
}

impl Cuts {
    /// The cut parameter of edge `e`, NaN where there is none.
    #[inline]
    pub(super) fn get(&self, e: usize) -> f64 {
        match self {
            Cuts::Dense(v) => v[e],
            Cuts::Sparse(m) => m.get(&e).copied().unwrap_or(f64::NAN),
        }
    }
}

/// The cut parameter of every edge slot of `lat` (NaN where there is none, and on the slots
/// that lead out of the lattice): `cut_edge(u, w)` for the edge from its canonical endpoint
/// `u` to `w`.
fn dense_cuts(lat: &Lattice, cut_edge: impl Fn(usize, usize) -> f64 + Sync) -> Vec<f64> {
    let mut cut = vec![f64::NAN; lat.n_edges()];
    let (black, red) = cut.split_at_mut(3 * lat.n_vertices);
    let edge = |p: [i64; 3], q: [i64; 3]| -> f64 {
        if lat.valid(q) {
            cut_edge(lat.id(p) as usize, lat.id(q) as usize)
        } else {
            f64::NAN
        }
    };
    black
        .par_chunks_mut(3)
        .with_min_len(1024)
        .enumerate()
        .for_each(|(v, e)| {
            let p = lat.coords(v as u32);
            for (a, t) in e.iter_mut().enumerate() {
                let mut q = p;
                q[a] += 2;
                *t = edge(p, q);
            }
        });
    red.par_chunks_mut(8)
        .with_min_len(512)
        .enumerate()
        .for_each(|(c, e)| {
            let p = lat.coords((lat.n_corners + c) as u32);
            for (oct, t) in e.iter_mut().enumerate() {
                let d = [
                    if oct & 1 == 1 { 1 } else { -1 },
                    if oct & 2 == 2 { 1 } else { -1 },
                    if oct & 4 == 4 { 1 } else { -1 },
                ];
                *t = edge(p, add(p, d));
            }
        });
    cut
}

/// The closest cut point that violates the lattice vertex `p` (doubled coordinates): over its
/// edges to the vertices `w` that `crosses(w)` accepts, the cut point (parameter `cut(e)` on
/// edge `e`) nearer to `p` than `alpha` times the edge's length (`alpha_long` on black,
/// `alpha_short` on red edges); as its position and `w`. Ties go to the first edge in
/// [`NEIGHBOURS`] order.
fn closest_cut(
    lat: &Lattice,
    opts: &StuffingOptions,
    p: [i64; 3],
    cut: impl Fn(usize) -> f64,
    crosses: impl Fn(usize) -> bool,
) -> Option<(Point<3>, usize)> {
    let red_len = 0.5 * 3f64.sqrt() * lat.h;
    let mut best: Option<(f64, Point<3>, usize)> = None;
    for (m, d) in NEIGHBOURS.iter().enumerate() {
        let q = add(p, *d);
        if !lat.valid(q) {
            continue;
        }
        let w = lat.id(q) as usize;
        if !crosses(w) {
            continue;
        }
        let (e, first) = lat.edge(p, q);
        let t = cut(e);
        let tv = if first { t } else { 1.0 - t };
        let (alpha, len) = if m < 6 {
            (opts.alpha_long, lat.h)
        } else {
            (opts.alpha_short, red_len)
        };
        if tv < alpha && best.is_none_or(|(bd, _, _)| tv * len < bd) {
            let x = lat.position(p) + (lat.position(q) - lat.position(p)) * tv;
            best = Some((tv * len, x, w));
        }
    }
    best.map(|(_, x, w)| (x, w))
}

impl<'a> State<'a> {
    /// Values, signs and cut points of `phi` over every vertex of a uniform lattice.
    pub(super) fn new(lat: &'a Lattice, phi: &dyn LevelSet) -> Self {
        let pos = lat.positions();
        let val: Vec<f64> = pos
            .par_iter()
            .with_min_len(1024)
            .map(|x| phi.eval(x))
            .collect();
        let sign: Vec<i8> = val.iter().map(|&v| sign(v)).collect();
        let cut = dense_cuts(lat, |u, w| {
            if sign[u] * sign[w] < 0 {
                root(phi, &pos[u], val[u], &pos[w], val[w])
            } else {
                f64::NAN
            }
        });
        State {
            lat,
            pos,
            sign,
            sign2: Vec::new(),
            cut: Cuts::Dense(cut),
        }
    }

    /// Values, signs and cut points over the vertices of a graded lattice; also which
    /// vertices are *fine* (all 24 lattice tetrahedra around them are of the finest level):
    /// only these may snap.
    pub(super) fn new_graded(
        lat: &'a Lattice,
        phi: &dyn LevelSet,
        g: &GradedLattice,
    ) -> (Self, Vec<bool>) {
        let (used, fine_vertex) = support(lat, g);
        let pos = lat.positions();
        let val: Vec<f64> = (0..lat.n_vertices)
            .into_par_iter()
            .with_min_len(1024)
            .map(|v| if used[v] { phi.eval(&pos[v]) } else { 1.0 })
            .collect();
        let sign: Vec<i8> = val.iter().map(|&v| sign(v)).collect();
        let mut edges: Vec<(usize, bool, u32, u32)> = g
            .fine
            .par_iter()
            .flat_map_iter(|t| {
                [(0, 1), (2, 3), (0, 2), (0, 3), (1, 2), (1, 3)]
                    .into_iter()
                    .filter_map(|(i, j)| {
                        let (u, w) = (lat.id(t[i]), lat.id(t[j]));
                        if sign[u as usize] * sign[w as usize] < 0 {
                            let (e, first) = lat.edge(t[i], t[j]);
                            Some((e, first, u, w))
                        } else {
                            None
                        }
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        edges.sort_unstable_by_key(|x| x.0);
        edges.dedup_by_key(|x| x.0);
        let cut: foldhash::HashMap<usize, f64> = edges
            .par_iter()
            .map(|&(e, first, u, w)| {
                let (a, b) = if first { (u, w) } else { (w, u) };
                let (a, b) = (a as usize, b as usize);
                (e, root(phi, &pos[a], val[a], &pos[b], val[b]))
            })
            .collect();
        (
            State {
                lat,
                pos,
                sign,
                sign2: Vec::new(),
                cut: Cuts::Sparse(cut),
            },
            fine_vertex,
        )
    }

    /// Values, cut points and snapping for two regions inside `outer`: label 0 outside, 1 where
    /// `inner >= 0` (tissue), 2 where `inner < 0` (CSF). An edge between labels 1 and 2 is cut
    /// at the root of `inner`, any other edge between different labels at the root of
    /// `outer`. A snapped vertex lies on the boundary of both regions of its edge.
    /// On a graded lattice, `support` holds the used and the fine vertices (see [`support`]):
    /// unused vertices are outside, and only fine vertices snap.
    pub(super) fn new_regions(
        lat: &'a Lattice,
        outer: &dyn LevelSet,
        inner: &dyn LevelSet,
        opts: &StuffingOptions,
        support: Option<(&[bool], &[bool])>,
    ) -> Result<Self> {
        let mut pos = lat.positions();
        let used = |v: usize| support.is_none_or(|(u, _)| u[v]);
        let (vals, label) = region_labels(&pos, outer, inner, used);
        let cut = dense_cuts(lat, |u, w| {
            let (lu, lw) = (label[u], label[w]);
            if lu == lw || !used(u) || !used(w) {
                f64::NAN
            } else if lu.min(lw) == 1 && lu.max(lw) == 2 {
                root(inner, &pos[u], vals[u].1, &pos[w], vals[w].1)
            } else {
                root(outer, &pos[u], vals[u].0, &pos[w], vals[w].0)
            }
        });
        let fine = support.map(|(_, fine)| fine);
        let snapped_to = snap_regions(lat, opts, &label, &cut, fine, &mut pos);
        check_separate(lat, &cut, &vals, &label, &snapped_to, &pos)?;
        let region_sign = |r: u8| -> Vec<i8> {
            (0..lat.n_vertices)
                .map(|v| region_sign_of(&label, &snapped_to, v, r))
                .collect()
        };
        Ok(State {
            lat,
            pos,
            sign: region_sign(1),
            sign2: region_sign(2),
            cut: Cuts::Dense(cut),
        })
    }

    /// Moves every violated lattice vertex onto its closest violating cut point (step 2).
    /// Vertices are visited in index order; a snapped vertex's edges lose their cut points.
    /// Only the vertices flagged in `allowed` (all when `None`) are considered.
    pub(super) fn snap(&mut self, opts: &StuffingOptions, allowed: Option<&[bool]>) {
        let lat = self.lat;
        for v in 0..lat.n_vertices {
            let sv = self.sign[v];
            if sv == 0 || allowed.is_some_and(|a| !a[v]) {
                continue;
            }
            let sign = &self.sign;
            let cut = &self.cut;
            let hit = closest_cut(
                lat,
                opts,
                lat.coords(v as u32),
                |e| cut.get(e),
                |w| sign[w] == -sv,
            );
            if let Some((x, _)) = hit {
                self.pos[v] = x;
                self.sign[v] = 0;
            }
        }
    }

    /// Position of a node: a lattice vertex (`id < n_vertices`) or the cut point of edge
    /// `id - n_vertices`.
    pub(super) fn node_position(&self, id: u32) -> Point<3> {
        let nv = self.lat.n_vertices;
        if (id as usize) < nv {
            self.pos[id as usize]
        } else {
            let e = id as usize - nv;
            let (p, q) = self.lat.edge_endpoints(e);
            let (a, b) = (self.lat.position(p), self.lat.position(q));
            a + (b - a) * self.cut.get(e)
        }
    }
}

/// The values of `outer` and `inner` at the lattice vertices `pos` (1 at the unused ones) and
/// their labels: 0 outside `outer`, 1 where `inner >= 0` (tissue), 2 where `inner < 0` (CSF).
fn region_labels(
    pos: &[Point<3>],
    outer: &dyn LevelSet,
    inner: &dyn LevelSet,
    used: impl Fn(usize) -> bool + Sync,
) -> (Vec<(f64, f64)>, Vec<u8>) {
    let vals: Vec<(f64, f64)> = pos
        .par_iter()
        .enumerate()
        .with_min_len(1024)
        .map(|(v, x)| {
            if used(v) {
                (outer.eval(x), inner.eval(x))
            } else {
                (1.0, 1.0)
            }
        })
        .collect();
    let label = vals
        .iter()
        .map(|&(o, i)| {
            if o >= 0.0 {
                0
            } else if i >= 0.0 {
                1
            } else {
                2
            }
        })
        .collect();
    (vals, label)
}

/// Snapping for two regions: every vertex (only the `fine` ones on a graded lattice) moves onto
/// the closest violating cut point of an edge to a vertex of another label whose cut point
/// survives; it then lies on both regions' boundaries. Returns, per vertex, the label it
/// snapped towards (`u8::MAX` where it did not snap).
fn snap_regions(
    lat: &Lattice,
    opts: &StuffingOptions,
    label: &[u8],
    cut: &[f64],
    fine: Option<&[bool]>,
    pos: &mut [Point<3>],
) -> Vec<u8> {
    let mut snapped_to: Vec<u8> = vec![u8::MAX; lat.n_vertices];
    for v in 0..lat.n_vertices {
        if fine.is_some_and(|fine| !fine[v]) {
            continue;
        }
        let lv = label[v];
        let snapped = &snapped_to;
        // The cut point survives if some region still sees opposite signs across the edge (a
        // neighbour snapped onto another surface keeps it for this one).
        let crosses = |w: usize| {
            label[w] != lv
                && (snapped[w] == u8::MAX
                    || (1..=2u8).any(|r| {
                        let sv = if lv == r { -1 } else { 1 };
                        region_sign_of(label, snapped, w, r) * sv < 0
                    }))
        };
        let hit = closest_cut(lat, opts, lat.coords(v as u32), |e| cut[e], crosses);
        if let Some((x, w)) = hit {
            pos[v] = x;
            snapped_to[v] = label[w];
        }
    }
    snapped_to
}

/// Refuses two surfaces on one lattice edge (the regions' cut points would differ there), and
/// an interface edge with an end snapped onto the outer surface (a junction of the three parts
/// that the stencils cannot resolve).
fn check_separate(
    lat: &Lattice,
    cut: &[f64],
    vals: &[(f64, f64)],
    label: &[u8],
    snapped_to: &[u8],
    pos: &[Point<3>],
) -> Result<()> {
    for (e, t) in cut.iter().enumerate() {
        if t.is_nan() {
            continue;
        }
        let (p, q) = lat.edge_endpoints(e);
        let (u, w) = (lat.id(p) as usize, lat.id(q) as usize);
        let crosses_outer = (vals[u].0 < 0.0) != (vals[w].0 < 0.0);
        let crosses_inner = (vals[u].1 < 0.0) != (vals[w].1 < 0.0);
        let inner_matters = label[u] == 2 || label[w] == 2;
        let interface = label[u].min(label[w]) == 1 && label[u].max(label[w]) == 2;
        let junction = interface && (snapped_to[u] == 0 || snapped_to[w] == 0);
        if (crosses_outer && crosses_inner && inner_matters) || junction {
            let x = pos[u];
            return Err(MeshingError::SurfacesTooClose {
                near: [x.x, x.y, x.z],
            }
            .into());
        }
    }
    Ok(())
}

/// The sign of lattice vertex `v` for region `r` of a two-region mesh: -1 inside the region,
/// 0 when snapped onto its boundary, 1 outside.
fn region_sign_of(label: &[u8], snapped_to: &[u8], v: usize, r: u8) -> i8 {
    if snapped_to[v] != u8::MAX && (label[v] == r || snapped_to[v] == r) {
        0
    } else if label[v] == r {
        -1
    } else {
        1
    }
}
