//! The Python bindings (`twolink._core`): thin wrappers that convert arguments, run the Rust
//! kernels with the interpreter detached, watch for Ctrl-C, and convert results. The kernels
//! know nothing of Python; `Error` becomes a Python exception here, once.

use std::sync::atomic::Ordering;
use std::sync::Mutex;
use std::time::Duration;

use numpy::{IntoPyArray, PyReadonlyArray1};
use pyo3::exceptions::{PyKeyboardInterrupt, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::error::Error;
use crate::fields::{self, Frame};
use crate::limit_cycle::{limit_cycle as core_limit_cycle, CycleOptions, Integrator, LimitCycle};
use crate::model::{closed_form, rft_coefficients, rft_velocity as core_rft_velocity, Kinematics, Swimmer};
use crate::stepper::integrate;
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

/// How often the calling thread looks at progress and signals while workers run.
const POLL: Duration = Duration::from_millis(50);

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
        let handle = scope.spawn(work);
        let mut failure: Option<PyErr> = None;
        loop {
            let finished = py.detach(|| {
                let end = std::time::Instant::now() + POLL;
                while std::time::Instant::now() < end {
                    if handle.is_finished() {
                        return true;
                    }
                    std::thread::sleep(Duration::from_millis(2));
                }
                handle.is_finished()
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
        let out = py.detach(|| handle.join()).map_err(|_| PyValueError::new_err("a worker thread panicked"))?;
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
    match name {
        "closed_form" => Ok(Kinematics::ClosedForm),
        "rft" => Ok(Kinematics::RftSolve),
        other => Err(PyValueError::new_err(format!("kinematics must be 'closed_form' or 'rft', got {other:?}"))),
    }
}

/// A stroke from its Python description: ("sinusoid", [α0]) or ("fourier", [c0, a1..aK, b1..bK]).
fn stroke(kind: &str, coeffs: &[f64]) -> PyResult<Stroke> {
    match kind {
        "sinusoid" if coeffs.len() == 1 => Ok(Stroke::sinusoid(coeffs[0])?),
        "fourier" if coeffs.len() % 2 == 1 => {
            let k = coeffs.len() / 2;
            Ok(Stroke::fourier(coeffs[0], coeffs[1..1 + k].to_vec(), coeffs[1 + k..].to_vec())?)
        }
        _ => Err(PyValueError::new_err(format!(
            "stroke must be ('sinusoid', [alpha0]) or ('fourier', [c0, a1..aK, b1..bK]), got ({kind:?}, {} coefficients)",
            coeffs.len()
        ))),
    }
}

fn family(kind: &str, coeffs: &[f64]) -> PyResult<StrokeFamily> {
    match kind {
        "sinusoid" => Ok(StrokeFamily::Sinusoid),
        "fourier" if coeffs.len() % 2 == 1 => {
            let k = coeffs.len() / 2;
            Ok(StrokeFamily::FourierShape { c0: coeffs[0], a: coeffs[1..1 + k].to_vec(), b: coeffs[1 + k..].to_vec() })
        }
        _ => Err(PyValueError::new_err(format!("stroke family must be 'sinusoid' or ('fourier', [c0, a.., b..]), got {kind:?}"))),
    }
}

fn integrator(name: &str) -> PyResult<Integrator> {
    match name {
        "auto" => Ok(Integrator::Auto),
        "dopri5" => Ok(Integrator::Dopri5),
        "collocation" => Ok(Integrator::Collocation),
        other => Err(PyValueError::new_err(format!("integrator must be 'auto', 'dopri5' or 'collocation', got {other:?}"))),
    }
}

fn integrator_name(m: Integrator) -> &'static str {
    match m {
        Integrator::Auto => "auto",
        Integrator::Dopri5 => "dopri5",
        Integrator::Collocation => "collocation",
    }
}

fn cycle_options(rtol: f64, atol: f64, max_periods: usize, method: &str) -> PyResult<CycleOptions> {
    let mut o = CycleOptions::new(rtol, atol)?;
    o.integrator = integrator(method)?;
    if max_periods < 2 {
        return Err(PyValueError::new_err(format!("max_periods must be an integer >= 2, got {max_periods}")));
    }
    o.max_periods = max_periods;
    Ok(o)
}

fn slice<'a>(name: &str, a: &'a PyReadonlyArray1<'_, f64>) -> PyResult<&'a [f64]> {
    a.as_slice().map_err(|_| PyValueError::new_err(format!("{name} must be a contiguous 1-D float64 array")))
}

fn cycle_dict<'py>(py: Python<'py>, c: &LimitCycle) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in [
        ("theta0", c.theta0),
        ("residual", c.residual),
        ("dx", c.dx),
        ("dy", c.dy),
        ("hinge_dx", c.hinge_dx),
        ("hinge_dy", c.hinge_dy),
        ("work", c.work),
        ("hinge_work", c.hinge_work),
        ("mean_speed", c.mean_speed),
        ("mean_power", c.mean_power),
        ("efficiency", c.efficiency),
        ("floquet", c.floquet),
    ] {
        d.set_item(k, v)?;
    }
    d.set_item("periods", c.periods)?;
    d.set_item("nfev", c.stats.nfev)?;
    d.set_item("accepted", c.stats.accepted)?;
    d.set_item("rejected", c.stats.rejected)?;
    d.set_item("status", c.status as i32)?;
    d.set_item("message", &c.message)?;
    d.set_item("integrator", integrator_name(c.integrator))?;
    let s = &c.samples;
    if s.t.is_empty() {
        return Ok(d);
    }
    for (k, v) in [
        ("t", &s.t),
        ("alpha", &s.alpha),
        ("theta", &s.theta),
        ("x", &s.x),
        ("y", &s.y),
        ("hinge_x", &s.hinge_x),
        ("hinge_y", &s.hinge_y),
        ("power", &s.power),
    ] {
        d.set_item(k, v.clone().into_pyarray(py))?;
    }
    Ok(d)
}

