//! The Python bindings (`twolink._core`): thin wrappers that convert arguments, run the Rust
//! kernels with the interpreter detached, watch for Ctrl-C, and convert results. The kernels
//! know nothing of Python; `Error` becomes a Python exception here, once.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use std::panic::{catch_unwind, AssertUnwindSafe};

use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1};
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyBool, PyDict, PyString, PyType};

use crate::cycle::{self, CycleOptions, Integrator, LimitCycle};
use crate::error::Error;
use crate::fields::{self, Frame};
use crate::limit_cycle::limit_cycle_cancellable;
use crate::model::{rft_velocity as core_rft_velocity, Kinematics, Swimmer};
use crate::shooting::{self, ix, FullPeriod};
use crate::stepper::{integrate_through_cancellable, Options};
use crate::stroke::Stroke;
use crate::sweep::{sweep, with_threads, Progress, StrokeFamily, SweepSettings};

impl From<Error> for PyErr {
    fn from(e: Error) -> PyErr {
        match e {
            Error::Interrupted => PyKeyboardInterrupt::new_err("interrupted"),
            other => PyValueError::new_err(other.to_string()),
        }
    }
}

/// Runs a binding's body, turning a Rust panic (a bug: no input should reach one) into a
/// RuntimeError that names the call, instead of pyo3's PanicException (a BaseException that
/// `except Exception` does not catch).
fn guarded<R>(name: &str, f: impl FnOnce() -> PyResult<R>) -> PyResult<R> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(panic) => {
            let why = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            Err(PyRuntimeError::new_err(format!(
                "twolink._core.{name} failed internally ({why}); please report this as a bug"
            )))
        }
    }
}

/// A 1-D float64 array from any array-like: borrowed where numpy's layout allows it, else
/// converted once (unaligned buffers from out-of-band pickling, non-contiguous views,
/// other dtypes, lists).
pub(crate) fn float_vec(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let v = match obj.extract::<PyReadonlyArray1<'_, f64>>().ok().and_then(|a| a.as_slice().ok().map(|s| s.to_vec())) {
        Some(v) => v,
        None => {
            let np = obj.py().import("numpy")?;
            let array = np
                .getattr("asarray")?
                .call1((obj,))
                .map_err(|e| PyTypeError::new_err(format!("{name} must be a 1-D array of real numbers ({e})")))?;
            // Real numbers only: numpy would drop an imaginary part, read True as 1.
            let kind: String = array.getattr("dtype")?.getattr("kind")?.extract()?;
            if !matches!(kind.as_str(), "f" | "i" | "u") {
                return Err(PyTypeError::new_err(format!(
                    "{name} must be a 1-D array of real numbers, got dtype kind {kind:?}"
                )));
            }
            let converted = np.getattr("require")?.call1((array, np.getattr("float64")?, "CA"))?;
            let a: PyReadonlyArray1<'_, f64> = converted.extract().map_err(|_| {
                let ndim = converted.getattr("ndim").map(|d| d.to_string()).unwrap_or_default();
                PyValueError::new_err(format!("{name} must be a 1-D array of real numbers, got {ndim}-D"))
            })?;
            a.as_slice()
                .map_err(|_| PyValueError::new_err(format!("{name} could not be read as a contiguous float64 array")))?
                .to_vec()
        }
    };
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(
            Error::invalid("array", format!("{name} of finite numbers"), format!("{} at index {i}", v[i])).into()
        );
    }
    Ok(v)
}

