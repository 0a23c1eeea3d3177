//! `track` (the whole pipeline in memory, with a sink that keeps everything) and `run` (a
//! scenario into its output folder, as `ventrack run`).

use crate::convert::{self, Buffer};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::PathBuf;
use ventrack::geometry::{Dim, Dimension, Mesh, Surface};
use ventrack::image::{Connectivity, SegmentParams, Side};
use ventrack::io::record::Record;
use ventrack::levelset::Contour;
use ventrack::pipeline::{
    self, MemorySink, Mesher, RunOptions, Scan, Scenario, Sink, Step, TrackConfig,
};

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(track, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    Ok(())
}

/// A required item of a scan dict.
fn item<'py, T: FromPyObjectOwned<'py>>(
    d: &Bound<'py, PyDict>,
    k: usize,
    key: &str,
) -> PyResult<T> {
    d.get_item(key)?
        .ok_or_else(|| PyValueError::new_err(format!("scans[{k}]: missing '{key}'")))?
        .extract::<T>()
        .map_err(|e| {
            PyValueError::new_err(format!("scans[{k}]['{key}']: {}", Into::<PyErr>::into(e)))
        })
}

/// An optional item (absent or None).
fn opt<'py, T: FromPyObjectOwned<'py>>(
    d: &Bound<'py, PyDict>,
    k: usize,
    key: &str,
) -> PyResult<Option<T>> {
    match d.get_item(key)? {
        Some(v) if !v.is_none() => v.extract::<T>().map(Some).map_err(|e| {
            PyValueError::new_err(format!("scans[{k}]['{key}']: {}", Into::<PyErr>::into(e)))
        }),
        _ => Ok(None),
    }
}

/// One scan from the dict the Python layer normalised.
fn scan<const D: usize>(d: &Bound<'_, PyDict>, k: usize) -> PyResult<Scan<D>> {
    let dims: [usize; 3] = item(d, k, "dims")?;
    let spacing: [f64; 3] = item(d, k, "spacing")?;
    let origin: [f64; 3] = item(d, k, "origin")?;
    let direction: [f64; 9] = item(d, k, "direction")?;
    let data: Bound<'_, PyAny> = item(d, k, "image")?;
    let name = format!("scans[{k}]");
    let image = convert::oriented_volume(
        &data,
        dims,
        spacing,
        origin,
        direction,
        &format!("{name}['image']"),
    )?;
    let mut s = Scan::<D>::new(
        opt::<String>(d, k, "name")?.unwrap_or(name.clone()),
        item(d, k, "time")?,
        image,
    )
    .map_err(crate::py_err)?;
    let seeds: Vec<Vec<usize>> = opt(d, k, "seeds")?.unwrap_or_default();
    let at = |v: &Vec<usize>, i: usize| v.get(i).copied().unwrap_or(0);
    s.segmentation = SegmentParams {
        filter: opt(d, k, "filter")?,
        threshold: opt(d, k, "threshold")?,
        side: if opt::<bool>(d, k, "above")?.unwrap_or(false) {
            Side::Above
        } else {
            Side::Below
        },
        connectivity: Connectivity::Face,
        seeds: seeds
            .iter()
            .map(|v| [at(v, 0), at(v, 1), at(v, 2)])
            .collect(),
        keep: opt(d, k, "keep")?.unwrap_or(1),
    };
    s.brain_threshold = opt(d, k, "brain_threshold")?;
    s.follow = opt(d, k, "follow")?.unwrap_or(true);
    if let Some(t) = opt::<Bound<'_, PyAny>>(d, k, "truth")? {
        let truth = convert::oriented_volume(
            &t,
            dims,
            spacing,
            origin,
            direction,
            &format!("{name}['truth']"),
        )?;
        s = s.with_truth(truth).map_err(crate::py_err)?;
    }
    Ok(s)
}

/// Keeps everything in memory and checks for Ctrl-C after every step.
struct Keep<'a, const D: usize> {
    memory: MemorySink<D>,
    interrupt: &'a crate::Interrupt,
}

impl<const D: usize> Sink<D> for Keep<'_, D> {
    fn note(&mut self, line: &str) {
        Sink::<D>::note(&mut self.memory, line);
    }
    fn step(&mut self, step: &Step<'_, D>) -> ventrack::Result<()> {
        self.memory.step(step)?;
        self.interrupt.check()
    }
    fn finish(&mut self, record: &Record) -> ventrack::Result<()> {
        Sink::<D>::finish(&mut self.memory, record)
    }
}

