//! Algorithm 1's step control (lines 12-27), automated: from the reached boundary `S` try the
//! whole way to the target `T`; while a cell inverts, halve toward `S` (intermediate target
//! `S + (1/2)^n (T - S)`); accept the first valid mesh, run the per-step hook (mesh quality
//! improvement), set `S` to the reached boundary and repeat until `T`. A schedule through
//! several targets follows the straight lines between them.
//!
//! Every step solves for the displacement from the current mesh, `A_I dX_I = -A_B dX_B`, so an
//! improvement made by the hook is kept. Within one step the matrix does not change, so the
//! halved steps are exact multiples of the full one: one solve per step, whatever the number of
//! halvings.

use super::assembly::{Partition, Stiffness};
use super::solve::{make_solver, LinearSolver, SolveInfo, SolverOptions};
use super::WarpError;
use crate::geometry::{is_inverted, Dim, Dimension, Mesh, Point};
use crate::Result;
use rayon::prelude::*;

/// Which stiffness matrix each step uses: the scenario's `[warp] mode` and `warp --mode`.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Mode {
    /// Re-assemble `A` on the current mesh at every step (small-step FEMWARP, the paper's
    /// reference 73).
    #[default]
    SmallStep,
    /// Keep `A` of the initial mesh (the warp is then linear in the boundary motion).
    #[serde(rename = "fixed")]
    #[value(name = "fixed")]
    FixedWeights,
}

/// How the warp from one time to the next is scheduled: the scenario's `[warp] schedule`.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Schedule {
    /// One FEMWARP step per time (Simulation 1); an inverted cell is an error.
    OneStep,
    /// `steps` equal intermediate targets per time (Simulation 2), halved further if needed.
    Intermediate,
    /// Algorithm 1's automatic halving (Simulation 3).
    #[default]
    Auto,
}

/// Settings of a warp: the scenario's `[warp]` section and the flags of `ventrack warp`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WarpOptions {
    /// Small-step or fixed-weights.
    pub mode: Mode,
    /// One step, intermediate targets, or automatic halving.
    pub schedule: Schedule,
    /// Intermediate targets per time for [`Schedule::Intermediate`].
    pub steps: usize,
    /// The interior solve.
    pub solver: SolverOptions,
    /// Most halvings of one step before giving up (the step fraction would fall below
    /// `(1/2)^max_halvings`); [`Schedule::OneStep`] allows none.
    pub max_halvings: u32,
    /// Most accepted steps over the whole schedule.
    pub max_steps: usize,
}

impl Default for WarpOptions {
    fn default() -> Self {
        WarpOptions {
            mode: Mode::SmallStep,
            schedule: Schedule::Auto,
            steps: 8,
            solver: SolverOptions::default(),
            max_halvings: 20,
            max_steps: 200,
        }
    }
}

impl WarpOptions {
    /// The halvings allowed per step under the schedule (none for [`Schedule::OneStep`]).
    pub fn halvings_allowed(&self) -> u32 {
        match self.schedule {
            Schedule::OneStep => 0,
            _ => self.max_halvings,
        }
    }

    /// The targets of one warp from `source` to `goal` under the schedule: `steps` equal
    /// intermediate targets for [`Schedule::Intermediate`], else `goal` alone.
    pub fn targets<const D: usize>(
        &self,
        source: &[Point<D>],
        goal: Vec<Point<D>>,
    ) -> Vec<Vec<Point<D>>>
    where
        Dim<D>: Dimension<D>,
    {
        match self.schedule {
            Schedule::Intermediate => (1..=self.steps)
                .map(|k| {
                    let f = k as f64 / self.steps as f64;
                    source
                        .iter()
                        .zip(&goal)
                        .map(|(a, b)| a + (b - a) * f)
                        .collect()
                })
                .collect(),
            _ => vec![goal],
        }
    }
}

/// What the per-step hook and the observer learn about an accepted step; [`warp`] returns one
/// per step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    /// Accepted steps so far, this one included (1, 2, ...).
    pub step: usize,
    /// The target being approached (1-based index into the schedule).
    pub target: usize,
    /// Schedule position before the step: `k + t` means `t` of the way from target `k` to
    /// target `k + 1` (target 0 is the initial mesh).
    pub from: f64,
    /// Schedule position reached.
    pub to: f64,
    /// Fraction of the remaining way to the target taken: `(1/2)^halvings`.
    pub fraction: f64,
    /// Halvings needed.
    pub halvings: u32,
    /// Inverted cells after the untried full step (0 when it was accepted).
    pub inverted_full_step: usize,
    /// The interior solve of this step.
    pub solve: SolveInfo,
}