/// A float argument, named in its error: pyo3's own f64 conversion takes `True` as 1.0 and
/// turns an int beyond the float range into an OverflowError.
pub(crate) fn real(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<f64> {
    if obj.is_instance_of::<PyBool>() {
        return Err(PyTypeError::new_err(format!("{name} must be a real number, got bool")));
    }
    obj.extract::<f64>().map_err(|_| {
        let kind = obj.get_type().name().map(|n| n.to_string()).unwrap_or_default();
        PyTypeError::new_err(format!("{name} must be a real number within the range of a float, got {kind}"))
    })
}

/// An integer argument, named in its error (no bool, no OverflowError); the range is checked
/// where the value is used.
fn int(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<i64> {
    if obj.is_instance_of::<PyBool>() {
        return Err(PyTypeError::new_err(format!("{name} must be an integer, got bool")));
    }
    obj.extract::<i64>().map_err(|_| {
        let kind = obj.get_type().name().map(|n| n.to_string()).unwrap_or_default();
        PyTypeError::new_err(format!("{name} must be an integer within 64 bits, got {kind}"))
    })
}

/// A count argument (threads, chunk): an integer in [lo, hi], named in the error.
fn count(name: &'static str, obj: &Bound<'_, PyAny>, lo: i64, hi: i64) -> PyResult<usize> {
    let v = int(name, obj)?;
    if (lo..=hi).contains(&v) {
        Ok(v as usize)
    } else {
        Err(Error::invalid(name, format!("an integer in [{lo}, {hi}]"), v).into())
    }
}

/// Arrays that must have one length, named in the error.
fn same_length(names: &[&str], lens: &[usize]) -> PyResult<()> {
    if lens.windows(2).any(|w| w[0] != w[1]) {
        let parts: Vec<String> = names.iter().zip(lens).map(|(n, l)| format!("{n} {l}")).collect();
        return Err(
            Error::invalid("arrays", format!("{} of the same length", names.join(", ")), parts.join(", ")).into()
        );
    }
    Ok(())
}

/// How often the calling thread looks at progress and signals while workers run.
const POLL: Duration = Duration::from_millis(50);

/// Ctrl-C for work that runs on the calling thread with the interpreter detached: asked
/// whether to stop, it re-attaches at most once per POLL to let Python run its signal
/// handlers, and keeps the exception they raise. Costs nothing for calls shorter than POLL.
struct SignalWatch {
    started: Instant,
    next_check_ms: AtomicU64,
    raised: Mutex<Option<PyErr>>,
}

impl SignalWatch {
    fn new() -> Self {
        SignalWatch {
            started: Instant::now(),
            next_check_ms: AtomicU64::new(POLL.as_millis() as u64),
            raised: Mutex::new(None),
        }
    }

    fn cancelled(&self) -> bool {
        let now = self.started.elapsed().as_millis() as u64;
        if now >= self.next_check_ms.load(Ordering::Relaxed) {
            self.next_check_ms.store(now + POLL.as_millis() as u64, Ordering::Relaxed);
            let mut raised = self.raised.lock().unwrap_or_else(|e| e.into_inner());
            if raised.is_none() {
                *raised = Python::attach(|py| py.check_signals().err());
            }
        }
        self.raised.lock().map(|r| r.is_some()).unwrap_or(true)
    }

    /// The exception a signal handler raised, if any.
    fn into_result<R>(self, r: R) -> PyResult<R> {
        match self.raised.into_inner().unwrap_or_else(|e| e.into_inner()) {
            Some(e) => Err(e),
            None => Ok(r),
        }
    }
}

/// Runs `work` on another thread with the interpreter detached; meanwhile the calling thread
/// calls `poll` every `POLL` and checks for signals. A signal (Ctrl-C) or an error from `poll`
/// sets `progress.cancel`, waits for the workers to stop, and is returned.
pub(crate) fn run_watched<R: Send>(
    py: Python<'_>,
    progress: &Progress,
    work: impl FnOnce() -> R + Send,
    mut poll: impl FnMut(Python<'_>) -> PyResult<()>,
) -> PyResult<R> {
    std::thread::scope(|scope| {
        // The worker says it is done on a channel (or drops it, if it panics), so the
        // calling thread wakes at once rather than at its next look.
        let (done, finish) = std::sync::mpsc::channel::<()>();
        let finish = Mutex::new(finish); // to be waited on from a detached closure
        let handle = scope.spawn(move || {
            let out = work();
            let _ = done.send(());
            out
        });
        let mut failure: Option<PyErr> = None;
        loop {
            let finished = py.detach(|| {
                let finish = finish.lock().unwrap_or_else(|e| e.into_inner());
                !matches!(finish.recv_timeout(POLL), Err(std::sync::mpsc::RecvTimeoutError::Timeout))
            });
            if failure.is_none() {
                if let Err(e) = py.check_signals().and_then(|_| poll(py)) {
                    progress.cancel.store(true, Ordering::Relaxed);
                    failure = Some(e);
                }
            }
            if finished {
                break;
            }
        }
        let out = py.detach(|| handle.join()).map_err(|_| {
            PyRuntimeError::new_err(
                "twolink._core: a worker thread failed internally (a Rust panic); please report this as a bug",
            )
        })?;
        match failure {
            Some(e) => Err(e),
            None => Ok(out),
        }
    })
}

fn kinematics(name: &str) -> PyResult<Kinematics> {
    if let Some(spec) = name.strip_prefix("hydro:") {
        return crate::hydro_bindings::table_kinematics(spec);
    }
    Ok(Kinematics::from_name(name)?)
}

/// A stroke from its Python description: ("sinusoid", [α0]) or ("fourier", [c0, a1..aK, b1..bK]).
fn stroke(kind: &str, coeffs: &[f64]) -> PyResult<Stroke> {
    match kind {
        "sinusoid" if coeffs.len() == 1 => Ok(Stroke::sinusoid(coeffs[0])?),
        "fourier" if coeffs.len() % 2 == 1 => {
            let k = coeffs.len() / 2;
            Ok(Stroke::fourier(coeffs[0], coeffs[1..1 + k].to_vec(), coeffs[1 + k..].to_vec())?)
        }
        _ => Err(Error::invalid(
            "stroke",
            "('sinusoid', [alpha0]) or ('fourier', [c0, a1..aK, b1..bK])",
            format!("({kind:?}, {} coefficients)", coeffs.len()),
        )
        .into()),
    }
}

fn family(kind: &str, coeffs: &[f64]) -> PyResult<StrokeFamily> {
    match kind {
        "sinusoid" if coeffs.is_empty() => Ok(StrokeFamily::Sinusoid),
        "fourier" if coeffs.len() % 2 == 1 => {
            let k = coeffs.len() / 2;
            Ok(StrokeFamily::fourier_shape(coeffs[0], coeffs[1..1 + k].to_vec(), coeffs[1 + k..].to_vec())?)
        }
        _ => {
            Err(Error::invalid("stroke family", "'sinusoid' or ('fourier', [c0, a.., b..])", format!("{kind:?}"))
                .into())
        }
    }
}

fn cycle_options(rtol: f64, atol: f64, max_periods: i64, method: &str) -> PyResult<CycleOptions> {
    let mut o = CycleOptions::new(rtol, atol)?;
    o.integrator = Integrator::from_name(method)?;
    let mp = usize::try_from(max_periods)
        .map_err(|_| Error::invalid("max_periods", "an integer in [2, 100000]", max_periods))?;
    Ok(o.with_max_periods(mp)?)
}

/// Empty, read-only sample arrays for a complete dict without samples (one shared array).
static NO_SAMPLES: PyOnceLock<Py<PyArray1<f64>>> = PyOnceLock::new();

/// Everything `twolink.LimitCycle` holds, in one dict: the figures, the counters, the status,
/// the inputs it echoes (`inputs`: the stroke, γ, the drag ratio, the tolerances, the
/// kinematics), the last iterate and the samples; the keys are interned strings, so building it
/// costs a store per field. With `complete` false (the dict becomes a LimitCycle's __dict__)
/// the fields at their class-level defaults (`twolink.cycle._AT_DEFAULT`: no samples, no last
/// iterate, RFT's validity) are left out, to be read from the class.
fn cycle_dict<'py>(
    py: Python<'py>,
    c: &LimitCycle,
    inputs: [(&Bound<'py, PyString>, Bound<'py, PyAny>); 6],
    complete: bool,
) -> PyResult<Bound<'py, PyDict>> {
    // The keys every call sets: from the second call on, the dict starts as a copy of the
    // first's (values None), so that no store grows its table.
    let template = CYCLE_KEYS.get(py);
    let d = match template {
        Some(t) => t.bind(py).copy()?,
        None => PyDict::new(py),
    };
    fill_cycle_dict(py, &d, c, inputs)?;
    if template.is_none() {
        let t = d.copy()?;
        for k in t.keys() {
            t.set_item(k, py.None())?;
        }
        let _ = CYCLE_KEYS.set(py, t.unbind());
    }
    fill_cycle_extras(py, &d, c, complete)?;
    Ok(d)
}

/// The integrators' names as interned strings, made once (interning one per call cost ~1.5k
/// instructions).
fn integrator_name(py: Python<'_>, integrator: Integrator) -> Bound<'_, PyString> {
    const ORDER: [Integrator; 3] = [Integrator::Auto, Integrator::Dopri5, Integrator::Collocation];
    static NAMES: PyOnceLock<[Py<PyString>; 3]> = PyOnceLock::new();
    let names = NAMES.get_or_init(py, || ORDER.map(|i| PyString::intern(py, i.name()).unbind()));
    // Exhaustive, in ORDER's order: a new integrator does not compile until it is placed in both.
    let index = match integrator {
        Integrator::Auto => 0,
        Integrator::Dopri5 => 1,
        Integrator::Collocation => 2,
    };
    names[index].bind(py).clone()
}

/// The keys `fill_cycle_dict` sets, with None for values.
static CYCLE_KEYS: PyOnceLock<Py<PyDict>> = PyOnceLock::new();

/// The fields every result sets.
fn fill_cycle_dict<'py>(
    py: Python<'py>,
    d: &Bound<'py, PyDict>,
    c: &LimitCycle,
    inputs: [(&Bound<'py, PyString>, Bound<'py, PyAny>); 6],
) -> PyResult<()> {
    for (k, v) in [
        (intern!(py, "theta0"), c.theta0),
        (intern!(py, "residual"), c.residual),
        (intern!(py, "dx"), c.dx),
        (intern!(py, "dy"), c.dy),
        (intern!(py, "hinge_dx"), c.hinge_dx),
        (intern!(py, "hinge_dy"), c.hinge_dy),
        (intern!(py, "work"), c.work),
        (intern!(py, "hinge_work"), c.hinge_work),
        (intern!(py, "mean_speed"), c.mean_speed),
        (intern!(py, "mean_power"), c.mean_power),
        (intern!(py, "efficiency"), c.efficiency),
        (intern!(py, "floquet"), c.floquet),
        (intern!(py, "floquet_exponent"), c.floquet_exponent),
    ] {
        d.set_item(k, v)?;
    }
    for (k, v) in [
        (intern!(py, "iterations"), c.iterations),
        (intern!(py, "periods"), c.periods),
        (intern!(py, "points"), c.points),
        (intern!(py, "nfev"), c.stats.nfev),
        (intern!(py, "accepted"), c.stats.accepted),
        (intern!(py, "rejected"), c.stats.rejected),
    ] {
        d.set_item(k, v)?;
    }
    d.set_item(intern!(py, "status"), c.status as i32)?;
    d.set_item(intern!(py, "message"), &c.message)?;
    d.set_item(intern!(py, "integrator"), integrator_name(py, c.integrator))?;
    for (k, v) in inputs {
        d.set_item(k, v)?;
    }
    Ok(())
}

/// The last iterate, the samples and RFT's hydrodynamic validity: only where they differ from
/// the class-level defaults, unless `complete`.
fn fill_cycle_extras<'py>(py: Python<'py>, d: &Bound<'py, PyDict>, c: &LimitCycle, complete: bool) -> PyResult<()> {
    match &c.last_iterate {
        Some(l) => {
            let li = PyDict::new(py);
            for (k, v) in [("theta0", l.theta0), ("dx", l.dx), ("dy", l.dy), ("efficiency", l.efficiency)] {
                li.set_item(k, v)?;
            }
            d.set_item(intern!(py, "last_iterate"), li)?;
        }
        None if complete => d.set_item(intern!(py, "last_iterate"), py.None())?,
        None => {}
    }
    if complete {
        // RFT holds for every stroke; `twolink.limit_cycle` replaces these under slender-body theory.
        d.set_item(intern!(py, "hydrodynamics_valid"), true)?;
        d.set_item(intern!(py, "hydrodynamics_outside"), 0.0)?;
    }
    let s = &c.samples;
    let keys = [
        intern!(py, "t"),
        intern!(py, "alpha"),
        intern!(py, "theta"),
        intern!(py, "x"),
        intern!(py, "y"),
        intern!(py, "hinge_x"),
        intern!(py, "hinge_y"),
        intern!(py, "power"),
    ];
    if s.t.is_empty() {
        if complete {
            let empty = NO_SAMPLES.get_or_try_init(py, || -> PyResult<_> {
                let a = PyArray1::<f64>::zeros(py, 0, false);
                a.call_method1("setflags", (false,))?;
                Ok(a.unbind())
            })?;
            for k in keys {
                d.set_item(k, empty.bind(py))?;
            }
        }
        return Ok(());
    }
    for (k, v) in keys.into_iter().zip([&s.t, &s.alpha, &s.theta, &s.x, &s.y, &s.hinge_x, &s.hinge_y, &s.power]) {
        d.set_item(k, v.clone().into_pyarray(py))?;
    }
    Ok(())
}