/// Columns of many limit cycles as arrays (one entry per point), messages as a list.
fn columns<'py>(py: Python<'py>, cs: &[LimitCycle]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let floats: [(&str, fn(&LimitCycle) -> f64); 8] = [
        ("theta0", |c| c.theta0),
        ("residual", |c| c.residual),
        ("dx", |c| c.dx),
        ("dy", |c| c.dy),
        ("mean_speed", |c| c.mean_speed),
        ("mean_power", |c| c.mean_power),
        ("efficiency", |c| c.efficiency),
        ("floquet", |c| c.floquet),
    ];
    for (k, f) in floats {
        d.set_item(k, cs.iter().map(f).collect::<Vec<f64>>().into_pyarray(py))?;
    }
    d.set_item("periods", cs.iter().map(|c| c.periods as i64).collect::<Vec<_>>().into_pyarray(py))?;
    d.set_item("nfev", cs.iter().map(|c| c.stats.nfev as i64).collect::<Vec<_>>().into_pyarray(py))?;
    d.set_item("status", cs.iter().map(|c| c.status as i8).collect::<Vec<_>>().into_pyarray(py))?;
    d.set_item("message", cs.iter().map(|c| c.message.clone()).collect::<Vec<_>>())?;
    d.set_item("collocation", cs.iter().map(|c| c.integrator == Integrator::Collocation).collect::<Vec<_>>().into_pyarray(py))?;
    Ok(d)
}

/// One limit cycle of the paper's model (see `twolink.limit_cycle`).
#[pyfunction]
#[pyo3(signature = (stroke_kind, stroke_coeffs, gamma, *, drag_ratio, kinematics_name, rtol, atol, samples, theta_guess, max_periods, integrator_name="auto"))]
#[allow(clippy::too_many_arguments)]
fn limit_cycle<'py>(
    py: Python<'py>,
    stroke_kind: &str,
    stroke_coeffs: Vec<f64>,
    gamma: f64,
    drag_ratio: f64,
    kinematics_name: &str,
    rtol: f64,
    atol: f64,
    samples: usize,
    theta_guess: Option<f64>,
    max_periods: usize,
    integrator_name: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let st = stroke(stroke_kind, &stroke_coeffs)?;
    let sw = Swimmer::new(gamma, drag_ratio)?.with_kinematics(kinematics(kinematics_name)?);
    let mut o = cycle_options(rtol, atol, max_periods, integrator_name)?;
    o.samples = samples;
    if let Some(g) = theta_guess {
        if !g.is_finite() {
            return Err(PyValueError::new_err(format!("theta_guess must be finite, got {g}")));
        }
    }
    o.theta_guess = theta_guess;
    let c = py.detach(|| core_limit_cycle(&sw, &st, &o));
    cycle_dict(py, &c)
}

