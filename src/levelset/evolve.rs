//! Constant-speed normal evolution toward a target segmentation (the paper's Simulation 3).
//!
//! The earlier time's level set `phi` moves along its normal, `phi_t + F |grad phi| = 0`, with
//! `|F|` constant and its sign taken from the target: `F > 0` (grow, the front moves outward)
//! where the point is inside the target, `F < 0` (shrink) where it is outside, so an asymmetric
//! change is matched. Upwind (Godunov) differences, time step `cfl * h / speed`; `phi` is
//! re-initialised to a signed distance every few iterations by fast sweeping. The evolution stops
//! when the symmetric difference with the target (voxels where the two disagree on inside) has not
//! fallen for `patience` iterations, and returns the level set of the best iteration.

use super::distance::{min_spacing, redistance};
use super::LevelSetError;
use crate::image::Volume;
use crate::Result;

/// Parameters of [`evolve_to_target`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvolveParams {
    /// Normal speed, world units per unit time.
    pub speed: f64,
    /// Courant number: the front moves at most `cfl` voxels per iteration.
    pub cfl: f64,
    /// Stop after this many iterations without a new lowest symmetric difference (`k`).
    pub patience: usize,
    /// Iteration limit.
    pub max_iter: usize,
    /// Re-initialise to a signed distance every this many iterations (0: never).
    pub reinit_every: usize,
}

impl Default for EvolveParams {
    fn default() -> Self {
        EvolveParams {
            speed: 1.0,
            cfl: 0.5,
            patience: 5,
            max_iter: 2000,
            reinit_every: 5,
        }
    }
}

/// What [`evolve_to_target`] returns.
#[derive(Debug, Clone)]
pub struct EvolveResult {
    /// The level set at the iteration with the lowest symmetric difference (a signed distance).
    pub phi: Volume,
    /// The iteration that reached it (the paper reports 60 and 53).
    pub iterations: usize,
    /// Iterations performed in all (`iterations + patience` unless a limit was hit).
    pub performed: usize,
    /// Symmetric difference (voxels) before the first iteration and after each one.
    pub history: Vec<usize>,
    /// The path of the front: the level set (a signed distance) at every re-initialisation
    /// before the best iteration, then [`EvolveResult::phi`], with the iteration of each. The
    /// front moves at most `cfl * reinit_every` voxels from one to the next: the checkpoints a
    /// correspondence that follows the motion projects on.
    pub fronts: Vec<(usize, Volume)>,
}

/// Number of voxels where `a` and `b` disagree on inside (`< 0`).
pub fn symmetric_difference(a: &Volume, b: &Volume) -> usize {
    a.data
        .iter()
        .zip(&b.data)
        .filter(|(x, y)| (**x < 0.0) != (**y < 0.0))
        .count()
}

/// Evolves `phi` (ventrack sign, `< 0` inside) at constant normal speed toward the inside
/// (`< 0`) of `target` (a level set or signed distance on the same grid; a 0/1 mask can be
/// turned into one by [`super::signed_distance`]). Errors (bad input): grids of different sizes,
/// an empty target, a level set without inside or outside, or one that vanishes on the way.
pub fn evolve_to_target(
    phi: &Volume,
    target: &Volume,
    params: &EvolveParams,
) -> Result<EvolveResult> {
    if phi.dims != target.dims {
        return Err(LevelSetError::TargetSize {
            phi: phi.dims,
            target: target.dims,
        }
        .into());
    }
    if !target.data.iter().any(|&v| v < 0.0) {
        return Err(LevelSetError::EmptyTarget.into());
    }
    if !(params.speed > 0.0 && params.cfl > 0.0 && params.cfl <= 1.0) {
        return Err(LevelSetError::BadEvolveParams { params: *params }.into());
    }
    let mut cur = redistance(phi).ok_or(LevelSetError::NoBoundary)?;
    let h = min_spacing(phi);
    let dt = params.cfl * h / params.speed;
    let force: Vec<f32> = target
        .data
        .iter()
        .map(|&t| {
            if t < 0.0 {
                params.speed as f32
            } else if t > 0.0 {
                -params.speed as f32
            } else {
                0.0
            }
        })
        .collect();
    let mut history = vec![symmetric_difference(&cur, target)];
    let mut best = (history[0], 0usize, cur.clone());
    let mut fronts: Vec<(usize, Volume)> = Vec::new();
    let mut next = cur.clone();
    let mut it = 0;
    while it < params.max_iter && it - best.1 < params.patience {
        upwind_step(&cur, &force, dt as f32, &mut next);
        std::mem::swap(&mut cur, &mut next);
        it += 1;
        let n_in = cur.data.iter().filter(|&&v| v < 0.0).count();
        if n_in == 0 || n_in == cur.len() {
            return Err(LevelSetError::EvolutionVanished {
                iteration: it,
                inside: n_in == 0,
            }
            .into());
        }
        if params.reinit_every > 0 && it % params.reinit_every == 0 {
            // Invariant: n_in is neither 0 nor all voxels, so there is a sign change.
            cur = redistance(&cur).expect("a level set with both signs has a boundary");
            fronts.push((it, cur.clone()));
        }
        let sd = symmetric_difference(&cur, target);
        history.push(sd);
        if sd < best.0 {
            best = (sd, it, cur.clone());
        }
    }
    let phi = redistance(&best.2).expect("the best level set has both signs");
    // Checkpoints after the best iteration are not on the path to it.
    fronts.retain(|(i, _)| *i < best.1);
    fronts.push((best.1, phi.clone()));
    Ok(EvolveResult {
        phi,
        iterations: best.1,
        performed: it,
        history,
        fronts,
    })
}

