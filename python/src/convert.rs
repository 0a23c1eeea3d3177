//! Arrays to and from the library's types through Python's buffer protocol: inputs are read in
//! place from any C-contiguous buffer (numpy arrays that the Python layer has checked and named);
//! outputs are [`Buffer`]s that own the library's vectors and lend them to numpy without a copy.
//!
//! numpy's own crate is not used: its ndarray dependency turns on features of crates the core
//! crate shares (matrixmultiply, num-integer), which would rebuild the core crate for the wheel.

use pyo3::buffer::{Element, PyBuffer};
use pyo3::exceptions::{PyBufferError, PyValueError};
use pyo3::ffi;
use pyo3::prelude::*;
use std::ffi::{c_int, c_void, CStr};
use ventrack::geometry::{Dim, Dimension, Mesh, Point};
use ventrack::image::Volume;

/// A C-contiguous buffer's items and shape, or a ValueError naming the argument.
pub(crate) fn read<T: Element + Copy>(
    obj: &Bound<'_, PyAny>,
    name: &str,
) -> PyResult<(Vec<T>, Vec<usize>)> {
    let err = |e: PyErr| PyValueError::new_err(format!("{name}: {e}"));
    let buf = PyBuffer::<T>::get(obj).map_err(err)?;
    if !buf.is_c_contiguous() {
        return Err(PyValueError::new_err(format!(
            "{name} must be C-contiguous"
        )));
    }
    let v = buf.to_vec(obj.py()).map_err(err)?;
    Ok((v, buf.shape().to_vec()))
}

/// The rows of an `(n, D)` float64 array as points.
pub(crate) fn points<const D: usize>(
    obj: &Bound<'_, PyAny>,
    name: &str,
) -> PyResult<Vec<Point<D>>> {
    let (v, shape) = read::<f64>(obj, name)?;
    if shape.len() != 2 || shape[1] != D {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape (n, {D}), got {shape:?}"
        )));
    }
    Ok(v.chunks_exact(D)
        .map(Point::<D>::from_column_slice)
        .collect())
}

/// The dimension of an `(n, 2)` or `(n, 3)` points array.
pub(crate) fn dim(points: &Bound<'_, PyAny>) -> PyResult<usize> {
    let buf =
        PyBuffer::<f64>::get(points).map_err(|e| PyValueError::new_err(format!("points: {e}")))?;
    match buf.shape() {
        [_, d @ (2 | 3)] => Ok(*d),
        s => Err(PyValueError::new_err(format!(
            "points must have shape (n, 2) or (n, 3), got {s:?}"
        ))),
    }
}

/// A mesh from `(n, D)` points and `(m, D + 1)` uint32 cells, validated and oriented as the
/// readers do (a mesh whose cells are all clockwise is flipped; a mixed one is refused).
pub(crate) fn mesh<const D: usize>(
    points: &Bound<'_, PyAny>,
    cells: &Bound<'_, PyAny>,
) -> PyResult<Mesh<D>>
where
    Dim<D>: Dimension<D>,
{
    let pts = self::points::<D>(points, "points")?;
    let (c, shape) = read::<u32>(cells, "cells")?;
    if shape.len() != 2 || shape[1] != D + 1 {
        return Err(PyValueError::new_err(format!(
            "cells must have shape (m, {}) for {D}D points, got {shape:?}",
            D + 1
        )));
    }
    Mesh::<D>::new(pts, c, None, false).map_err(|e| crate::py_err(e.into()))
}

/// A volume from its voxels (`i` fastest: the Python layer flattens in Fortran order).
pub(crate) fn volume(
    data: &Bound<'_, PyAny>,
    dims: [usize; 3],
    spacing: [f64; 3],
    origin: [f64; 3],
    name: &str,
) -> PyResult<Volume> {
    let (d, _) = read::<f32>(data, name)?;
    if d.len() != dims[0] * dims[1] * dims[2] {
        return Err(PyValueError::new_err(format!(
            "{name}: {} values for dims {dims:?}",
            d.len()
        )));
    }
    let mut v = Volume::filled(dims, 0.0);
    v.data = d;
    v.spacing = spacing;
    v.origin = origin;
    Ok(v)
}

/// [`volume`] with the direction cosines (row-major; columns are the voxel axes in world
/// coordinates), as a NIfTI affine or a screen image (y down) carries them.
pub(crate) fn oriented_volume(
    data: &Bound<'_, PyAny>,
    dims: [usize; 3],
    spacing: [f64; 3],
    origin: [f64; 3],
    direction: [f64; 9],
    name: &str,
) -> PyResult<Volume> {
    let mut v = volume(data, dims, spacing, origin, name)?;
    v.direction = ventrack::geometry::Jacobian::<3>::from_row_slice(&direction);
    Ok(v)
}

/// An owned vector lent to Python through the buffer protocol (`numpy.asarray(buffer)` makes a
/// writable array on it without copying; the array keeps the buffer alive).
#[pyclass(module = "ventrack._ventrack")]
pub(crate) struct Buffer {
    /// Keeps the allocation alive; never touched after construction (numpy writes through
    /// `ptr`).
    _owner: Owner,
    /// The first item (a `usize` so the class stays `Send`).
    ptr: usize,
    itemsize: usize,
    format: &'static CStr,
    shape: Vec<isize>,
    strides: Vec<isize>,
}

