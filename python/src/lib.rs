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
use std::sync::atomic::{AtomicBool, Ordering};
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

/// Ctrl-C for a long call: the call runs on a worker thread while the calling thread waits
/// without the GIL and checks Python's signal handlers every 50 ms; a raised signal sets the
/// flag that the call's step hooks read ([`Interrupt::check`]), so it stops at the next step.
pub(crate) struct Interrupt {
    stop: AtomicBool,
}

impl Interrupt {
    pub(crate) fn new() -> Self {
        Interrupt {
            stop: AtomicBool::new(false),
        }
    }

    /// Between two steps: an error that ends the library call when Ctrl-C was pressed.
    pub(crate) fn check(&self) -> ventrack::Result<()> {
        if self.stop.load(Ordering::Relaxed) {
            Err(ventrack::Error::Failed("interrupted".into()))
        } else {
            Ok(())
        }
    }

    /// Runs `f` as [`detached`] does, watching for signals; the signal's exception wins over
    /// the call's result.
    pub(crate) fn run<T: Send>(
        &self,
        py: Python<'_>,
        f: impl FnOnce() -> ventrack::Result<T> + Send,
    ) -> PyResult<T> {
        let pool = POOL.lock().ok().and_then(|p| p.clone());
        let done = AtomicBool::new(false);
        let mut raised: Option<PyErr> = None;
        let result = std::thread::scope(|s| {
            let done = &done;
            let worker = s.spawn(move || {
                // Set when the call ends, a panic included, so the wait below always ends.
                let _done = SetOnDrop(done);
                match pool {
                    Some(pool) => pool.install(f),
                    None => f(),
                }
            });
            loop {
                let finished = py.detach(|| {
                    for _ in 0..50 {
                        if done.load(Ordering::Acquire) {
                            return true;
                        }
                        std::thread::sleep(std::time::Duration::from_millis(1));
                    }
                    false
                });
                if finished {
                    break;
                }
                if raised.is_none() {
                    if let Err(e) = py.check_signals() {
                        self.stop.store(true, Ordering::Relaxed);
                        raised = Some(e);
                    }
                }
            }
            py.detach(|| worker.join())
        });
        let result = match result {
            Ok(r) => r,
            Err(panic) => std::panic::resume_unwind(panic),
        };
        match raised {
            Some(e) => Err(e),
            None => result.map_err(py_err),
        }
    }
}

/// Sets its flag when dropped.
struct SetOnDrop<'a>(&'a AtomicBool);

impl Drop for SetOnDrop<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Release);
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