/// An instance of the Python class `cls` whose __dict__ is `d`, made as `object.__new__(cls)`
/// and `object.__setattr__(obj, "__dict__", d)` would (no __init__: `twolink.LimitCycle` is
/// a frozen dataclass, whose __init__ would set its fields one by one).
fn instance_with_dict<'py>(cls: &Bound<'py, PyType>, d: Bound<'py, PyDict>) -> PyResult<Bound<'py, PyAny>> {
    let py = cls.py();
    // SAFETY: PyType_GenericNew only allocates an instance of `cls` (its arguments are
    // unused); the result is an owned reference or NULL with an exception set, and
    // PyObject_GenericSetDict takes a new reference to `d` or fails with an exception.
    unsafe {
        let obj = pyo3::ffi::PyType_GenericNew(cls.as_type_ptr(), std::ptr::null_mut(), std::ptr::null_mut());
        let obj = Bound::from_owned_ptr_or_err(py, obj)?;
        if pyo3::ffi::PyObject_GenericSetDict(obj.as_ptr(), d.as_ptr(), std::ptr::null_mut()) != 0 {
            return Err(PyErr::fetch(py));
        }
        Ok(obj)
    }
}

/// A result's field named for its column.
type Column<T> = (&'static str, fn(&LimitCycle) -> T);

/// Columns of many limit cycles as arrays (one entry per point); messages as `message_code`
/// (int32 per point) into `messages` (the distinct strings, in order of first appearance).
fn columns<'py>(py: Python<'py>, cs: &[LimitCycle]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let floats: [Column<f64>; 9] = [
        ("theta0", |c| c.theta0),
        ("residual", |c| c.residual),
        ("dx", |c| c.dx),
        ("dy", |c| c.dy),
        ("mean_speed", |c| c.mean_speed),
        ("mean_power", |c| c.mean_power),
        ("efficiency", |c| c.efficiency),
        ("floquet", |c| c.floquet),
        ("floquet_exponent", |c| c.floquet_exponent),
    ];
    for (k, f) in floats {
        d.set_item(k, cs.iter().map(f).collect::<Vec<f64>>().into_pyarray(py))?;
    }
    d.set_item("periods", cs.iter().map(|c| c.periods as i64).collect::<Vec<_>>().into_pyarray(py))?;
    d.set_item("nfev", cs.iter().map(|c| c.stats.nfev as i64).collect::<Vec<_>>().into_pyarray(py))?;
    d.set_item("status", cs.iter().map(|c| c.status as i8).collect::<Vec<_>>().into_pyarray(py))?;
    // Messages repeat (most are empty): a table of the distinct ones and an index per point,
    // not one Python string per point.
    let mut table: Vec<&str> = Vec::new();
    let mut seen: std::collections::HashMap<&str, i32> = std::collections::HashMap::new();
    let codes: Vec<i32> = cs
        .iter()
        .map(|c| {
            *seen.entry(c.message.as_str()).or_insert_with(|| {
                table.push(c.message.as_str());
                (table.len() - 1) as i32
            })
        })
        .collect();
    d.set_item("message_code", codes.into_pyarray(py))?;
    d.set_item("messages", table)?;
    // The integrator that gave each result: 0 = dopri5, 1 = collocation.
    d.set_item(
        "integrator",
        cs.iter().map(|c| i8::from(c.integrator == Integrator::Collocation)).collect::<Vec<_>>().into_pyarray(py),
    )?;
    Ok(d)
}