/// The per-step hook of Algorithm 1 (line 23): called on every accepted mesh, it may move free
/// vertices (mesh quality improvement) but must keep the prescribed ones and every cell valid.
pub type StepHook<'a, const D: usize> = dyn FnMut(&mut Mesh<D>, &StepInfo) -> Result<()> + 'a;

/// Sees every accepted step: the step, the mesh straight out of FEMWARP and the mesh after the
/// hook (e.g. to write them, or to measure their quality). An error stops the warp.
pub type StepObserver<'a, const D: usize> =
    dyn FnMut(&StepInfo, &Mesh<D>, &Mesh<D>) -> Result<()> + 'a;

/// Cells with `det <= 0`, counted in parallel.
pub fn count_inverted<const D: usize>(points: &[Point<D>], cells: &[u32]) -> usize
where
    Dim<D>: Dimension<D>,
{
    cells
        .par_chunks_exact(D + 1)
        .filter(|cell| is_inverted(points, cell))
        .count()
}

/// The first cell with `det <= 0`, if any.
pub fn first_inverted<const D: usize>(points: &[Point<D>], cells: &[u32]) -> Option<usize>
where
    Dim<D>: Dimension<D>,
{
    cells
        .par_chunks_exact(D + 1)
        .position_first(|cell| is_inverted(points, cell))
}

/// Checks what can be checked before stepping: the mesh is valid, the partition leaves no
/// part of the mesh without a prescribed vertex, every target gives a finite position to every
/// prescribed vertex, and no cell whose vertices are all prescribed is inverted at a target (no
/// schedule could then work). All are input errors (exit code 2).
pub fn check_inputs<const D: usize>(
    mesh: &Mesh<D>,
    part: &Partition,
    targets: &[Vec<Point<D>>],
) -> Result<()>
where
    Dim<D>: Dimension<D>,
{
    if let Some(first) = first_inverted(&mesh.points, &mesh.cells) {
        let inverted = count_inverted(&mesh.points, &mesh.cells);
        return Err(WarpError::InvertedStart { inverted, first }.into());
    }
    part.check(mesh)?;
    if targets.is_empty() {
        return Err(WarpError::NoTarget.into());
    }
    let nb = part.prescribed.len();
    for (k, t) in targets.iter().enumerate() {
        if t.len() != nb {
            return Err(WarpError::TargetLength {
                target: k + 1,
                given: t.len(),
                prescribed: nb,
            }
            .into());
        }
        if let Some(i) = t.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
            return Err(WarpError::NonFiniteTarget {
                target: k + 1,
                vertex: i,
                point: part.prescribed[i],
            }
            .into());
        }
    }
    // Cells with every vertex prescribed are moved rigidly by the targets alone.
    let mut pos = mesh.points.clone();
    for (k, t) in targets.iter().enumerate() {
        place_prescribed(&mut pos, part, t);
        let bad = mesh.cells.par_chunks_exact(D + 1).position_first(|cell| {
            cell.iter().all(|&v| part.is_prescribed[v as usize]) && is_inverted(&pos, cell)
        });
        if let Some(c) = bad {
            return Err(WarpError::PrescribedCellInverted {
                cell: c,
                target: k + 1,
                vertices: mesh.cell(c).to_vec(),
            }
            .into());
        }
    }
    Ok(())
}

/// Moves the prescribed vertices of `part` in `points` to `target` (partition order).
fn place_prescribed<const D: usize>(points: &mut [Point<D>], part: &Partition, target: &[Point<D>])
where
    Dim<D>: Dimension<D>,
{
    for (i, &p) in part.prescribed.iter().enumerate() {
        points[p as usize] = target[i];
    }
}