enum Owner {
    F64(#[allow(dead_code)] Vec<f64>),
    F32(#[allow(dead_code)] Vec<f32>),
    U32(#[allow(dead_code)] Vec<u32>),
    Bool(#[allow(dead_code)] Vec<bool>),
}

impl Buffer {
    fn new(
        owner: Owner,
        ptr: usize,
        itemsize: usize,
        format: &'static CStr,
        shape: &[usize],
    ) -> Self {
        let shape: Vec<isize> = shape.iter().map(|&n| n as isize).collect();
        let mut strides = vec![itemsize as isize; shape.len()];
        for k in (0..shape.len().saturating_sub(1)).rev() {
            strides[k] = strides[k + 1] * shape[k + 1];
        }
        Buffer {
            _owner: owner,
            ptr,
            itemsize,
            format,
            shape,
            strides,
        }
    }

    fn items(&self) -> isize {
        self.shape.iter().product()
    }
}

/// A float64 buffer of the given shape (its product is `v.len()`).
pub(crate) fn f64s(py: Python<'_>, mut v: Vec<f64>, shape: &[usize]) -> PyResult<Py<Buffer>> {
    let ptr = v.as_mut_ptr() as usize;
    Py::new(py, Buffer::new(Owner::F64(v), ptr, 8, c"d", shape))
}

/// A float32 buffer of the given shape.
pub(crate) fn f32s(py: Python<'_>, mut v: Vec<f32>, shape: &[usize]) -> PyResult<Py<Buffer>> {
    let ptr = v.as_mut_ptr() as usize;
    Py::new(py, Buffer::new(Owner::F32(v), ptr, 4, c"f", shape))
}

/// A uint32 buffer of the given shape.
pub(crate) fn u32s(py: Python<'_>, mut v: Vec<u32>, shape: &[usize]) -> PyResult<Py<Buffer>> {
    let ptr = v.as_mut_ptr() as usize;
    Py::new(py, Buffer::new(Owner::U32(v), ptr, 4, c"I", shape))
}

/// A bool buffer of the given shape.
pub(crate) fn bools(py: Python<'_>, mut v: Vec<bool>, shape: &[usize]) -> PyResult<Py<Buffer>> {
    let ptr = v.as_mut_ptr() as usize;
    Py::new(py, Buffer::new(Owner::Bool(v), ptr, 1, c"?", shape))
}

/// Points as an `(n, D)` float64 buffer.
pub(crate) fn points_buffer<const D: usize>(
    py: Python<'_>,
    pts: &[Point<D>],
) -> PyResult<Py<Buffer>> {
    let flat: Vec<f64> = pts.iter().flat_map(|p| p.iter().copied()).collect();
    f64s(py, flat, &[pts.len(), D])
}

/// Flat connectivity as an `(m, k)` uint32 buffer.
pub(crate) fn cells_buffer(py: Python<'_>, cells: &[u32], k: usize) -> PyResult<Py<Buffer>> {
    u32s(py, cells.to_vec(), &[cells.len() / k, k])
}

#[pymethods]
impl Buffer {
    /// Fills a Py_buffer view on the owned vector.
    ///
    /// # Safety
    /// Called by CPython with a valid `view`; the shape and strides live as long as `self`, which
    /// the view holds a reference to.
    unsafe fn __getbuffer__(
        slf: Bound<'_, Self>,
        view: *mut ffi::Py_buffer,
        flags: c_int,
    ) -> PyResult<()> {
        if view.is_null() {
            return Err(PyBufferError::new_err("null view"));
        }
        {
            let b = slf.borrow();
            // SAFETY: `view` is non-null and CPython hands a writable Py_buffer.
            unsafe {
                (*view).buf = b.ptr as *mut c_void;
                (*view).len = b.items() * b.itemsize as isize;
                (*view).itemsize = b.itemsize as isize;
                (*view).readonly = 0;
                (*view).format = if flags & ffi::PyBUF_FORMAT != 0 {
                    b.format.as_ptr() as *mut _
                } else {
                    std::ptr::null_mut()
                };
                (*view).ndim = b.shape.len() as c_int;
                (*view).shape = if flags & ffi::PyBUF_ND != 0 {
                    b.shape.as_ptr() as *mut isize
                } else {
                    std::ptr::null_mut()
                };
                (*view).strides = if flags & ffi::PyBUF_STRIDES == ffi::PyBUF_STRIDES {
                    b.strides.as_ptr() as *mut isize
                } else {
                    std::ptr::null_mut()
                };
                (*view).suboffsets = std::ptr::null_mut();
                (*view).internal = std::ptr::null_mut();
            }
        }
        // SAFETY: as above; the view owns one reference to the exporter.
        unsafe { (*view).obj = slf.into_any().into_ptr() };
        Ok(())
    }

    unsafe fn __releasebuffer__(&self, _view: *mut ffi::Py_buffer) {}
}

/// A JSON string of a serialisable value (the Python layer parses it into dicts).
pub(crate) fn json<T: serde::Serialize>(v: &T) -> PyResult<String> {
    serde_json::to_string(v).map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))
}