/// One limit cycle of the paper's model (see `twolink.limit_cycle`), computed with the
/// interpreter detached and Ctrl-C watched: the complete dict of `cycle_dict`, or an instance
/// of `result_type` with that dict, less the fields at the class's defaults, as its __dict__.
/// Arguments may be passed by position (the cheapest call).
#[pyfunction]
#[pyo3(signature = (stroke_kind, stroke_coeffs, gamma, drag_ratio, kinematics_name, rtol, atol, samples, theta_guess, max_periods, integrator_name="auto", stroke=None, result_type=None))]
#[allow(clippy::too_many_arguments)]
fn limit_cycle<'py>(
    py: Python<'py>,
    stroke_kind: &str,
    stroke_coeffs: Vec<f64>,
    gamma: &Bound<'py, PyAny>,
    drag_ratio: &Bound<'py, PyAny>,
    kinematics_name: &Bound<'py, PyString>,
    rtol: &Bound<'py, PyAny>,
    atol: &Bound<'py, PyAny>,
    samples: &Bound<'py, PyAny>,
    theta_guess: Option<&Bound<'py, PyAny>>,
    max_periods: &Bound<'py, PyAny>,
    integrator_name: &str,
    stroke: Option<Bound<'py, PyAny>>,
    result_type: Option<Bound<'py, PyType>>,
) -> PyResult<Bound<'py, PyAny>> {
    let theta_guess = theta_guess.filter(|v| !v.is_none()).map(|v| real("theta_guess", v)).transpose()?;
    let gamma = real("gamma", gamma)?;
    let drag_ratio = real("drag_ratio", drag_ratio)?;
    let rtol = real("rtol", rtol)?;
    let atol = real("atol", atol)?;
    let samples = int("samples", samples)?;
    let max_periods = int("max_periods", max_periods)?;
    let kinematics_str = kinematics_name.to_str()?;
    guarded("limit_cycle", || {
        let st = self::stroke(stroke_kind, &stroke_coeffs)?;
        let sw = Swimmer::new(gamma, drag_ratio)?.with_kinematics(kinematics(kinematics_str)?);
        let n = usize::try_from(samples)
            .map_err(|_| Error::invalid("samples", format!("an integer in [0, {}]", cycle::MAX_SAMPLES), samples))?;
        let o =
            cycle_options(rtol, atol, max_periods, integrator_name)?.with_samples(n)?.with_theta_guess(theta_guess)?;
        let watch = SignalWatch::new();
        let c = py.detach(|| limit_cycle_cancellable(&sw, &st, &o, &|| watch.cancelled()));
        let c = watch.into_result(c)??;
        let inputs = [
            (intern!(py, "stroke"), stroke.unwrap_or_else(|| py.None().into_bound(py))),
            (intern!(py, "gamma"), gamma.into_pyobject(py)?.into_any()),
            (intern!(py, "drag_ratio"), drag_ratio.into_pyobject(py)?.into_any()),
            (intern!(py, "rtol"), rtol.into_pyobject(py)?.into_any()),
            (intern!(py, "atol"), atol.into_pyobject(py)?.into_any()),
            (intern!(py, "kinematics"), kinematics_name.clone().into_any()),
        ];
        let d = cycle_dict(py, &c, inputs, result_type.is_none())?;
        match &result_type {
            Some(cls) => instance_with_dict(cls, d),
            None => Ok(d.into_any()),
        }
    })
}

