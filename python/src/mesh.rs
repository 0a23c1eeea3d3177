//! `mesh_from_mask` and `triangulate`: the initial meshes of `ventrack mesh`, and `chan_vese`.

use crate::convert::{self, Buffer};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use ventrack::geometry::{Dim, Dimension, Mesh, Point, Surface};
use ventrack::image::Volume;
use ventrack::levelset::{self, ChanVeseParams, InitLevelSet};
use ventrack::meshing::{
    self, Domain, GridLevelSet, RegionMode, StuffingOptions, TriangulateOptions,
};
use ventrack::quality::QualityStats;

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(mesh_from_mask, m)?)?;
    m.add_function(wrap_pyfunction!(triangulate, m)?)?;
    m.add_function(wrap_pyfunction!(chan_vese, m)?)?;
    Ok(())
}

/// A mesh as (points, cells, region per cell, boundary_id per point, report JSON).
type MeshOut = (Py<Buffer>, Py<Buffer>, Py<Buffer>, Py<Buffer>, String);

fn mesh_out<const D: usize>(
    py: Python<'_>,
    m: &Mesh<D>,
    report: serde_json::Value,
) -> PyResult<MeshOut>
where
    Dim<D>: Dimension<D>,
{
    let region: Vec<f64> = m.regions.iter().map(|&r| f64::from(r)).collect();
    let bid: Vec<f64> = m.boundary_id.iter().map(|&b| f64::from(b)).collect();
    let (nc, np) = (m.n_cells(), m.n_points());
    Ok((
        convert::points_buffer(py, &m.points)?,
        convert::cells_buffer(py, &m.cells, D + 1)?,
        convert::f64s(py, region, &[nc])?,
        convert::f64s(py, bid, &[np])?,
        report.to_string(),
    ))
}

fn regions(s: &str) -> PyResult<RegionMode> {
    serde_json::from_value(serde_json::json!(s)).map_err(|_| {
        PyValueError::new_err(format!(
            "unknown regions '{s}' (expected holes, cavity or csf)"
        ))
    })
}

fn triangulate_options(
    min_angle: f64,
    max_area: Option<f64>,
    size: Option<f64>,
    grade: f64,
    regions: &str,
    split_boundary: bool,
) -> PyResult<TriangulateOptions> {
    Ok(TriangulateOptions {
        min_angle,
        max_area: max_area.or(size.map(TriangulateOptions::area_for_size)),
        grade,
        regions: self::regions(regions)?,
        split_boundary,
        ..TriangulateOptions::default()
    })
}

fn run_triangulate(
    py: Python<'_>,
    surface: Surface<2>,
    opts: &TriangulateOptions,
) -> PyResult<MeshOut> {
    let r = crate::detached(py, || meshing::triangulate(&surface, opts)).map_err(crate::py_err)?;
    let report = serde_json::json!({
        "dimension": 2,
        "vertices": r.mesh.n_points(),
        "cells": r.mesh.n_cells(),
        "input_points": r.input_points,
        "small_angles": r.small_angles.len(),
        "all_prescribed": r.all_prescribed.len(),
        "size": r.size,
        "quality": QualityStats::of(&r.mesh),
    });
    mesh_out(py, &r.mesh, report)
}

/// Constrained Delaunay triangles from closed loops (outer counter-clockwise, holes clockwise,
/// or any orientation with `fix_orientation`); the loops' points come first, in order.
#[pyfunction]
#[pyo3(signature = (loops, min_angle, max_area, size, grade, regions, split_boundary, fix_orientation))]
#[allow(clippy::too_many_arguments)]
fn triangulate(
    py: Python<'_>,
    loops: Vec<Bound<'_, PyAny>>,
    min_angle: f64,
    max_area: Option<f64>,
    size: Option<f64>,
    grade: f64,
    regions: &str,
    split_boundary: bool,
    fix_orientation: bool,
) -> PyResult<MeshOut> {
    let loops: Vec<Vec<Point<2>>> = loops
        .iter()
        .enumerate()
        .map(|(k, l)| convert::points::<2>(l, &format!("loops[{k}]")))
        .collect::<PyResult<_>>()?;
    let mut surface = Surface::from_loops(&loops).map_err(|e| crate::py_err(e.into()))?;
    if fix_orientation {
        surface = Domain::orient_loops(&surface).map_err(crate::py_err)?;
    }
    let opts = triangulate_options(min_angle, max_area, size, grade, regions, split_boundary)?;
    run_triangulate(py, surface, &opts)
}