/// Warps `mesh` through the schedule `targets` (each: the positions of the prescribed vertices
/// of `part`, in partition order) with Algorithm 1's step control, calling `hook` on every
/// accepted mesh and `observer` after it. On success `mesh` sits at the last target and the
/// accepted steps are returned. Hitting a limit is a [`WarpError::StepLimit`] or
/// [`WarpError::HalvingLimit`] saying where (exit code 1); the steps accepted before were all
/// passed to `observer`, and `mesh` is left at the last accepted step.
pub fn warp<const D: usize>(
    mesh: &mut Mesh<D>,
    part: &Partition,
    targets: &[Vec<Point<D>>],
    opts: &WarpOptions,
    hook: &mut StepHook<'_, D>,
    observer: &mut StepObserver<'_, D>,
) -> Result<Vec<StepInfo>>
where
    Dim<D>: Dimension<D>,
{
    check_inputs(mesh, part, targets)?;
    let mut stepper = Stepper::new(mesh, part, opts)?;
    let start = prescribed_positions(mesh, part);
    let mut steps = Vec::new();
    for (k, target) in targets.iter().enumerate() {
        let source = if k == 0 { &start } else { &targets[k - 1] };
        if part.free.is_empty() || source == target {
            // Nothing to solve (or nothing moves): place the boundary, no step.
            place_prescribed(&mut mesh.points, part, target);
            continue;
        }
        let leg = Leg { k, source, target };
        // Position t on the leg: the boundary is source + t (target - source); `along` holds
        // it after every step of the leg.
        let mut t = 0.0f64;
        let mut along = vec![t];
        while t < 1.0 {
            if steps.len() >= opts.max_steps {
                return Err(WarpError::StepLimit {
                    steps: steps.len(),
                    leg: k,
                    along: t,
                    position: k as f64 + t,
                }
                .into());
            }
            let info = stepper.step(mesh, &leg, &mut t, steps.len())?;
            let deformed = mesh.clone();
            hook(mesh, &info)?;
            check_hook(mesh, &deformed, part, &info)?;
            observer(&info, &deformed, mesh)?;
            steps.push(info);
            along.push(t);
            check_progress(&along, k, steps.len(), opts.max_steps)?;
        }
    }
    Ok(steps)
}

/// Steps over which the progress along a leg is measured.
const STALL_WINDOW: usize = 10;

/// How many times faster than over the window the warp would have to go to be given the
/// rest of its step budget.
const STALL_MARGIN: f64 = 10.0;

/// Stops a warp that converges short of its target: when even at ten times the pace of its
/// last [`STALL_WINDOW`] steps (positions `along` on leg `k`) the steps left of `max_steps`
/// would not reach the leg's end, the step limit is certain to come first, so it is reported
/// now ([`WarpError::Stalled`], exit 1) rather than after hundreds of ever smaller steps.
fn check_progress(along: &[f64], k: usize, steps: usize, max_steps: usize) -> Result<()> {
    let n = along.len();
    let t = along[n - 1];
    let left = max_steps.saturating_sub(steps);
    // At the limit itself the step limit says so.
    if n <= STALL_WINDOW || t >= 1.0 || left == 0 {
        return Ok(());
    }
    let moved = t - along[n - 1 - STALL_WINDOW];
    let reach = moved / STALL_WINDOW as f64 * STALL_MARGIN * left as f64;
    if reach >= 1.0 - t {
        return Ok(());
    }
    Err(WarpError::Stalled {
        steps,
        leg: k,
        along: t,
        moved,
        window: STALL_WINDOW,
        left,
    }
    .into())
}

/// One leg of the schedule: from `source` (target `k`, the initial mesh for 0) to `target`
/// (target `k + 1`).
struct Leg<'a, const D: usize> {
    k: usize,
    source: &'a [Point<D>],
    target: &'a [Point<D>],
}

/// The state of the step control across steps: the stiffness matrix and its solver, and the
/// trial positions of the halvings.
struct Stepper<'a, const D: usize> {
    part: &'a Partition,
    opts: &'a WarpOptions,
    stiffness: Stiffness,
    solver: Box<dyn LinearSolver>,
    /// The matrix was assembled on the current mesh (the first step only).
    fresh: bool,
    trial: Vec<Point<D>>,
}