/// `with LentCores(n):` lends n cores of this process to the block's work: sweeps running
/// meanwhile (on any thread) leave them free, computing on at most max(1, cores − n) of their
/// workers at once (`sweep::LentCores`).
#[pyclass(module = "twolink._core")]
struct LentCores {
    cores: usize,
    lent: Mutex<Option<crate::sweep::LentCores>>,
}

#[pymethods]
impl LentCores {
    #[new]
    fn new(cores: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(LentCores { cores: count("cores", cores, 1, 65536)?, lent: Mutex::new(None) })
    }

    fn __enter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        let mut lent = slf.lent.lock().unwrap_or_else(|e| e.into_inner());
        if lent.is_none() {
            *lent = Some(crate::sweep::LentCores::new(slf.cores));
        }
        drop(lent);
        slf
    }

    /// Ends the loan, whatever ended the block (the exception, if any, goes on).
    fn __exit__(&self, kind: &Bound<'_, PyAny>, value: &Bound<'_, PyAny>, traceback: &Bound<'_, PyAny>) -> bool {
        let _ = (kind, value, traceback);
        self.lent.lock().unwrap_or_else(|e| e.into_inner()).take();
        false
    }

    /// How many cores this process has lent now.
    #[staticmethod]
    fn now() -> usize {
        crate::sweep::lent_cores()
    }
}

/// Limit cycles at the points (alpha0[i], gamma[i]) in parallel; the tile function of
/// `efficiency_map` (module level, plain arrays: picklable for any executor). `on_chunk(start,
/// columns)` is called from this thread as chunks finish, `on_progress(done)` every poll.
#[pyfunction]
#[pyo3(signature = (alpha0, gamma, family_kind, family_coeffs, *, drag_ratio, kinematics_name, rtol, atol, max_periods, threads=None, chunk=None, on_chunk=None, on_progress=None, integrator_name="auto"))]
#[allow(clippy::too_many_arguments)]
fn map_points<'py>(
    py: Python<'py>,
    alpha0: &Bound<'py, PyAny>,
    gamma: &Bound<'py, PyAny>,
    family_kind: &str,
    family_coeffs: Vec<f64>,
    drag_ratio: &Bound<'py, PyAny>,
    kinematics_name: &str,
    rtol: &Bound<'py, PyAny>,
    atol: &Bound<'py, PyAny>,
    max_periods: &Bound<'py, PyAny>,
    threads: Option<&Bound<'py, PyAny>>,
    chunk: Option<&Bound<'py, PyAny>>,
    on_chunk: Option<Bound<'py, PyAny>>,
    on_progress: Option<Bound<'py, PyAny>>,
    integrator_name: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let threads = threads.filter(|v| !v.is_none()).map(|v| count("threads", v, 1, 65536)).transpose()?;
    let drag_ratio = real("drag_ratio", drag_ratio)?;
    let rtol = real("rtol", rtol)?;
    let atol = real("atol", atol)?;
    let max_periods = int("max_periods", max_periods)?;
    let chunk = chunk.filter(|v| !v.is_none()).map(|v| count("chunk", v, 1, 1 << 20)).transpose()?.unwrap_or(16);
    let (a0, g) = (float_vec("alpha0", alpha0)?, float_vec("gamma", gamma)?);
    same_length(&["alpha0", "gamma"], &[a0.len(), g.len()])?;
    let points: Vec<(f64, f64)> = a0.iter().copied().zip(g.iter().copied()).collect();
    let settings = SweepSettings {
        family: family(family_kind, &family_coeffs)?,
        drag_ratio,
        kinematics: kinematics(kinematics_name)?,
        cycle: cycle_options(rtol, atol, max_periods, integrator_name)?,
    };
    let progress = Progress::default();
    let finished: Mutex<Vec<(usize, Vec<LimitCycle>)>> = Mutex::new(Vec::new());
    let want_chunks = on_chunk.is_some();
    let work = || {
        with_threads(threads, || {
            sweep(&settings, &points, chunk, &progress, |start, res| {
                if want_chunks {
                    finished.lock().unwrap().push((start, res.to_vec()));
                }
            })
        })
    };
    let deliver = |py: Python<'_>| -> PyResult<()> {
        if let Some(cb) = &on_progress {
            cb.call1((progress.done.load(Ordering::Relaxed),))?;
        }
        if let Some(cb) = &on_chunk {
            let ready: Vec<_> = std::mem::take(&mut *finished.lock().unwrap());
            for (start, res) in ready {
                cb.call1((start, columns(py, &res)?))?;
            }
        }
        Ok(())
    };
    let mut deliver = deliver;
    let out = match run_watched(py, &progress, work, &mut deliver) {
        Ok(out) => out,
        Err(e) => {
            // Interrupted: hand over the chunks that finished in the last moments too.
            if let Some(cb) = &on_chunk {
                let ready: Vec<_> = std::mem::take(&mut *finished.lock().unwrap());
                for (start, res) in ready {
                    cb.call1((start, columns(py, &res)?))?;
                }
            }
            return Err(e);
        }
    };
    let results = out??;
    deliver(py)?;
    columns(py, &results)
}

