//! `ventrack._ventrack`: the compiled half of the Python bindings. Every function takes
//! contiguous numpy arrays that the pure-Python package (`ventrack/__init__.py`) has already
//! checked and named; the library re-checks everything, and its errors become `ValueError` (bad
//! input, exit code 2) or `RuntimeError` (exit code 1) with the command line's message.

mod convert;
mod mesh;
mod pipeline;
mod quality;
mod warp;

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use std::sync::{Arc, Mutex};

/// The library error as a Python exception with the same text.
pub(crate) fn py_err(e: ventrack::Error) -> PyErr {
    if e.exit_code() == 2 {
        PyValueError::new_err(e.to_string())
    } else {
        PyRuntimeError::new_err(e.to_string())
    }
}

/// The thread pool set by `set_threads`; rayon's global pool when unset.
static POOL: Mutex<Option<Arc<rayon::ThreadPool>>> = Mutex::new(None);

/// Runs `f` without the GIL, inside the pool of `set_threads` if one was set.
pub(crate) fn detached<T: Send>(py: Python<'_>, f: impl FnOnce() -> T + Send) -> T {
    let pool = POOL.lock().ok().and_then(|p| p.clone());
    py.detach(|| match pool {
        Some(pool) => pool.install(f),
        None => f(),
    })
}

/// A pending Ctrl-C seen between two steps of a long call: the error that stops the library
/// call, and the Python exception to raise instead of it.
pub(crate) struct Interrupt {
    pending: Mutex<Option<PyErr>>,
}

impl Interrupt {
    pub(crate) fn new() -> Self {
        Interrupt {
            pending: Mutex::new(None),
        }
    }

    /// Checks Python's signal handlers (taking the GIL for a moment).
    pub(crate) fn check(&self) -> ventrack::Result<()> {
        match Python::attach(|py| py.check_signals()) {
            Ok(()) => Ok(()),
            Err(e) => {
                if let Ok(mut p) = self.pending.lock() {
                    *p = Some(e);
                }
                Err(ventrack::Error::Failed("interrupted".into()))
            }
        }
    }

    /// The result of the call as Python sees it: the signal's exception wins.
    pub(crate) fn finish<T>(self, r: ventrack::Result<T>) -> PyResult<T> {
        if let Ok(Some(e)) = self.pending.into_inner() {
            return Err(e);
        }
        r.map_err(py_err)
    }
}

/// Sets the number of worker threads of every later call (a rayon pool of `n` threads);
/// `n = 0` goes back to rayon's global pool (RAYON_NUM_THREADS, or one per core).
#[pyfunction]
fn set_threads(n: usize) -> PyResult<()> {
    let pool = if n == 0 {
        None
    } else {
        let p = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Some(Arc::new(p))
    };
    let mut slot = POOL
        .lock()
        .map_err(|_| PyRuntimeError::new_err("thread pool lock poisoned"))?;
    *slot = pool;
    Ok(())
}

/// The number of threads calls run on.
#[pyfunction]
fn threads() -> usize {
    match POOL.lock().ok().and_then(|p| p.clone()) {
        Some(p) => p.current_num_threads(),
        None => rayon::current_num_threads(),
    }
}

#[pymodule]
fn _ventrack(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(set_threads, m)?)?;
    m.add_function(wrap_pyfunction!(threads, m)?)?;
    quality::register(m)?;
    warp::register(m)?;
    mesh::register(m)?;
    pipeline::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