/// The mesh of a mask's nonzero voxels: triangles for one slice (marching squares, then
/// constrained Delaunay), tetrahedra by isosurface stuffing for a volume (a mask, or a level set
/// negative inside).
#[pyfunction]
#[pyo3(signature = (data, dims, spacing, origin, min_angle, max_area, size, grade, regions, split))]
#[allow(clippy::too_many_arguments)]
fn mesh_from_mask(
    py: Python<'_>,
    data: Bound<'_, PyAny>,
    dims: [usize; 3],
    spacing: [f64; 3],
    origin: [f64; 3],
    min_angle: f64,
    max_area: Option<f64>,
    size: Option<f64>,
    grade: f64,
    regions: &str,
    split: bool,
) -> PyResult<MeshOut> {
    let vol = convert::volume(&data, dims, spacing, origin, "mask")?;
    if vol.is_2d() {
        if !vol.data.iter().any(|&v| v > 0.0) {
            return Err(PyValueError::new_err(
                "mask: empty mask: no nonzero pixel, nothing to mesh",
            ));
        }
        let phi = vol.with_data(
            vol.data
                .iter()
                .map(|&v| if v > 0.0 { -0.5 } else { 0.5 })
                .collect(),
        );
        let surface = levelset::marching_squares(&phi, 0.0).map_err(crate::py_err)?;
        let opts = triangulate_options(min_angle, max_area, size, grade, regions, false)?;
        return run_triangulate(py, surface, &opts);
    }
    let h = size.unwrap_or_else(|| 2.0 * vol.spacing.iter().cloned().fold(f64::INFINITY, f64::min));
    let mesh = crate::detached(py, || stuff(&vol, h, grade, split)).map_err(crate::py_err)?;
    let report = serde_json::json!({
        "dimension": 3,
        "vertices": mesh.n_points(),
        "cells": mesh.n_cells(),
        "boundary_vertices": mesh.prescribed().len(),
        "all_prescribed": meshing::count_all_prescribed(&mesh),
        "size": h,
        "quality": QualityStats::of(&mesh),
    });
    mesh_out(py, &mesh, report)
}

fn stuff(vol: &Volume, size: f64, grade: f64, split: bool) -> ventrack::Result<Mesh<3>> {
    let phi = meshing::volume_level_set(vol)?;
    let outer = GridLevelSet::new(&phi)?;
    let opts = StuffingOptions {
        size,
        split_prescribed: split,
        grade,
        ..Default::default()
    };
    meshing::stuff(&outer, &opts)
}

/// Chan-Vese segmentation with scikit-image's parameters; returns (mask as float32 0/1, level
/// set in ventrack's sign, JSON with iterations, converged, c1, c2).
#[pyfunction]
#[pyo3(signature = (data, dims, mu, lambda1, lambda2, tol, max_num_iter, dt, init))]
#[allow(clippy::too_many_arguments)]
fn chan_vese(
    py: Python<'_>,
    data: Bound<'_, PyAny>,
    dims: [usize; 3],
    mu: f64,
    lambda1: f64,
    lambda2: f64,
    tol: f64,
    max_num_iter: usize,
    dt: f64,
    init: Option<Bound<'_, PyAny>>,
) -> PyResult<(Py<Buffer>, Py<Buffer>, String)> {
    let image = convert::volume(&data, dims, [1.0; 3], [0.0; 3], "image")?;
    let init = match init {
        None => InitLevelSet::Checkerboard,
        Some(a) => InitLevelSet::LevelSet(convert::volume(
            &a,
            dims,
            [1.0; 3],
            [0.0; 3],
            "init_level_set",
        )?),
    };
    let params = ChanVeseParams {
        mu,
        lambda1,
        lambda2,
        tol,
        max_num_iter,
        dt,
        ..ChanVeseParams::default()
    };
    let r = crate::detached(py, || levelset::chan_vese(&image, &params, &init))
        .map_err(crate::py_err)?;
    let n = r.phi.len();
    let report = serde_json::json!({
        "iterations": r.iterations,
        "converged": r.converged,
        "c1": r.c1,
        "c2": r.c2,
    });
    Ok((
        convert::f32s(py, r.mask().data, &[n])?,
        convert::f32s(py, r.phi.data, &[n])?,
        report.to_string(),
    ))
}