/// The state over one period from θ(0) = theta0 at `times` (sorted, within [0, 2π]), with
/// x' = y' = x = y = 0 at t = 0, from dense output: theta, x, y (x', y'), hinge_x, hinge_y,
/// work, hinge_work and floquet_exponent (ln dθ(t)/dθ(0)).
#[pyfunction]
#[pyo3(signature = (stroke_kind, stroke_coeffs, gamma, theta0, times, *, drag_ratio, kinematics_name, rtol, atol))]
#[allow(clippy::too_many_arguments)]
fn trajectory<'py>(
    py: Python<'py>,
    stroke_kind: &str,
    stroke_coeffs: Vec<f64>,
    gamma: &Bound<'py, PyAny>,
    theta0: &Bound<'py, PyAny>,
    times: &Bound<'py, PyAny>,
    drag_ratio: &Bound<'py, PyAny>,
    kinematics_name: &str,
    rtol: &Bound<'py, PyAny>,
    atol: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    let gamma = real("gamma", gamma)?;
    let theta0 = real("theta0", theta0)?;
    let drag_ratio = real("drag_ratio", drag_ratio)?;
    let rtol = real("rtol", rtol)?;
    let atol = real("atol", atol)?;
    guarded("trajectory", || {
        let st = stroke(stroke_kind, &stroke_coeffs)?;
        let sw = Swimmer::new(gamma, drag_ratio)?.with_kinematics(kinematics(kinematics_name)?);
        let o: Options = CycleOptions::new(rtol, atol)?.with_theta_guess(Some(theta0))?.integration;
        let ts = float_vec("times", times)?;
        if ts.windows(2).any(|w| w[1] < w[0])
            || ts.iter().any(|t| !(t.is_finite() && *t >= 0.0 && *t <= std::f64::consts::TAU))
        {
            return Err(Error::invalid("times", "sorted and within [0, 2π]", "other values").into());
        }
        let watch = SignalWatch::new();
        let rows = py.detach(|| {
            let y0 = nalgebra::SVector::<f64, 12>::zeros();
            let mut stops: Vec<f64> = ts.iter().copied().filter(|&t| t > 0.0).chain([std::f64::consts::TAU]).collect();
            stops.dedup(); // a repeated time is one stop (a step of length 0 has no dense output)

            // As in shooting: θ - θ0 held to its rate's round-off only if the run fails without.
            let floored = std::cell::Cell::new(false);
            let kinks = shooting::kinks(&sw, &st);
            let run = || {
                let frame = shooting::Frame::new(&sw, &st, theta0, 1.0, false).landing_on(&kinks);
                let frame =
                    if floored.get() { frame.with_rotation_bound(shooting::rotation_bound(&sw, &st)) } else { frame };
                let sys = FullPeriod(frame);
                let mut out: Vec<[f64; 12]> = Vec::with_capacity(ts.len());
                let mut next = 0;
                while next < ts.len() && ts[next] == 0.0 {
                    out.push(y0.into());
                    next += 1;
                }
                let sol = integrate_through_cancellable(
                    &sys,
                    0.0,
                    y0,
                    &stops,
                    &o,
                    shooting::SAMPLE_BATCH,
                    &|| watch.cancelled(),
                    |step| {
                        while next < ts.len() && ts[next] <= step.t {
                            out.push(step.dense(ts[next]).into());
                            next += 1;
                        }
                    },
                );
                (out, sol.failure)
            };
            shooting::run_floored(&floored, run, |r| r.1, |_| {})
        });
        let rows = watch.into_result(rows)?;
        if let Some(f) = rows.1 {
            return Err(PyRuntimeError::new_err(format!("trajectory: integration failed: {f}")));
        }
        let d = PyDict::new(py);
        d.set_item("theta", rows.0.iter().map(|r| theta0 + r[ix::U]).collect::<Vec<f64>>().into_pyarray(py))?;
        for (name, i) in [
            ("x", ix::X),
            ("y", ix::Y),
            ("hinge_x", ix::HX),
            ("hinge_y", ix::HY),
            ("work", ix::WORK),
            ("hinge_work", ix::HINGE_WORK),
            ("floquet_exponent", ix::LOG_MU),
        ] {
            d.set_item(name, rows.0.iter().map(|r| r[i]).collect::<Vec<f64>>().into_pyarray(py))?;
        }
        Ok(d)
    })
}

/// Two float64 arrays of one length.
type ArrayPair<'py> = (Bound<'py, numpy::PyArray1<f64>>, Bound<'py, numpy::PyArray1<f64>>);

fn pair<'py>(py: Python<'py>, n: usize, f: impl Fn(usize) -> (f64, f64)) -> ArrayPair<'py> {
    let (mut x, mut y) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for i in 0..n {
        let (a, b) = f(i);
        x.push(a);
        y.push(b);
    }
    (x.into_pyarray(py), y.into_pyarray(py))
}

/// Rows of the local connection at flat arrays of (α, θ): frame "rotation" (x', y') or "hinge".
#[pyfunction]
#[pyo3(signature = (alpha, theta, frame, drag_ratio))]
fn connection<'py>(
    py: Python<'py>,
    alpha: &Bound<'py, PyAny>,
    theta: &Bound<'py, PyAny>,
    frame: &str,
    drag_ratio: &Bound<'py, PyAny>,
) -> PyResult<ArrayPair<'py>> {
    let drag_ratio = real("drag_ratio", drag_ratio)?;
    crate::model::check_drag_ratio(drag_ratio)?;
    let fr = match frame {
        "rotation" => Frame::CentreOfRotation,
        "hinge" => Frame::Hinge,
        other => return Err(Error::invalid("frame", "'rotation' or 'hinge'", format!("{other:?}")).into()),
    };
    let (a, t) = (float_vec("alpha", alpha)?, float_vec("theta", theta)?);
    same_length(&["alpha", "theta"], &[a.len(), t.len()])?;
    Ok(pair(py, a.len(), |i| fields::connection(a[i], t[i], fr, drag_ratio)))
}