/// Limit cycles at the points (alpha0[i], gamma[i]) in parallel; the tile function of
/// `efficiency_map` (module level, plain arrays: picklable for any executor). `on_chunk(start,
/// columns)` is called from this thread as chunks finish, `on_progress(done)` every poll.
#[pyfunction]
#[pyo3(signature = (alpha0, gamma, family_kind, family_coeffs, *, drag_ratio, kinematics_name, rtol, atol, max_periods, threads=None, chunk=16, on_chunk=None, on_progress=None, integrator_name="auto"))]
#[allow(clippy::too_many_arguments)]
fn map_points<'py>(
    py: Python<'py>,
    alpha0: PyReadonlyArray1<'py, f64>,
    gamma: PyReadonlyArray1<'py, f64>,
    family_kind: &str,
    family_coeffs: Vec<f64>,
    drag_ratio: f64,
    kinematics_name: &str,
    rtol: f64,
    atol: f64,
    max_periods: usize,
    threads: Option<usize>,
    chunk: usize,
    on_chunk: Option<Bound<'py, PyAny>>,
    on_progress: Option<Bound<'py, PyAny>>,
    integrator_name: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let (a0, g) = (slice("alpha0", &alpha0)?, slice("gamma", &gamma)?);
    if a0.len() != g.len() {
        return Err(PyValueError::new_err(format!("alpha0 and gamma must have the same length, got {} and {}", a0.len(), g.len())));
    }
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

/// The state of the full system at `times` (sorted, within [0, 2π]) from θ(0) = theta0 with
/// x' = y' = x = y = 0 at t = 0, from dense output.
#[pyfunction]
#[pyo3(signature = (stroke_kind, stroke_coeffs, gamma, theta0, times, *, drag_ratio, kinematics_name, rtol, atol))]
#[allow(clippy::too_many_arguments)]
fn trajectory<'py>(
    py: Python<'py>,
    stroke_kind: &str,
    stroke_coeffs: Vec<f64>,
    gamma: f64,
    theta0: f64,
    times: PyReadonlyArray1<'py, f64>,
    drag_ratio: f64,
    kinematics_name: &str,
    rtol: f64,
    atol: f64,
) -> PyResult<Bound<'py, PyDict>> {
    use crate::limit_cycle::{ix, Period};
    let st = stroke(stroke_kind, &stroke_coeffs)?;
    let sw = Swimmer::new(gamma, drag_ratio)?.with_kinematics(kinematics(kinematics_name)?);
    let o = cycle_options(rtol, atol, 2, "dopri5")?.integration;
    let ts = slice("times", &times)?.to_vec();
    if ts.windows(2).any(|w| w[1] < w[0]) || ts.iter().any(|t| !(t.is_finite() && *t >= 0.0 && *t <= std::f64::consts::TAU)) {
        return Err(PyValueError::new_err("times must be sorted and within [0, 2π]"));
    }
    let rows = py.detach(|| {
        let mut y0 = nalgebra::SVector::<f64, 8>::zeros();
        y0[ix::THETA] = theta0;
        y0[ix::DTHETA] = 1.0;
        let mut out: Vec<[f64; 8]> = Vec::with_capacity(ts.len());
        let mut next = 0;
        while next < ts.len() && ts[next] == 0.0 {
            out.push(y0.into());
            next += 1;
        }
        let sol = integrate(&Period { swimmer: &sw, stroke: &st }, 0.0, y0, std::f64::consts::TAU, &o, |step| {
            while next < ts.len() && ts[next] <= step.t {
                out.push(step.dense(ts[next]).into());
                next += 1;
            }
        });
        (out, sol.failure)
    });
    if let Some(f) = rows.1 {
        return Err(PyValueError::new_err(format!("integration failed: {f}")));
    }
    let d = PyDict::new(py);
    for (name, i) in [("theta", ix::THETA), ("dtheta", ix::DTHETA), ("x", ix::XC), ("y", ix::YC), ("hinge_x", ix::XH), ("hinge_y", ix::YH), ("work", ix::WORK), ("hinge_work", ix::HINGE_WORK)] {
        d.set_item(name, rows.0.iter().map(|r| r[i]).collect::<Vec<f64>>().into_pyarray(py))?;
    }
    Ok(d)
}

fn check_ratio(drag_ratio: f64) -> PyResult<()> {
    Swimmer::new(1.0, drag_ratio)?;
    Ok(())
}

fn pair<'py>(py: Python<'py>, n: usize, f: impl Fn(usize) -> (f64, f64)) -> (Bound<'py, numpy::PyArray1<f64>>, Bound<'py, numpy::PyArray1<f64>>) {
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
    alpha: PyReadonlyArray1<'py, f64>,
    theta: PyReadonlyArray1<'py, f64>,
    frame: &str,
    drag_ratio: f64,
) -> PyResult<(Bound<'py, numpy::PyArray1<f64>>, Bound<'py, numpy::PyArray1<f64>>)> {
    check_ratio(drag_ratio)?;
    let fr = match frame {
        "rotation" => Frame::Rotation,
        "hinge" => Frame::Hinge,
        other => return Err(PyValueError::new_err(format!("frame must be 'rotation' or 'hinge', got {other:?}"))),
    };
    let (a, t) = (slice("alpha", &alpha)?, slice("theta", &theta)?);
    Ok(pair(py, a.len(), |i| fields::connection(a[i], t[i], fr, drag_ratio)))
}