/// One explicit upwind step of `phi_t + F |grad phi| = 0` (Osher-Sethian), edge-replicated
/// borders, per-axis spacing.
fn upwind_step(phi: &Volume, force: &[f32], dt: f32, out: &mut Volume) {
    let [nx, ny, nz] = phi.dims;
    let strides = [1usize, nx, nx * ny];
    let inv_h = phi.spacing.map(|s| 1.0 / s as f32);
    let p = &phi.data;
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let idx = i + nx * (j + ny * k);
                let f = force[idx];
                if f == 0.0 {
                    out.data[idx] = p[idx];
                    continue;
                }
                let c = [i, j, k];
                let mut g_plus = 0.0f32;
                let mut g_minus = 0.0f32;
                for a in 0..3 {
                    if phi.dims[a] <= 1 {
                        continue;
                    }
                    let m = if c[a] > 0 {
                        p[idx - strides[a]]
                    } else {
                        p[idx]
                    };
                    let q = if c[a] + 1 < phi.dims[a] {
                        p[idx + strides[a]]
                    } else {
                        p[idx]
                    };
                    let dm = (p[idx] - m) * inv_h[a];
                    let dp = (q - p[idx]) * inv_h[a];
                    g_plus += dm.max(0.0).powi(2) + dp.min(0.0).powi(2);
                    g_minus += dm.min(0.0).powi(2) + dp.max(0.0).powi(2);
                }
                let g = if f > 0.0 {
                    g_plus.sqrt()
                } else {
                    g_minus.sqrt()
                };
                out.data[idx] = p[idx] - dt * f * g;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::levelset::signed_distance;

    fn disk_mask(dims: [usize; 3], c: [f64; 3], r: [f64; 3]) -> Volume {
        let mut m = Volume::filled(dims, 0.0);
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let mut s =
                        ((i as f64 - c[0]) / r[0]).powi(2) + ((j as f64 - c[1]) / r[1]).powi(2);
                    if dims[2] > 1 {
                        s += ((k as f64 - c[2]) / r[2]).powi(2);
                    }
                    let idx = m.index(i, j, k);
                    m.data[idx] = (s < 1.0) as u8 as f32;
                }
            }
        }
        m
    }

    #[test]
    fn asymmetric_change_is_matched_2d_and_3d() {
        for (dims, a, b) in [
            (
                [64, 64, 1],
                ([30.0, 32.0, 0.0], [16.0, 12.0, 1.0]),
                ([34.0, 30.0, 0.0], [11.0, 13.0, 1.0]),
            ),
            (
                [32, 32, 32],
                ([15.0, 16.0, 15.0], [9.0, 8.0, 8.0]),
                ([18.0, 15.0, 16.0], [7.0, 9.0, 6.0]),
            ),
        ] {
            let start = signed_distance(&disk_mask(dims, a.0, a.1)).unwrap();
            let target = signed_distance(&disk_mask(dims, b.0, b.1)).unwrap();
            let r = evolve_to_target(&start, &target, &EvolveParams::default()).unwrap();
            let before = symmetric_difference(&start, &target);
            let after = symmetric_difference(&r.phi, &target);
            let n_in = target.data.iter().filter(|&&v| v < 0.0).count();
            // The front grows on one side and shrinks on the other: only a thin shell disagrees.
            assert!(after * 10 < before, "{dims:?}: {before} -> {after}");
            assert!(
                (after as f64) < 0.1 * n_in as f64,
                "{dims:?}: {after} of {n_in}"
            );
            assert!(r.iterations > 3 && r.performed == r.iterations + 5);
            assert_eq!(r.history.len(), r.performed + 1);
            // The path: checkpoints in iteration order, at most reinit_every apart, ending at
            // the best level set.
            let its: Vec<usize> = r.fronts.iter().map(|f| f.0).collect();
            assert!(
                its.windows(2).all(|w| w[0] < w[1] && w[1] - w[0] <= 5),
                "{its:?}"
            );
            assert_eq!(its.last(), Some(&r.iterations));
            assert_eq!(r.fronts.last().map(|f| &f.1.data), Some(&r.phi.data));
        }
    }

    #[test]
    fn bad_inputs() {
        let a =
            signed_distance(&disk_mask([20, 20, 1], [10.0, 10.0, 0.0], [5.0, 5.0, 1.0])).unwrap();
        let empty = Volume::filled([20, 20, 1], 1.0);
        let e = evolve_to_target(&a, &empty, &EvolveParams::default()).unwrap_err();
        assert!(e.to_string().contains("empty"));
        assert_eq!(e.exit_code(), 2);
        let other = Volume::filled([20, 21, 1], -1.0);
        assert!(evolve_to_target(&a, &other, &EvolveParams::default()).is_err());
        // A target far away from a tiny start: the start shrinks to nothing first.
        let tiny =
            signed_distance(&disk_mask([20, 20, 1], [3.0, 3.0, 0.0], [1.2, 1.2, 1.0])).unwrap();
        let far =
            signed_distance(&disk_mask([20, 20, 1], [15.0, 15.0, 0.0], [3.0, 3.0, 1.0])).unwrap();
        let e = evolve_to_target(&tiny, &far, &EvolveParams::default()).unwrap_err();
        assert!(e.to_string().contains("vanished"), "{e}");
    }
}
