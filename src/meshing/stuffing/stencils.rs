//! The stencils' splits of the pieces a cut lattice tetrahedron leaves: the quad diagonal rule
//! that neighbours agree on, and pyramids and prisms into tetrahedra.

/// The diagonal of the quadrilateral `(x, y, c_yo, c_xo)` that a stencil cuts out of the lattice
/// face `(x, y, o)` (`x`, `y` inside, `o` outside, `c_uo` the cut point on `u o`): `true` for
/// `x - c_yo`, `false` for `y - c_xo`. The choice depends on the face alone, so the two lattice
/// tetrahedra sharing the face agree.
///
/// Across a black edge `x y` this is the paper's parity rule: the parity of a diagonal from a
/// lattice vertex `u` to a cut point `c` is the number of coordinates in which `u > c`; corner
/// edges take the odd diagonal, centre edges the even one. Across a red edge the diagonal ends
/// at the cut point on the face's black edge.
#[inline]
pub(super) fn quad_diagonal(x: [i64; 3], y: [i64; 3], o: [i64; 3]) -> bool {
    let black = (x[0] - y[0]).abs() != 1;
    if black {
        // x - c_yo with c_yo = y + t (o - y), 0 < t < 1: along the edge's axis the sign is that
        // of x - y; across it, that of y - o.
        let mut count = 0;
        for a in 0..3 {
            if x[a] != y[a] {
                count += (x[a] > y[a]) as u32;
            } else {
                count += (o[a] < y[a]) as u32;
            }
        }
        let odd = count % 2 == 1;
        let corner = x[0] & 1 == 0;
        odd == corner
    } else {
        // x o black: the diagonal ends at c_xo, so it is y - c_xo.
        let xo_black = (x[0] - o[0]).abs() != 1;
        !xo_black
    }
}

/// Whether the quad diagonals `d` of a prism (as in [`split_prism`]) are cyclic.
pub(super) fn prism_cyclic(d: [bool; 3]) -> bool {
    // Cyclic exactly when the three diagonals all turn the same way.
    d[0] == d[1] && d[1] == d[2]
}

/// Cones the prism (as in [`split_prism`]) from the Steiner point `s` on its cut quad
/// `(1, 2)`: over the bottom and top triangles and the quads `(0, 1)` and `(2, 0)` split along
/// their diagonals `d01` and `d20`.
pub(super) fn cone_prism(
    s: u32,
    p: [u32; 3],
    q: [u32; 3],
    d01: bool,
    d20: bool,
    out: &mut Vec<[u32; 4]>,
) {
    out.push([s, p[0], p[1], p[2]]);
    out.push([s, q[0], q[1], q[2]]);
    for (i, j, d) in [(0, 1, d01), (2, 0, d20)] {
        if d {
            out.push([s, p[i], p[j], q[j]]);
            out.push([s, p[i], q[j], q[i]]);
        } else {
            out.push([s, p[i], p[j], q[i]]);
            out.push([s, p[j], q[j], q[i]]);
        }
    }
}

/// Splits the pyramid with apex `z` over the quad `u` (cyclic order) along `u0 u2` (`d02`) or
/// `u1 u3`.
pub(super) fn split_pyramid(z: u32, u: [u32; 4], d02: bool, out: &mut Vec<[u32; 4]>) {
    if d02 {
        out.push([z, u[0], u[1], u[2]]);
        out.push([z, u[0], u[2], u[3]]);
    } else {
        out.push([z, u[1], u[2], u[3]]);
        out.push([z, u[1], u[3], u[0]]);
    }
}

/// Splits the prism with bottom `p`, top `q` (vertical edges `p_i q_i`) into three tetrahedra
/// that honour the quad diagonals `d` (for the quads `(0,1), (1,2), (2,0)`: `true` is
/// `p_i - q_j`, `false` is `p_j - q_i`). Returns false (and adds nothing) when the diagonals
/// are cyclic, which no three tetrahedra can honour.
pub(super) fn split_prism(p: [u32; 3], q: [u32; 3], d: [bool; 3], out: &mut Vec<[u32; 4]>) -> bool {
    const PAIRS: [(usize, usize); 3] = [(0, 1), (1, 2), (2, 0)];
    let mut on_p = [0u8; 3];
    let mut on_q = [0u8; 3];
    for (m, &(i, j)) in PAIRS.iter().enumerate() {
        if d[m] {
            on_p[i] += 1;
            on_q[j] += 1;
        } else {
            on_p[j] += 1;
            on_q[i] += 1;
        }
    }
    // The quad opposite vertex i joins the other two vertical edges j, k.
    let quad_opposite = |i: usize| -> (usize, usize, bool) {
        let (j, k) = ((i + 1) % 3, (i + 2) % 3);
        // Quad (j, k) is PAIRS[j]; its diagonal p_j - q_k when d[j].
        (j, k, d[j])
    };
    for i in 0..3 {
        if on_p[i] == 2 {
            let (j, k, djk) = quad_opposite(i);
            out.push([p[i], q[0], q[1], q[2]]);
            split_pyramid(p[i], [p[j], p[k], q[k], q[j]], djk, out);
            return true;
        }
        if on_q[i] == 2 {
            let (j, k, djk) = quad_opposite(i);
            out.push([q[i], p[0], p[1], p[2]]);
            split_pyramid(q[i], [p[j], p[k], q[k], q[j]], djk, out);
            return true;
        }
    }
    false
}
