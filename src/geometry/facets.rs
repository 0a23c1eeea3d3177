//! The facets of a simplicial mesh keyed by their sorted vertices, in the order of one global
//! sort of `(sorted vertices, cell, local facet)`: what [`super::Mesh::boundary_facets`] scans
//! for facets of one cell. A counting sort on the smallest vertex, then a small sort of each
//! group of facets that share it (in parallel), gives that order at a fraction of the cost of
//! sorting every facet at once.

use super::{simplex::Dimension, Dim};
use rayon::prelude::*;

/// One facet: its vertices sorted (the unused third entry of a 2D facet is `u32::MAX`), its cell
/// and its local facet index.
pub(crate) type FacetKey = ([u32; 3], u32, u8);

/// Every facet of `cells` (stride `D + 1`), sorted.
pub(crate) fn sorted_facets<const D: usize>(cells: &[u32]) -> Vec<FacetKey>
where
    Dim<D>: Dimension<D>,
{
    let nv = D + 1;
    let n_cells = cells.len() / nv;
    let key = |c: usize, local: &[usize]| -> [u32; 3] {
        let cell = &cells[c * nv..(c + 1) * nv];
        let mut key = [u32::MAX; 3];
        for (k, &i) in local.iter().enumerate() {
            key[k] = cell[i];
        }
        key[..D].sort_unstable();
        key
    };
    // Sized by the largest index, not the point count: no panic on an unchecked mesh.
    let n = cells[..n_cells * nv]
        .par_iter()
        .copied()
        .max()
        .map_or(0, |m| m as usize + 1);
    // start[v]..start[v + 1]: the facets whose smallest vertex is v.
    let mut start = vec![0usize; n + 1];
    for c in 0..n_cells {
        for local in <Dim<D>>::FACETS {
            start[key(c, local)[0] as usize + 1] += 1;
        }
    }
    for v in 0..n {
        start[v + 1] += start[v];
    }
    let mut all: Vec<FacetKey> = vec![([u32::MAX; 3], 0, 0); start[n]];
    let mut fill = start.clone();
    for c in 0..n_cells {
        for (f, local) in <Dim<D>>::FACETS.iter().enumerate() {
            let k = key(c, local);
            let slot = &mut fill[k[0] as usize];
            all[*slot] = (k, c as u32, f as u8);
            *slot += 1;
        }
    }
    let mut groups = Vec::with_capacity(n);
    let mut rest = &mut all[..];
    for v in 0..n {
        let (g, r) = std::mem::take(&mut rest).split_at_mut(start[v + 1] - start[v]);
        groups.push(g);
        rest = r;
    }
    groups
        .into_par_iter()
        .with_min_len(1024)
        .for_each(|g| g.sort_unstable());
    all
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The counting sort gives exactly the order of one global sort, in 2D and 3D.
    #[test]
    fn same_order_as_one_sort() {
        fn global<const D: usize>(cells: &[u32]) -> Vec<FacetKey>
        where
            Dim<D>: Dimension<D>,
        {
            let mut all = Vec::new();
            for (c, cell) in cells.chunks_exact(D + 1).enumerate() {
                for (f, local) in <Dim<D>>::FACETS.iter().enumerate() {
                    let mut key = [u32::MAX; 3];
                    for (k, &i) in local.iter().enumerate() {
                        key[k] = cell[i];
                    }
                    key[..D].sort_unstable();
                    all.push((key, c as u32, f as u8));
                }
            }
            all.sort_unstable();
            all
        }
        // Pseudo-random cells over 50 points (repeated facets included).
        let mut s = 12345u64;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 33) as u32 % 50
        };
        let tris: Vec<u32> = (0..3 * 4000).map(|_| next()).collect();
        let tets: Vec<u32> = (0..4 * 3000).map(|_| next()).collect();
        assert_eq!(sorted_facets::<2>(&tris), global::<2>(&tris));
        assert_eq!(sorted_facets::<3>(&tets), global::<3>(&tets));
        assert!(sorted_facets::<3>(&[]).is_empty());
    }
}