/// Curls of the connection rows, cos θ·b(α) and sin θ·b(α).
#[pyfunction]
fn curl<'py>(
    py: Python<'py>,
    alpha: &Bound<'py, PyAny>,
    theta: &Bound<'py, PyAny>,
    drag_ratio: &Bound<'py, PyAny>,
) -> PyResult<ArrayPair<'py>> {
    let drag_ratio = real("drag_ratio", drag_ratio)?;
    crate::model::check_drag_ratio(drag_ratio)?;
    let (a, t) = (float_vec("alpha", alpha)?, float_vec("theta", theta)?);
    same_length(&["alpha", "theta"], &[a.len(), t.len()])?;
    Ok(pair(py, a.len(), |i| fields::curl(a[i], t[i], drag_ratio)))
}

/// C_θ(α, θ) at flat arrays.
#[pyfunction]
fn buoyant_rotation<'py>(
    py: Python<'py>,
    alpha: &Bound<'py, PyAny>,
    theta: &Bound<'py, PyAny>,
    gamma: &Bound<'py, PyAny>,
    drag_ratio: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
    let gamma = real("gamma", gamma)?;
    let drag_ratio = real("drag_ratio", drag_ratio)?;
    let sw = Swimmer::new(gamma, drag_ratio)?;
    let (a, t) = (float_vec("alpha", alpha)?, float_vec("theta", theta)?);
    same_length(&["alpha", "theta"], &[a.len(), t.len()])?;
    Ok((0..a.len()).map(|i| fields::buoyant_rotation(a[i], t[i], &sw)).collect::<Vec<f64>>().into_pyarray(py))
}

/// The shape coefficients a, r, r', b, k at an array of α.
#[pyfunction]
fn coefficients<'py>(
    py: Python<'py>,
    alpha: &Bound<'py, PyAny>,
    drag_ratio: &Bound<'py, PyAny>,
    kinematics_name: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let drag_ratio = real("drag_ratio", drag_ratio)?;
    crate::model::check_drag_ratio(drag_ratio)?;
    let sw = Swimmer::new(1.0, drag_ratio)?.with_kinematics(kinematics(kinematics_name)?);
    let cs: Vec<_> = float_vec("alpha", alpha)?.iter().map(|&al| sw.coefficients(al)).collect();
    let d = PyDict::new(py);
    d.set_item("a", cs.iter().map(|c| c.a).collect::<Vec<_>>().into_pyarray(py))?;
    d.set_item("r", cs.iter().map(|c| c.r).collect::<Vec<_>>().into_pyarray(py))?;
    d.set_item("dr", cs.iter().map(|c| c.dr).collect::<Vec<_>>().into_pyarray(py))?;
    d.set_item("b", cs.iter().map(|c| c.b).collect::<Vec<_>>().into_pyarray(py))?;
    d.set_item("k", cs.iter().map(|c| c.k).collect::<Vec<_>>().into_pyarray(py))?;
    Ok(d)
}

/// All rates (Eq. 3 and 5, powers) at flat arrays of (α, θ, α̇).
#[pyfunction]
#[pyo3(signature = (alpha, theta, alpha_dot, gamma, drag_ratio, kinematics_name))]
fn velocities<'py>(
    py: Python<'py>,
    alpha: &Bound<'py, PyAny>,
    theta: &Bound<'py, PyAny>,
    alpha_dot: &Bound<'py, PyAny>,
    gamma: &Bound<'py, PyAny>,
    drag_ratio: &Bound<'py, PyAny>,
    kinematics_name: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let gamma = real("gamma", gamma)?;
    let drag_ratio = real("drag_ratio", drag_ratio)?;
    let sw = Swimmer::new(gamma, drag_ratio)?.with_kinematics(kinematics(kinematics_name)?);
    let (a, t, ad) = (float_vec("alpha", alpha)?, float_vec("theta", theta)?, float_vec("alpha_dot", alpha_dot)?);
    same_length(&["alpha", "theta", "alpha_dot"], &[a.len(), t.len(), ad.len()])?;
    let rs: Vec<_> = (0..a.len()).map(|i| sw.rates(a[i], ad[i], t[i])).collect();
    let d = PyDict::new(py);
    let put = |name: &str, f: fn(&crate::model::Rates) -> f64| {
        d.set_item(name, rs.iter().map(f).collect::<Vec<_>>().into_pyarray(py))
    };
    put("theta_dot", |r| r.theta_dot)?;
    put("x_dot", |r| r.hinge[0])?;
    put("y_dot", |r| r.hinge[1])?;
    put("xc_dot", |r| r.centre[0])?;
    put("yc_dot", |r| r.centre[1])?;
    put("power", |r| r.power)?;
    put("hinge_power", |r| r.hinge_power)?;
    Ok(d)
}

/// (ẋ, ẏ, θ̇) from the general 3×3 RFT solve (Eq. 1-2) at one point.
#[pyfunction]
fn rft_velocity(
    alpha: &Bound<'_, PyAny>,
    theta: &Bound<'_, PyAny>,
    alpha_dot: &Bound<'_, PyAny>,
    gamma: &Bound<'_, PyAny>,
    drag_ratio: &Bound<'_, PyAny>,
) -> PyResult<(f64, f64, f64)> {
    let alpha = real("alpha", alpha)?;
    let theta = real("theta", theta)?;
    let alpha_dot = real("alpha_dot", alpha_dot)?;
    let gamma = real("gamma", gamma)?;
    let drag_ratio = real("drag_ratio", drag_ratio)?;
    Swimmer::new(gamma, drag_ratio)?;
    let v = core_rft_velocity(alpha, theta, alpha_dot, gamma, drag_ratio);
    Ok((v[0], v[1], v[2]))
}