/// Curls of the connection rows, cos θ·b(α) and sin θ·b(α).
#[pyfunction]
fn curl<'py>(
    py: Python<'py>,
    alpha: PyReadonlyArray1<'py, f64>,
    theta: PyReadonlyArray1<'py, f64>,
    drag_ratio: f64,
) -> PyResult<(Bound<'py, numpy::PyArray1<f64>>, Bound<'py, numpy::PyArray1<f64>>)> {
    check_ratio(drag_ratio)?;
    let (a, t) = (slice("alpha", &alpha)?, slice("theta", &theta)?);
    Ok(pair(py, a.len(), |i| fields::curl(a[i], t[i], drag_ratio)))
}

/// C_θ(α, θ) at flat arrays.
#[pyfunction]
fn buoyant_rotation<'py>(
    py: Python<'py>,
    alpha: PyReadonlyArray1<'py, f64>,
    theta: PyReadonlyArray1<'py, f64>,
    gamma: f64,
    drag_ratio: f64,
) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
    let sw = Swimmer::new(gamma, drag_ratio)?;
    let (a, t) = (slice("alpha", &alpha)?, slice("theta", &theta)?);
    Ok((0..a.len()).map(|i| fields::buoyant_rotation(a[i], t[i], &sw)).collect::<Vec<f64>>().into_pyarray(py))
}

/// The shape coefficients a, r, r', b, k at an array of α.
#[pyfunction]
fn coefficients<'py>(py: Python<'py>, alpha: PyReadonlyArray1<'py, f64>, drag_ratio: f64, kinematics_name: &str) -> PyResult<Bound<'py, PyDict>> {
    check_ratio(drag_ratio)?;
    let kin = kinematics(kinematics_name)?;
    let a = slice("alpha", &alpha)?;
    let cs: Vec<_> = a
        .iter()
        .map(|&al| match kin {
            Kinematics::ClosedForm => closed_form(al, drag_ratio),
            Kinematics::RftSolve => rft_coefficients(al, drag_ratio),
            Kinematics::Table(t) => t.coefficients(al),
        })
        .collect();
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
    alpha: PyReadonlyArray1<'py, f64>,
    theta: PyReadonlyArray1<'py, f64>,
    alpha_dot: PyReadonlyArray1<'py, f64>,
    gamma: f64,
    drag_ratio: f64,
    kinematics_name: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let sw = Swimmer::new(gamma, drag_ratio)?.with_kinematics(kinematics(kinematics_name)?);
    let (a, t, ad) = (slice("alpha", &alpha)?, slice("theta", &theta)?, slice("alpha_dot", &alpha_dot)?);
    let rs: Vec<_> = (0..a.len()).map(|i| sw.rates(a[i], ad[i], t[i])).collect();
    let d = PyDict::new(py);
    let put = |name: &str, f: fn(&crate::model::Rates) -> f64| d.set_item(name, rs.iter().map(f).collect::<Vec<_>>().into_pyarray(py));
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
fn rft_velocity(alpha: f64, theta: f64, alpha_dot: f64, gamma: f64, drag_ratio: f64) -> PyResult<(f64, f64, f64)> {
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
    t: PyReadonlyArray1<'py, f64>,
) -> PyResult<(Bound<'py, numpy::PyArray1<f64>>, Bound<'py, numpy::PyArray1<f64>>)> {
    let st = stroke(stroke_kind, &stroke_coeffs)?;
    let ts = slice("t", &t)?;
    Ok(pair(py, ts.len(), |i| st.eval(ts[i])))
}

/// The smallest and largest α of a stroke (validates it).
#[pyfunction]
fn stroke_range(stroke_kind: &str, stroke_coeffs: Vec<f64>) -> PyResult<(f64, f64)> {
    Ok(stroke(stroke_kind, &stroke_coeffs)?.range())
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(limit_cycle, m)?)?;
    m.add_function(wrap_pyfunction!(map_points, m)?)?;
    m.add_function(wrap_pyfunction!(trajectory, m)?)?;
    m.add_function(wrap_pyfunction!(connection, m)?)?;
    m.add_function(wrap_pyfunction!(curl, m)?)?;
    m.add_function(wrap_pyfunction!(buoyant_rotation, m)?)?;
    m.add_function(wrap_pyfunction!(coefficients, m)?)?;
    m.add_function(wrap_pyfunction!(velocities, m)?)?;
    m.add_function(wrap_pyfunction!(rft_velocity, m)?)?;
    m.add_function(wrap_pyfunction!(stroke_eval, m)?)?;
    m.add_function(wrap_pyfunction!(stroke_range, m)?)?;
    crate::hydro_bindings::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