/// Runs the pipeline on in-memory scans (dicts: image (flat, `i` fastest), dims, spacing,
/// origin, time, and the optional segmentation settings). Returns a dict of buffers and JSON.
#[pyfunction]
#[pyo3(signature = (scans, config))]
fn track<'py>(
    py: Python<'py>,
    scans: Vec<Bound<'py, PyDict>>,
    config: Option<&str>,
) -> PyResult<Bound<'py, PyDict>> {
    let config: TrackConfig = match config {
        None => TrackConfig::default(),
        Some(c) => {
            serde_json::from_str(c).map_err(|e| PyValueError::new_err(format!("config: {e}")))?
        }
    };
    let Some(first) = scans.first() else {
        return Err(PyValueError::new_err("scans: no scan given"));
    };
    let dims: [usize; 3] = item(first, 0, "dims")?;
    if dims[2] == 1 {
        track_d::<2>(py, &scans, &config)
    } else {
        track_d::<3>(py, &scans, &config)
    }
}

fn track_d<'py, const D: usize>(
    py: Python<'py>,
    scans: &[Bound<'py, PyDict>],
    config: &TrackConfig,
) -> PyResult<Bound<'py, PyDict>>
where
    Dim<D>: Dimension<D> + Contour<D> + Mesher<D>,
{
    let scans: Vec<Scan<D>> = scans
        .iter()
        .enumerate()
        .map(|(k, d)| scan::<D>(d, k))
        .collect::<PyResult<_>>()?;
    let interrupt = crate::Interrupt::new();
    let mut sink = Keep {
        memory: MemorySink::default(),
        interrupt: &interrupt,
    };
    let tracking = interrupt.run(py, || pipeline::track(&scans, config, &mut sink))?;
    let memory = sink.memory;
    let out = PyDict::new(py);
    let meshes = PyList::empty(py);
    for m in &tracking.meshes {
        meshes.append(mesh_tuple(py, m)?)?;
    }
    let boundaries = PyList::empty(py);
    for s in &tracking.boundaries {
        boundaries.append(surface_tuple(py, s)?)?;
    }
    let steps = PyList::empty(py);
    for (t, m) in &memory.steps {
        steps.append((*t, convert::points_buffer(py, &m.points)?))?;
    }
    out.set_item("meshes", meshes)?;
    out.set_item("boundaries", boundaries)?;
    out.set_item("steps", steps)?;
    out.set_item("record", convert::json(&tracking.record)?)?;
    out.set_item("notes", memory.notes)?;
    Ok(out)
}

/// A mesh's points, cells, regions and boundary ids.
type MeshBuffers = (Py<Buffer>, Py<Buffer>, Py<Buffer>, Py<Buffer>);

fn mesh_tuple<const D: usize>(py: Python<'_>, m: &Mesh<D>) -> PyResult<MeshBuffers>
where
    Dim<D>: Dimension<D>,
{
    let region: Vec<f64> = m.regions.iter().map(|&r| f64::from(r)).collect();
    let bid: Vec<f64> = m.boundary_id.iter().map(|&b| f64::from(b)).collect();
    Ok((
        convert::points_buffer(py, &m.points)?,
        convert::cells_buffer(py, &m.cells, D + 1)?,
        convert::f64s(py, region, &[m.n_cells()])?,
        convert::f64s(py, bid, &[m.n_points()])?,
    ))
}

fn surface_tuple<const D: usize>(
    py: Python<'_>,
    s: &Surface<D>,
) -> PyResult<(Py<Buffer>, Py<Buffer>)>
where
    Dim<D>: Dimension<D>,
{
    Ok((
        convert::points_buffer(py, &s.points)?,
        convert::cells_buffer(py, &s.facets, D)?,
    ))
}

/// Runs a scenario file into its output folder (or `out`), as `ventrack run`; returns the
/// summary as JSON.
#[pyfunction]
#[pyo3(signature = (scenario, out, force))]
fn run(py: Python<'_>, scenario: PathBuf, out: Option<PathBuf>, force: bool) -> PyResult<String> {
    let mut s = Scenario::load(&scenario).map_err(crate::py_err)?;
    if let Some(o) = out {
        s.output = o;
    }
    let r = crate::detached(py, || {
        pipeline::run(
            &s,
            &RunOptions {
                force,
                quiet: true,
                provenance: None,
                ..RunOptions::default()
            },
        )
    })
    .map_err(crate::py_err)?;
    Ok(serde_json::json!({
        "out": r.out,
        "dim": r.dim,
        "steps": r.steps,
        "initial": r.initial,
        "last": r.last,
    })
    .to_string())
}