/// α(t) and α̇(t) of a stroke at an array of times.
#[pyfunction]
fn stroke_eval<'py>(
    py: Python<'py>,
    stroke_kind: &str,
    stroke_coeffs: Vec<f64>,
    t: &Bound<'py, PyAny>,
) -> PyResult<ArrayPair<'py>> {
    let st = stroke(stroke_kind, &stroke_coeffs)?;
    let ts = float_vec("t", t)?;
    Ok(pair(py, ts.len(), |i| st.eval(ts[i])))
}

/// The fraction of a stroke's period with α below `lo` or above `hi`, exactly
/// (`Stroke::fraction_outside`).
#[pyfunction]
fn stroke_outside(stroke_kind: &str, stroke_coeffs: Vec<f64>, lo: f64, hi: f64) -> PyResult<f64> {
    Ok(stroke(stroke_kind, &stroke_coeffs)?.fraction_outside(lo, hi))
}

/// The smallest and largest α of a stroke (validates it).
#[pyfunction]
fn stroke_range(stroke_kind: &str, stroke_coeffs: Vec<f64>) -> PyResult<(f64, f64)> {
    Ok(stroke(stroke_kind, &stroke_coeffs)?.range())
}

/// (min, t_min, max, t_max) of q(t) = c0 + Σ (a_k cos kt + b_k sin kt), exactly
/// (`stroke::trig_extremes`).
#[pyfunction]
fn trig_extremes(c0: &Bound<'_, PyAny>, a: &Bound<'_, PyAny>, b: &Bound<'_, PyAny>) -> PyResult<(f64, f64, f64, f64)> {
    let c0 = real("c0", c0)?;
    let (a, b) = (float_vec("a", a)?, float_vec("b", b)?);
    let e = crate::stroke::trig_extremes(c0, &a, &b)?;
    Ok((e.min, e.t_min, e.max, e.t_max))
}

/// The times of every critical point of Σ (a_k cos kt + b_k sin kt) (`stroke::critical_times`).
#[pyfunction]
fn critical_times<'py>(
    py: Python<'py>,
    a: &Bound<'py, PyAny>,
    b: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
    let (a, b) = (float_vec("a", a)?, float_vec("b", b)?);
    same_length(&["a", "b"], &[a.len(), b.len()])?;
    Ok(crate::stroke::critical_times(&a, &b)?.into_pyarray(py))
}

/// θ(t) of the linearised cycle (Eq. 7) for the paper's sinusoid, at flat arrays of equal
/// length (t, α0, γ) (`linearised::theta_of`).
#[pyfunction]
fn linearised_theta<'py>(
    py: Python<'py>,
    t: &Bound<'py, PyAny>,
    alpha0: &Bound<'py, PyAny>,
    gamma: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
    let (t, a0, g) = (float_vec("t", t)?, float_vec("alpha0", alpha0)?, float_vec("gamma", gamma)?);
    same_length(&["t", "alpha0", "gamma"], &[t.len(), a0.len(), g.len()])?;
    let kappa = crate::linearised::KAPPA_PER_GAMMA;
    Ok((0..t.len())
        .map(|i| crate::linearised::theta_of(kappa * g[i], 0.5 * a0[i], &[0.0], &[0.5 * a0[i]], t[i]))
        .collect::<Vec<_>>()
        .into_pyarray(py))
}

/// Every default and bound of the core, read by the Python package (one source of truth).
fn defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    let o = Options::default();
    d.set_item("rtol", o.rtol)?;
    d.set_item("atol", o.atol)?;
    d.set_item("rtol_range", (cycle::RTOL_MIN, cycle::RTOL_MAX))?;
    d.set_item("atol_range", (cycle::ATOL_MIN, cycle::ATOL_MAX))?;
    d.set_item("max_periods", cycle::DEFAULT_MAX_PERIODS)?;
    d.set_item("max_samples", cycle::MAX_SAMPLES)?;
    d.set_item("theta_guess_max", cycle::THETA_GUESS_MAX)?;
    d.set_item("contract_k", cycle::CONTRACT_K)?;
    d.set_item("gamma_range", (crate::model::GAMMA_MIN, crate::model::GAMMA_MAX))?;
    d.set_item("drag_ratio_range", (crate::model::DRAG_RATIO_MIN, 1.0))?;
    d.set_item("paper_drag_ratio", crate::model::PAPER_DRAG_RATIO)?;
    d.set_item("alpha0_min", crate::stroke::ALPHA0_MIN)?;
    d.set_item("max_harmonics", crate::stroke::MAX_HARMONICS)?;
    d.set_item("kappa_per_gamma", crate::linearised::KAPPA_PER_GAMMA)?;
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(limit_cycle, m)?)?;
    m.add_function(wrap_pyfunction!(map_points, m)?)?;
    m.add_class::<LentCores>()?;
    m.add_function(wrap_pyfunction!(trajectory, m)?)?;
    m.add_function(wrap_pyfunction!(connection, m)?)?;
    m.add_function(wrap_pyfunction!(curl, m)?)?;
    m.add_function(wrap_pyfunction!(buoyant_rotation, m)?)?;
    m.add_function(wrap_pyfunction!(coefficients, m)?)?;
    m.add_function(wrap_pyfunction!(velocities, m)?)?;
    m.add_function(wrap_pyfunction!(rft_velocity, m)?)?;
    m.add_function(wrap_pyfunction!(stroke_eval, m)?)?;
    m.add_function(wrap_pyfunction!(stroke_range, m)?)?;
    m.add_function(wrap_pyfunction!(stroke_outside, m)?)?;
    m.add_function(wrap_pyfunction!(trig_extremes, m)?)?;
    m.add_function(wrap_pyfunction!(critical_times, m)?)?;
    m.add_function(wrap_pyfunction!(linearised_theta, m)?)?;
    crate::hydro_bindings::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("DEFAULTS", defaults(m.py())?)?;
    Ok(())
}
