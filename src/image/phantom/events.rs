//! The changes of real follow-ups on top of the shunt schedule: a shrink past the given
//! ventricles, a part (horn) that collapses, a septum that opens between two parts.
//!
//! Each is a term subtracted from the normal offset `a(x)` (mm) of the module notes, so the
//! truth stays one level function `phi - a` and its deformation stays smooth:
//! - shrink `S`: `S s(u)`, `s` = 0, 0.5, 0.8, 1 at the key frames;
//! - collapse of the part holding point `p`: `w(x) C r(u)`, `r` = 0, 0.3, 0.7, 1; `w` is 1 on
//!   the part and 0 on the others (a ramp across the gap between them, from the distances to
//!   the part and to the rest), `C` = the part's depth + `E` + one voxel, so the part is gone
//!   by the last key frame;
//! - septum at point `q`: `W exp(-|x - q|^2 / (2 sigma^2)) r_s(u)`, `r_s` = 0, 0.5, 1, 1;
//!   `W = E - phi(q) + 1 mm + one voxel`, so the ventricles are at least that far from `q`
//!   from the second key frame on: two parts joined at `q` become separate.

use super::lerp_keys;
use crate::image::{distance_transform_edt, ImageError, Volume};
use crate::Result;

/// A part that collapses: its weight field (grid values, sampled between) and the amplitude.
struct Collapse {
    weight: Volume,
    amplitude: f64,
}

/// A septum that opens: centre (fractional voxel index), deviation (mm), amplitude (mm).
struct Septum {
    centre: [f64; 3],
    sigma: f64,
    amplitude: f64,
}

/// The follow-up events of one phantom, evaluated anywhere in the grid.
pub(super) struct Events {
    shrink: f64,
    collapse: Vec<Collapse>,
    septa: Vec<Septum>,
    spacing: [f64; 3],
}

impl Events {
    /// The events of the given ventricles (`phi`: their smoothed signed distance on the
    /// image's grid, mm), enlargement `e`, shrink, collapse and septum points.
    pub(super) fn new(
        ventricles: &Volume,
        phi: &[f64],
        e: f64,
        shrink: f64,
        collapse: &[[usize; 3]],
        septa: &[[usize; 3]],
        septum_radius: f64,
    ) -> Result<Events> {
        let h = ventricles.spacing;
        let voxel = h[0]
            .max(h[1])
            .max(if ventricles.is_2d() { 0.0 } else { h[2] });
        let mut out = Events {
            shrink,
            collapse: Vec::new(),
            septa: Vec::new(),
            spacing: h,
        };
        for &p in collapse {
            let part = part_at(ventricles, p)?;
            let depth = part
                .iter()
                .zip(phi)
                .filter(|(&inside, _)| inside)
                .fold(0.0f64, |d, (_, &v)| d.max(-v));
            out.collapse.push(Collapse {
                weight: part_weight(ventricles, &part, 2.0f64.max(voxel)),
                amplitude: depth + e + voxel,
            });
        }
        for &q in septa {
            if (0..3).any(|a| q[a] >= ventricles.dims[a]) {
                return Err(ImageError::PhantomPoint {
                    what: "septum".into(),
                    point: q,
                    problem: "outside the image".into(),
                }
                .into());
            }
            let n = ventricles.index(q[0], q[1], q[2]);
            out.septa.push(Septum {
                centre: q.map(|c| c as f64),
                sigma: septum_radius,
                amplitude: (e - phi[n] + 1.0 + voxel).max(0.0),
            });
        }
        Ok(out)
    }

    /// The amount (mm) the events take off the normal offset at fractional index `p`, key-frame
    /// parameter `u`.
    pub(super) fn inward(&self, p: [f64; 3], u: f64) -> f64 {
        let mut a = self.shrink * lerp_keys(&[0.0, 0.5, 0.8, 1.0], u);
        let r = lerp_keys(&[0.0, 0.3, 0.7, 1.0], u);
        for c in &self.collapse {
            a += c.weight.sample(p) as f64 * c.amplitude * r;
        }
        let rs = lerp_keys(&[0.0, 0.5, 1.0, 1.0], u);
        for s in &self.septa {
            let d2: f64 = (0..3)
                .map(|k| ((p[k] - s.centre[k]) * self.spacing[k]).powi(2))
                .sum();
            a += s.amplitude * (-d2 / (2.0 * s.sigma * s.sigma)).exp() * rs;
        }
        a
    }

    /// Whether there is any event (the offset then varies faster than the schedule alone).
    pub(super) fn is_empty(&self) -> bool {
        self.shrink == 0.0 && self.collapse.is_empty() && self.septa.is_empty()
    }
}

/// The connected part (face neighbours) of the mask holding voxel `p`.
fn part_at(mask: &Volume, p: [usize; 3]) -> Result<Vec<bool>> {
    let dims = mask.dims;
    let refuse = |problem: &str| ImageError::PhantomPoint {
        what: "collapse".into(),
        point: p,
        problem: problem.into(),
    };
    if (0..3).any(|a| p[a] >= dims[a]) {
        return Err(refuse("outside the image").into());
    }
    let start = mask.index(p[0], p[1], p[2]);
    if mask.data[start] <= 0.0 {
        return Err(refuse("not inside the ventricle mask").into());
    }
    let mut part = vec![false; mask.len()];
    part[start] = true;
    let mut stack = vec![start];
    let strides = [1, dims[0], dims[0] * dims[1]];
    while let Some(n) = stack.pop() {
        let c = [n % dims[0], (n / dims[0]) % dims[1], n / strides[2]];
        for a in 0..3 {
            let lower = (c[a] > 0).then(|| n - strides[a]);
            let upper = (c[a] + 1 < dims[a]).then(|| n + strides[a]);
            for q in [lower, upper].into_iter().flatten() {
                if !part[q] && mask.data[q] > 0.0 {
                    part[q] = true;
                    stack.push(q);
                }
            }
        }
    }
    Ok(part)
}

/// 1 on the part, 0 on the rest of the mask, a ramp of half-width `b` (mm) in between:
/// `clamp(1/2 + (d_rest - d_part) / (2 b), 0, 1)`.
fn part_weight(mask: &Volume, part: &[bool], b: f64) -> Volume {
    let rest: Vec<bool> = mask
        .data
        .iter()
        .zip(part)
        .map(|(&v, &p)| v > 0.0 && !p)
        .collect();
    let d_part = distance_transform_edt(part, mask.dims, mask.spacing);
    let d_rest = distance_transform_edt(&rest, mask.dims, mask.spacing);
    let w = d_part
        .iter()
        .zip(&d_rest)
        .map(|(&dp, &dr)| {
            if dr.is_infinite() {
                1.0
            } else {
                (0.5 + (dr - dp) / (2.0 * b)).clamp(0.0, 1.0) as f32
            }
        })
        .collect();
    mask.with_data(w)
}
