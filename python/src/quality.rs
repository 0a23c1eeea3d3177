//! `quality` and `improve`: the inverse mean ratio per cell and the mesh quality improvement of
//! `ventrack quality` and `ventrack improve`.

use crate::convert;
use crate::convert::Buffer;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use ventrack::geometry::{Dim, Dimension, Mesh};
use ventrack::io::boundary_from_fixed;
use ventrack::quality::{cell_qualities, ImproveReport, Improver, Method, QualityStats};

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(quality, m)?)?;
    m.add_function(wrap_pyfunction!(quality_stats, m)?)?;
    m.add_function(wrap_pyfunction!(improve, m)?)?;
    Ok(())
}

/// The inverse mean ratio of every cell (from |det| for inverted cells) and the inverted flags.
#[pyfunction]
fn quality<'py>(
    py: Python<'py>,
    points: Bound<'py, PyAny>,
    cells: Bound<'py, PyAny>,
) -> PyResult<(Py<Buffer>, Py<Buffer>)> {
    fn q<const D: usize>(m: &Mesh<D>) -> (Vec<f64>, Vec<bool>)
    where
        Dim<D>: Dimension<D>,
    {
        cell_qualities(m).iter().map(|c| (c.q, c.inverted)).unzip()
    }
    let (q, inv) = match convert::dim(&points)? {
        3 => {
            let m = convert::mesh::<3>(&points, &cells)?;
            crate::detached(py, || q(&m))
        }
        _ => {
            let m = convert::mesh::<2>(&points, &cells)?;
            crate::detached(py, || q(&m))
        }
    };
    let n = q.len();
    Ok((convert::f64s(py, q, &[n])?, convert::bools(py, inv, &[n])?))
}

/// The quality statistics of `ventrack quality --json` (its `stats`), as JSON.
#[pyfunction]
fn quality_stats(
    py: Python<'_>,
    points: Bound<'_, PyAny>,
    cells: Bound<'_, PyAny>,
) -> PyResult<String> {
    let s = match convert::dim(&points)? {
        3 => {
            let m = convert::mesh::<3>(&points, &cells)?;
            crate::detached(py, || QualityStats::of(&m))
        }
        _ => {
            let m = convert::mesh::<2>(&points, &cells)?;
            crate::detached(py, || QualityStats::of(&m))
        }
    };
    convert::json(&s)
}

/// Improves a mesh as `ventrack improve` does: `fixed` (one flag per point) marks the vertices
/// that stay, as the `fixed` array of a mesh file does; without it the topological boundary
/// stays. Returns the new points, the (oriented) cells and the report as JSON.
#[pyfunction]
#[pyo3(signature = (points, cells, fixed, method, tol))]
fn improve<'py>(
    py: Python<'py>,
    points: Bound<'py, PyAny>,
    cells: Bound<'py, PyAny>,
    fixed: Option<Bound<'py, PyAny>>,
    method: &str,
    tol: f64,
) -> PyResult<Improved> {
    let method: Method = method.parse().map_err(crate::py_err)?;
    if !(tol.is_finite() && tol > 0.0) {
        return Err(PyValueError::new_err(format!(
            "tol must be a positive number, got {tol}"
        )));
    }
    let mut improver = Improver::new(method);
    improver.newton.tol = tol;
    let fixed = match &fixed {
        Some(f) => Some(convert::read::<u8>(f, "fixed")?.0),
        None => None,
    };
    match convert::dim(&points)? {
        3 => {
            let m = convert::mesh::<3>(&points, &cells)?;
            run::<3>(py, m, fixed, &improver)
        }
        _ => {
            let m = convert::mesh::<2>(&points, &cells)?;
            run::<2>(py, m, fixed, &improver)
        }
    }
}

type Improved = (Py<Buffer>, Py<Buffer>, String);

fn run<const D: usize>(
    py: Python<'_>,
    mut mesh: Mesh<D>,
    fixed: Option<Vec<u8>>,
    improver: &Improver,
) -> PyResult<Improved>
where
    Dim<D>: Dimension<D>,
{
    if let Some(f) = fixed {
        if f.len() != mesh.n_points() {
            return Err(PyValueError::new_err(format!(
                "fixed has {} values for {} points",
                f.len(),
                mesh.n_points()
            )));
        }
        let f: Vec<bool> = f.iter().map(|&x| x != 0).collect();
        boundary_from_fixed(&mut mesh, &f);
    }
    let free = (0..mesh.n_points())
        .filter(|&p| !mesh.is_prescribed(p))
        .count();
    let (mesh, report, seconds) = crate::detached(py, || {
        let t = std::time::Instant::now();
        let r = if free == 0 {
            Ok(ImproveReport::default())
        } else {
            improver.improve(&mut mesh)
        };
        r.map(|r| (mesh, r, t.elapsed().as_secs_f64()))
    })
    .map_err(crate::py_err)?;
    let json = report_json(&report, free, seconds, &QualityStats::of(&mesh));
    Ok((
        convert::points_buffer(py, &mesh.points)?,
        convert::cells_buffer(py, &mesh.cells, D + 1)?,
        json.to_string(),
    ))
}

/// The report of every stage that ran, with the time the improvement took.
fn report_json(
    r: &ImproveReport,
    free: usize,
    seconds: f64,
    after: &QualityStats,
) -> serde_json::Value {
    let newton = r.newton.as_ref().map(|n| {
        serde_json::json!({
            "f_before": n.f_before,
            "f_after": n.f_after,
            "iterations": n.iterations,
            "cg_iterations": n.cg_iterations,
            "gradient_steps": n.gradient_steps,
            "free_vertices": n.free_vertices,
            "cells": n.cells,
            "termination": format!("{:?}", n.termination),
        })
    });
    let ps = r.pattern_search.as_ref().map(|p| {
        serde_json::json!({
            "worst_before": p.worst_before,
            "worst_after": p.worst_after,
            "avg_before": p.avg_before,
            "avg_after": p.avg_after,
            "passes": p.passes,
            "moves": p.moves,
        })
    });
    let untangle = r.untangle.as_ref().map(|u| {
        serde_json::json!({
            "inverted_before": u.inverted_before,
            "inverted_after": u.inverted_after,
            "sweeps": u.sweeps,
        })
    });
    serde_json::json!({
        "free_vertices": free,
        "seconds": seconds,
        "untangle": untangle,
        "newton": newton,
        "pattern_search": ps,
        "quality": after,
    })
}
