//! [`UnionFind`]: connected components of point indices, for boundary labels and mesh checks.

/// Disjoint sets over the indices `0..n`, with path compression (a visited index is linked to
/// its grandparent).
///
/// A union links the larger root below the smaller, so the root of a set is always its smallest
/// index whatever the order of the unions: numbering components by first root met in index order
/// gives labels in order of each component's smallest index (the `boundary_id` convention).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnionFind {
    parent: Vec<u32>,
}

impl UnionFind {
    /// `n` singleton sets.
    pub fn new(n: usize) -> Self {
        UnionFind {
            parent: (0..n as u32).collect(),
        }
    }

    /// The root of `x`'s set: its smallest index.
    pub fn find(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let p = self.parent[x as usize];
            self.parent[x as usize] = self.parent[p as usize];
            x = p;
        }
        x
    }

    /// Merges the sets of `a` and `b`.
    pub fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.parent[ra.max(rb) as usize] = ra.min(rb);
        }
    }

    /// Labels `1, 2, ...` of the sets holding a marked index, in order of their smallest marked
    /// index; 0 for an unmarked index.
    pub fn labels(&mut self, marked: &[bool]) -> Vec<u32> {
        let n = marked.len();
        let mut root_label = vec![0u32; n];
        let mut label = vec![0u32; n];
        let mut next = 0;
        for v in 0..n {
            if marked[v] {
                let r = self.find(v as u32) as usize;
                if root_label[r] == 0 {
                    next += 1;
                    root_label[r] = next;
                }
                label[v] = root_label[r];
            }
        }
        label
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_are_smallest_indices_and_labels_follow_them() {
        let mut uf = UnionFind::new(7);
        uf.union(5, 3);
        uf.union(6, 5);
        uf.union(4, 1);
        assert_eq!(uf.find(6), 3);
        assert_eq!(uf.find(4), 1);
        assert_eq!(uf.find(0), 0);
        let marked = [false, false, true, true, true, false, true];
        assert_eq!(uf.labels(&marked), vec![0, 0, 1, 2, 3, 0, 2]);
    }
}