impl<'a, const D: usize> Stepper<'a, D>
where
    Dim<D>: Dimension<D>,
{
    fn new(mesh: &Mesh<D>, part: &'a Partition, opts: &'a WarpOptions) -> Result<Self> {
        let stiffness = Stiffness::new(mesh, part)?;
        let solver = make_solver(&stiffness.ai, D, &opts.solver)?;
        Ok(Stepper {
            part,
            opts,
            stiffness,
            solver,
            fresh: true,
            trial: mesh.points.clone(),
        })
    }

    /// One accepted step from position `t` of `leg` (`accepted` steps before): solve for the
    /// full remaining step, halve until no cell inverts, move `mesh` there and advance `t`.
    fn step(
        &mut self,
        mesh: &mut Mesh<D>,
        leg: &Leg<'_, D>,
        t: &mut f64,
        accepted: usize,
    ) -> Result<StepInfo> {
        if self.opts.mode == Mode::SmallStep && !self.fresh {
            self.stiffness.assemble(mesh)?;
            self.solver.update(&self.stiffness.ai)?;
        }
        self.fresh = false;
        let (di, solve) = self.full_step(mesh, leg.target)?;
        let from = leg.k as f64 + *t;
        let (fraction, halvings, inverted_full_step) = self.halve(mesh, leg, t, &di, accepted)?;
        std::mem::swap(&mut mesh.points, &mut self.trial);
        Ok(StepInfo {
            step: accepted + 1,
            target: leg.k + 1,
            from,
            to: leg.k as f64 + *t,
            fraction,
            halvings,
            inverted_full_step,
            solve,
        })
    }

    /// The displacement of the free vertices (interleaved) for the full remaining step to
    /// `target`: `A_I dX_I = -A_B dX_B`.
    fn full_step(&mut self, mesh: &Mesh<D>, target: &[Point<D>]) -> Result<(Vec<f64>, SolveInfo)> {
        let part = self.part;
        let (nb, nf) = (part.prescribed.len(), part.free.len());
        // Displacement of the prescribed vertices for the full remaining step.
        let mut db = vec![0.0; nb * D];
        let mut centre = Point::<D>::zeros();
        for (i, &p) in part.prescribed.iter().enumerate() {
            let d = target[i] - mesh.points[p as usize];
            db[i * D..i * D + D].copy_from_slice(d.as_slice());
            centre += target[i];
        }
        centre /= nb as f64;
        // rhs = -A_B dX_B; the tolerance reference is the right-hand side of eq. (5) for
        // the absolute target coordinates (centred), as a solve from zero would see it.
        let ab = &self.stiffness.ab;
        let mut rhs = vec![0.0; nf * D];
        ab.mul_interleaved(&db, &mut rhs, D);
        rhs.iter_mut().for_each(|v| *v = -*v);
        let mut xb = vec![0.0; nb * D];
        for (i, tp) in target.iter().enumerate() {
            let d = tp - centre;
            xb[i * D..i * D + D].copy_from_slice(d.as_slice());
        }
        let mut abs_rhs = vec![0.0; nf * D];
        ab.mul_interleaved(&xb, &mut abs_rhs, D);
        let scale: Vec<f64> = (0..D)
            .map(|c| {
                (0..nf)
                    .map(|j| abs_rhs[j * D + c].powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .collect();
        drop(abs_rhs);
        let info = self.solver.solve(&self.stiffness.ai, &mut rhs, D, &scale)?;
        Ok((rhs, info))
    }

    /// Tries `h = 1, 1/2, 1/4, ...` of the remaining way from `t` along `di` until no cell of
    /// the trial positions inverts; leaves them in `self.trial` and `t` at the position
    /// reached. Returns the fraction, the halvings and the cells inverted by the full step.
    fn halve(
        &mut self,
        mesh: &Mesh<D>,
        leg: &Leg<'_, D>,
        t: &mut f64,
        di: &[f64],
        accepted: usize,
    ) -> Result<(f64, u32, usize)> {
        let part = self.part;
        let trial = &mut self.trial;
        let mut h = 1.0f64;
        let mut halvings = 0u32;
        let mut inverted_full = 0usize;
        loop {
            trial.copy_from_slice(&mesh.points);
            for (j, &p) in part.free.iter().enumerate() {
                for c in 0..D {
                    trial[p as usize][c] += h * di[j * D + c];
                }
            }
            let t_new = if halvings == 0 {
                1.0
            } else {
                *t + h * (1.0 - *t)
            };
            for (i, &p) in part.prescribed.iter().enumerate() {
                trial[p as usize] = if halvings == 0 {
                    leg.target[i]
                } else {
                    leg.source[i] + (leg.target[i] - leg.source[i]) * t_new
                };
            }
            let inv = count_inverted(trial, &mesh.cells);
            if halvings == 0 {
                inverted_full = inv;
            }
            if inv == 0 {
                *t = t_new;
                return Ok((h, halvings, inverted_full));
            }
            if halvings >= self.opts.max_halvings {
                return Err(WarpError::HalvingLimit {
                    step: accepted + 1,
                    target: leg.k + 1,
                    position: leg.k as f64 + *t,
                    inverted: inv,
                    halvings,
                    fraction: h,
                    accepted,
                }
                .into());
            }
            halvings += 1;
            h *= 0.5;
        }
    }
}

/// The hook may move only free vertices and must leave every cell valid.
fn check_hook<const D: usize>(
    mesh: &Mesh<D>,
    deformed: &Mesh<D>,
    part: &Partition,
    info: &StepInfo,
) -> Result<()>
where
    Dim<D>: Dimension<D>,
{
    let step = info.step;
    if mesh.cells != deformed.cells || mesh.points.len() != deformed.points.len() {
        return Err(WarpError::HookChangedTopology { step }.into());
    }
    let moved = part
        .prescribed
        .iter()
        .find(|&&p| mesh.points[p as usize] != deformed.points[p as usize]);
    if let Some(&point) = moved {
        return Err(WarpError::HookMovedPrescribed { step, point }.into());
    }
    if let Some(cell) = first_inverted(&mesh.points, &mesh.cells) {
        return Err(WarpError::HookInverted { step, cell }.into());
    }
    Ok(())
}

/// A hook that does nothing (`--improve none`).
pub fn no_improvement<const D: usize>(_: &mut Mesh<D>, _: &StepInfo) -> Result<()> {
    Ok(())
}

/// The positions of the prescribed vertices of `part` in `mesh`, in partition order.
pub fn prescribed_positions<const D: usize>(mesh: &Mesh<D>, part: &Partition) -> Vec<Point<D>>
where
    Dim<D>: Dimension<D>,
{
    part.prescribed
        .iter()
        .map(|&p| mesh.points[p as usize])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::super::assembly::tests::{jittered_cube, jittered_square};
    use super::super::solve::Backend;
    use super::*;
    use crate::geometry::Jacobian;

    fn affine<const D: usize>(m: &Jacobian<D>, b: &Point<D>, x: &Point<D>) -> Point<D> {
        m * x + b
    }

    #[test]
    fn a_warp_converging_short_of_its_target_is_stopped_as_stalled() {
        // Steps halving toward 2/3 of the leg: the pace falls geometrically.
        let mut along = vec![0.0];
        let mut stalled = None;
        for step in 1..200 {
            let t = along[along.len() - 1];
            along.push(t + 0.5 * (2.0 / 3.0 - t));
            if let Err(e) = check_progress(&along, 0, step, 200) {
                stalled = Some((step, e.exit_code()));
                break;
            }
        }
        let (step, code) = stalled.expect("stopped");
        assert_eq!(code, 1);
        assert!(
            (STALL_WINDOW..40).contains(&step),
            "stopped early, at step {step}"
        );
        // Even small steps at a steady pace that reaches the end within the budget go on.
        let steady: Vec<f64> = (0..=150).map(|i| i as f64 / 160.0).collect();
        assert!(check_progress(&steady, 0, 150, 200).is_ok());
        // Fewer steps than the window: not judged yet.
        assert!(check_progress(&[0.0, 1e-9], 0, 1, 200).is_ok());
    }

    /// Warps with no hook, collecting the meshes after each step.
    fn run<const D: usize>(
        mesh: &mut Mesh<D>,
        targets: &[Vec<Point<D>>],
        opts: &WarpOptions,
    ) -> Result<(Vec<StepInfo>, Vec<Mesh<D>>)>
    where
        Dim<D>: Dimension<D>,
    {
        let part = Partition::of_mesh(mesh);
        let mut out = Vec::new();
        let rec = warp(
            mesh,
            &part,
            targets,
            opts,
            &mut no_improvement,
            &mut |_, _, m| {
                out.push(m.clone());
                Ok(())
            },
        )?;
        Ok((rec, out))
    }

    fn max_rel_diff<const D: usize>(a: &[Point<D>], b: &[Point<D>]) -> f64 {
        let scale = b.iter().map(|p| p.norm()).fold(0.0, f64::max);
        a.iter()
            .zip(b)
            .map(|(p, q)| (p - q).norm())
            .fold(0.0, f64::max)
            / scale
    }

    fn check_affine<const D: usize>(mesh0: Mesh<D>, maps: &[(Jacobian<D>, Point<D>)])
    where
        Dim<D>: Dimension<D>,
    {
        let part = Partition::of_mesh(&mesh0);
        for mode in [Mode::SmallStep, Mode::FixedWeights] {
            for backend in [Backend::Direct, Backend::Iterative] {
                let opts = WarpOptions {
                    mode,
                    solver: SolverOptions {
                        backend,
                        ..Default::default()
                    },
                    ..Default::default()
                };
                let targets: Vec<Vec<Point<D>>> = maps
                    .iter()
                    .map(|(m, b)| {
                        prescribed_positions(&mesh0, &part)
                            .iter()
                            .map(|x| affine(m, b, x))
                            .collect()
                    })
                    .collect();
                let mut mesh = mesh0.clone();
                let (rec, meshes) = run(&mut mesh, &targets, &opts).unwrap();
                assert_eq!(rec.len(), maps.len(), "one step per affine target");
                for ((m, b), got) in maps.iter().zip(&meshes) {
                    let want: Vec<Point<D>> =
                        mesh0.points.iter().map(|x| affine(m, b, x)).collect();
                    let e = max_rel_diff(&got.points, &want);
                    assert!(e < 1e-10, "{D}D {mode:?} {backend:?}: affine error {e:e}");
                }
            }
        }
    }

    #[test]
    fn affine_motions_are_reproduced_exactly_2d() {
        let mesh = jittered_square(25, 0.3, 11);
        let m1 = Jacobian::<2>::new(1.2, 0.3, -0.25, 0.9);
        let m2 = Jacobian::<2>::new(0.8, -0.4, 0.35, 1.1);
        let maps = [
            (m1, Point::<2>::new(0.5, -2.0)),
            (m2, Point::<2>::new(-1.0, 3.0)),
        ];
        check_affine(mesh, &maps);
    }

    #[test]
    fn affine_motions_are_reproduced_exactly_3d() {
        let mesh = jittered_cube(8, 0.25, 12);
        let m1 = Jacobian::<3>::new(1.1, 0.2, 0.0, -0.1, 0.9, 0.3, 0.05, -0.2, 1.2);
        let m2 = Jacobian::<3>::new(0.9, -0.3, 0.1, 0.25, 1.05, 0.0, -0.1, 0.15, 0.8);
        let maps = [
            (m1, Point::<3>::new(0.5, -2.0, 1.0)),
            (m2, Point::<3>::new(-1.0, 3.0, 0.25)),
        ];
        check_affine(mesh, &maps);
    }

    /// A non-affine motion of the boundary of the unit square or cube.
    fn bump<const D: usize>(x: &Point<D>) -> Point<D> {
        let mut d = Point::<D>::zeros();
        d[0] = 0.08 * (std::f64::consts::PI * x[1]).sin() * x[0];
        d[1] = 0.06 * (3.0 * x[0]).cos() * x[1] * x[1];
        d
    }

    #[test]
    fn fixed_weights_mode_is_linear() {
        let mesh0 = jittered_square(21, 0.3, 13);
        let part = Partition::of_mesh(&mesh0);
        let xb = prescribed_positions(&mesh0, &part);
        // Out in 8 steps and back in 8.
        let amount = |j: usize| {
            if j <= 8 {
                j as f64 / 8.0
            } else {
                (16 - j) as f64 / 8.0
            }
        };
        let target = |a: f64| -> Vec<Point<2>> { xb.iter().map(|x| x + bump(x) * a).collect() };
        let targets: Vec<Vec<Point<2>>> = (1..=16).map(|j| target(amount(j))).collect();
        let opts = WarpOptions {
            mode: Mode::FixedWeights,
            ..Default::default()
        };
        let mut mesh = mesh0.clone();
        let (rec, meshes) = run(&mut mesh, &targets, &opts).unwrap();
        assert_eq!(rec.len(), 16);
        assert!(max_rel_diff(&mesh.points, &mesh0.points) < 1e-9);
        // Each target equals the one-step warp to it, and the motion is not affine (so the
        // test could fail): the interior moved differently from a small-step warp.
        for (j, m) in meshes.iter().enumerate().take(8) {
            let mut one = mesh0.clone();
            run(&mut one, &[targets[j].clone()], &opts).unwrap();
            assert!(
                max_rel_diff(&m.points, &one.points) < 1e-9,
                "target {}",
                j + 1
            );
        }
        let mut small = mesh0.clone();
        run(&mut small, &targets[..8], &WarpOptions::default()).unwrap();
        assert!(max_rel_diff(&small.points, &meshes[7].points) > 1e-6);
    }

    /// A jittered square with the cells near its centre removed (a hole, boundary id 2 once
    /// the unused points are dropped).
    fn holed_square(n: usize, radius: f64) -> Mesh<2> {
        let m = jittered_square(n, 0.2, 17);
        let c = Point::<2>::new(0.5, 0.5);
        let mut keep = Vec::new();
        for cell in m.cells.chunks_exact(3) {
            let g = (m.points[cell[0] as usize]
                + m.points[cell[1] as usize]
                + m.points[cell[2] as usize])
                / 3.0;
            if (g - c).norm() > radius {
                keep.extend_from_slice(cell);
            }
        }
        let mut map = vec![u32::MAX; m.n_points()];
        let mut pts = Vec::new();
        for v in keep.iter_mut() {
            if map[*v as usize] == u32::MAX {
                map[*v as usize] = pts.len() as u32;
                pts.push(m.points[*v as usize]);
            }
            *v = map[*v as usize];
        }
        Mesh::new(pts, keep, None, false).unwrap()
    }

    /// Rotates the hole's vertices (boundary id of the vertex nearest the centre) by `deg`
    /// degrees about their centroid; the outer boundary stays.
    fn rotate_hole(mesh: &Mesh<2>, part: &Partition, deg: f64) -> Vec<Point<2>> {
        let c0 = Point::<2>::new(0.5, 0.5);
        let inner = (0..mesh.n_points())
            .filter(|&p| mesh.is_prescribed(p))
            .min_by(|&a, &b| {
                (mesh.points[a] - c0)
                    .norm()
                    .total_cmp(&(mesh.points[b] - c0).norm())
            })
            .map(|p| mesh.boundary_id[p])
            .unwrap();
        let hole: Vec<usize> = (0..mesh.n_points())
            .filter(|&p| mesh.boundary_id[p] == inner)
            .collect();
        let c = hole.iter().map(|&p| mesh.points[p]).sum::<Point<2>>() / hole.len() as f64;
        let a = deg.to_radians();
        let r = Jacobian::<2>::new(a.cos(), -a.sin(), a.sin(), a.cos());
        part.prescribed
            .iter()
            .map(|&p| {
                let x = mesh.points[p as usize];
                if mesh.boundary_id[p as usize] == inner {
                    c + r * (x - c)
                } else {
                    x
                }
            })
            .collect()
    }

    #[test]
    fn large_motion_halves_and_stays_valid() {
        let mesh0 = holed_square(21, 0.2);
        assert_eq!(mesh0.boundary_id.iter().max(), Some(&2));
        let part = Partition::of_mesh(&mesh0);
        let t = rotate_hole(&mesh0, &part, 60.0);
        let mut mesh = mesh0.clone();
        let (rec, meshes) =
            run(&mut mesh, std::slice::from_ref(&t), &WarpOptions::default()).unwrap();
        assert!(rec[0].halvings > 0 && rec[0].inverted_full_step > 0);
        for m in &meshes {
            assert_eq!(count_inverted(&m.points, &m.cells), 0);
        }
        assert_eq!(prescribed_positions(&mesh, &part), t);
        // The schedule positions increase to exactly 1, each step from where the last ended.
        assert!(rec.windows(2).all(|w| w[0].to == w[1].from));
        assert!(rec.windows(2).all(|w| w[0].to < w[1].to));
        assert_eq!(rec.last().unwrap().to, 1.0);
    }

    #[test]
    fn limits_stop_with_a_clear_error_after_valid_steps() {
        let mesh0 = holed_square(21, 0.2);
        let part = Partition::of_mesh(&mesh0);
        let t = rotate_hole(&mesh0, &part, 150.0);
        let opts = WarpOptions {
            max_halvings: 8,
            ..Default::default()
        };
        let mut seen = 0;
        let e = warp(
            &mut mesh0.clone(),
            &part,
            std::slice::from_ref(&t),
            &opts,
            &mut no_improvement,
            &mut |_, _, m| {
                assert_eq!(count_inverted(&m.points, &m.cells), 0);
                seen += 1;
                Ok(())
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("halving limit"), "{e}");
        assert!(
            e.to_string()
                .contains(&format!("{seen} steps were accepted")),
            "{e}"
        );
        assert_eq!(e.exit_code(), 1);
        let opts = WarpOptions {
            max_steps: 2,
            ..Default::default()
        };
        let e = run(&mut mesh0.clone(), &[t], &opts).unwrap_err();
        assert!(e.to_string().contains("step limit"), "{e}");
        assert_eq!(e.exit_code(), 1);
    }

    #[test]
    fn bad_inputs_are_reported() {
        let mesh = jittered_square(6, 0.2, 15);
        let part = Partition::of_mesh(&mesh);
        let xb = prescribed_positions(&mesh, &part);
        let opts = WarpOptions::default();
        let mut nan = xb.clone();
        nan[3].x = f64::NAN;
        let e = run(&mut mesh.clone(), &[nan], &opts).unwrap_err();
        assert!(e.to_string().contains("non-finite"), "{e}");
        assert_eq!(e.exit_code(), 2);
        let e = run(&mut mesh.clone(), &[xb[1..].to_vec()], &opts).unwrap_err();
        assert!(e.to_string().contains("positions given"), "{e}");
        // A corner triangle has all three vertices on the boundary: swap two of its vertices'
        // targets to invert it.
        let corner = (0..mesh.n_cells())
            .find(|&c| mesh.cell(c).iter().all(|&v| mesh.is_prescribed(v as usize)))
            .unwrap();
        let cell = mesh.cell(corner);
        let mut flip = xb.clone();
        let (i, j) = (
            part.slot[cell[0] as usize] as usize,
            part.slot[cell[1] as usize] as usize,
        );
        flip.swap(i, j);
        let e = run(&mut mesh.clone(), &[flip], &opts).unwrap_err();
        assert!(e.to_string().contains("all its vertices prescribed"), "{e}");
        assert_eq!(e.exit_code(), 2);
        // An inverted starting mesh points to untangling.
        let mut inv = mesh.clone();
        let free = part.free[0] as usize;
        inv.points[free] = Point::<2>::new(5.0, 5.0);
        let e = run(&mut inv, std::slice::from_ref(&xb), &opts).unwrap_err();
        assert!(e.to_string().contains("untangle"), "{e}");
        assert_eq!(e.exit_code(), 2);
    }

    #[test]
    fn hook_runs_and_its_violations_are_caught() {
        let mesh0 = jittered_square(10, 0.2, 16);
        let part = Partition::of_mesh(&mesh0);
        let t: Vec<Point<2>> = prescribed_positions(&mesh0, &part)
            .iter()
            .map(|x| x + bump(x))
            .collect();
        let mut calls = 0;
        let mut mesh = mesh0.clone();
        warp(
            &mut mesh,
            &part,
            std::slice::from_ref(&t),
            &WarpOptions::default(),
            &mut |_, info| {
                calls += 1;
                assert_eq!(info.step, calls);
                Ok(())
            },
            &mut |_, _, _| Ok(()),
        )
        .unwrap();
        assert!(calls >= 1);
        let p0 = part.prescribed[0] as usize;
        let e = warp(
            &mut mesh0.clone(),
            &part,
            &[t],
            &WarpOptions::default(),
            &mut |m, _| {
                m.points[p0].x += 0.1;
                Ok(())
            },
            &mut |_, _, _| Ok(()),
        )
        .unwrap_err();
        assert!(e.to_string().contains("moved prescribed point"), "{e}");
    }
}
