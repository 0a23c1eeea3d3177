//! `femwarp`: FEMWARP with Algorithm 1's step control, as `ventrack warp` runs it.

use crate::convert::{self, Buffer};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use ventrack::geometry::{Dim, Dimension, Mesh, Point};
use ventrack::io::boundary_from_fixed;
use ventrack::quality::StepRecord;
use ventrack::quality::{step_hook, Improver, Method};
use ventrack::warp::{warp, Mode, Partition, SolverOptions, StepInfo, WarpOptions};

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(femwarp, m)?)?;
    Ok(())
}

/// Warps a mesh: `boundary_ids` are the prescribed vertices, `targets` one `(k, D)` array per
/// target with the positions of `boundary_ids` in their order. Returns every accepted step as
/// (improved points, deformed points, the step as JSON).
#[pyfunction]
#[pyo3(signature = (points, cells, boundary_ids, targets, improve, mode, max_halvings, max_steps, rtol))]
#[allow(clippy::too_many_arguments)]
fn femwarp(
    py: Python<'_>,
    points: Bound<'_, PyAny>,
    cells: Bound<'_, PyAny>,
    boundary_ids: Bound<'_, PyAny>,
    targets: Vec<Bound<'_, PyAny>>,
    improve: &str,
    mode: &str,
    max_halvings: u32,
    max_steps: usize,
    rtol: f64,
) -> PyResult<Steps> {
    let method: Method = improve.parse().map_err(crate::py_err)?;
    let mode: Mode = serde_json::from_value(serde_json::json!(mode)).map_err(|_| {
        PyValueError::new_err(format!(
            "unknown mode '{mode}' (expected small-step or fixed)"
        ))
    })?;
    if !(rtol > 0.0 && rtol < 1.0) {
        return Err(PyValueError::new_err(format!(
            "rtol must be in (0, 1), got {rtol}"
        )));
    }
    let opts = WarpOptions {
        mode,
        solver: SolverOptions {
            rtol,
            ..Default::default()
        },
        max_halvings,
        max_steps,
        ..WarpOptions::default()
    };
    let (ids, _) = convert::read::<u32>(&boundary_ids, "boundary_ids")?;
    match convert::dim(&points)? {
        3 => {
            let m = convert::mesh::<3>(&points, &cells)?;
            run::<3>(py, m, &ids, &targets, method, &opts)
        }
        _ => {
            let m = convert::mesh::<2>(&points, &cells)?;
            run::<2>(py, m, &ids, &targets, method, &opts)
        }
    }
}

type Steps = Vec<(Py<Buffer>, Py<Buffer>, String)>;

fn run<const D: usize>(
    py: Python<'_>,
    mut mesh: Mesh<D>,
    ids: &[u32],
    targets: &[Bound<'_, PyAny>],
    method: Method,
    opts: &WarpOptions,
) -> PyResult<Steps>
where
    Dim<D>: Dimension<D>,
{
    let n = mesh.n_points();
    let mut fixed = vec![false; n];
    for &id in ids {
        let p = id as usize;
        if p >= n {
            return Err(PyValueError::new_err(format!(
                "boundary_ids: vertex {id} does not exist (the mesh has {n} points)"
            )));
        }
        if fixed[p] {
            return Err(PyValueError::new_err(format!(
                "boundary_ids: vertex {id} is listed twice"
            )));
        }
        fixed[p] = true;
    }
    boundary_from_fixed(&mut mesh, &fixed);
    let part = Partition::of_mesh(&mesh);
    let mut goals = Vec::with_capacity(targets.len());
    for (k, t) in targets.iter().enumerate() {
        let name = format!("targets[{k}]");
        let pts = convert::points::<D>(t, &name)?;
        if pts.len() != ids.len() {
            return Err(PyValueError::new_err(format!(
                "{name} has {} rows for {} boundary_ids",
                pts.len(),
                ids.len()
            )));
        }
        let mut goal = vec![Point::<D>::zeros(); ids.len()];
        for (r, &id) in ids.iter().enumerate() {
            goal[part.slot[id as usize] as usize] = pts[r];
        }
        goals.push(goal);
    }
    let interrupt = crate::Interrupt::new();
    let steps = interrupt.run(py, || {
        let mut hook = step_hook::<D, StepInfo>(Improver::new(method));
        let mut steps = Vec::new();
        let r = warp(
            &mut mesh,
            &part,
            &goals,
            opts,
            &mut hook,
            &mut |info, raw, improved| {
                let rec = StepRecord::of(info, raw, improved);
                steps.push((improved.points.clone(), raw.points.clone(), step_json(&rec)));
                interrupt.check()
            },
        );
        r.map(|_| steps)
    })?;
    steps
        .into_iter()
        .map(|(p, raw, info)| {
            Ok((
                convert::points_buffer(py, &p)?,
                convert::points_buffer(py, &raw)?,
                info.to_string(),
            ))
        })
        .collect()
}

/// One row of the step table (`quality.csv` of `ventrack warp`).
fn step_json(r: &StepRecord) -> serde_json::Value {
    let i = &r.info;
    serde_json::json!({
        "step": i.step,
        "target": i.target,
        "from": i.from,
        "to": i.to,
        "fraction": i.fraction,
        "halvings": i.halvings,
        "inverted_full_step": i.inverted_full_step,
        "solve_iterations": i.solve.iterations,
        "solve_residual": i.solve.residual,
        "deformed": r.before,
        "improved": r.after,
    })
}
