//! Python bindings of `hydrodynamics` (`twolink._core.hydro_*`), and the kinematics name
//! "hydro:<model>:<L/R>" by which `limit_cycle`, `map_points` and the rest select a table.

use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;

use crate::bindings::run_watched;
use crate::bindings::{float_vec, real};
use crate::hydrodynamics::{self, CoefficientTable, Model, Resolution, TABLE_RESOLUTION, TABLE_VERSION};
use crate::model::Kinematics;
use crate::sweep::Progress;
use std::sync::atomic::Ordering;

fn model(name: &str) -> PyResult<Model> {
    Ok(Model::parse(name)?)
}

/// Kinematics of "<model>:<L/R>" (the part after "hydro:"), building the table if needed.
pub fn table_kinematics(spec: &str) -> PyResult<Kinematics> {
    let (m, a) = spec.split_once(':').ok_or_else(|| {
        PyValueError::new_err(format!("kinematics 'hydro:<model>:<aspect_ratio>' expected, got 'hydro:{spec}'"))
    })?;
    let aspect: f64 =
        a.parse().map_err(|_| PyValueError::new_err(format!("aspect_ratio must be a number, got {a:?}")))?;
    Ok(Kinematics::Table(hydrodynamics::table(model(m)?, aspect)?))
}

/// ℛ(α) (n × 4 × 4, flattened row-major) at θ for each α, solved in parallel (Ctrl-C stops
/// it); `level` None is the tables' resolution, else refinement level ℓ (`Resolution::level`).
#[pyfunction]
#[pyo3(signature = (alpha, aspect_ratio, model_name, theta=None, level=None))]
fn hydro_resistance<'py>(
    py: Python<'py>,
    alpha: &Bound<'py, PyAny>,
    aspect_ratio: &Bound<'py, PyAny>,
    model_name: &str,
    theta: Option<&Bound<'py, PyAny>>,
    level: Option<usize>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let aspect_ratio = real("aspect_ratio", aspect_ratio)?;
    let theta = theta.map(|v| real("theta", v)).transpose()?.unwrap_or(0.0);
    let m = model(model_name)?;
    hydrodynamics::check_aspect_for(m, aspect_ratio)?;
    let al = float_vec("alpha", alpha)?;
    for &x in &al {
        crate::error::check_open("alpha", x, 0.0, 2.0 * std::f64::consts::PI, "in (0, 2π)")?;
    }
    if !theta.is_finite() {
        return Err(PyValueError::new_err(format!("theta must be finite, got {theta}")));
    }
    if matches!(level, Some(l) if l > 6) {
        return Err(PyValueError::new_err(format!("level must be in [0, 6], got {}", level.unwrap())));
    }
    let res = level.map(Resolution::level).unwrap_or(TABLE_RESOLUTION);
    let progress = Progress::default();
    let work = || -> Result<Vec<f64>, crate::error::Error> {
        let blocks: Vec<[f64; 16]> = al
            .par_iter()
            .map(|&x| {
                if progress.cancel.load(Ordering::Relaxed) {
                    return Err(crate::error::Error::Interrupted);
                }
                let r = hydrodynamics::resistance_at(m, x, theta, aspect_ratio, res);
                Ok(std::array::from_fn(|k| r[(k / 4, k % 4)]))
            })
            .collect::<Result<_, _>>()?;
        Ok(blocks.concat())
    };
    let out = run_watched(py, &progress, work, |_| Ok(()))??;
    Ok(out.into_pyarray(py))
}

/// Builds (or finds) the table of (model, L/R) and registers it; returns whether it was new.
/// `on_progress(solves)` is called every poll while it builds; Ctrl-C stops it promptly.
#[pyfunction]
#[pyo3(signature = (aspect_ratio, model_name, on_progress=None))]
fn hydro_table(
    py: Python<'_>,
    aspect_ratio: &Bound<'_, PyAny>,
    model_name: &str,
    on_progress: Option<Bound<'_, PyAny>>,
) -> PyResult<bool> {
    let aspect_ratio = real("aspect_ratio", aspect_ratio)?;
    let m = model(model_name)?;
    hydrodynamics::check_aspect_for(m, aspect_ratio)?;
    let had = hydrodynamics::is_registered(m, aspect_ratio);
    if had {
        return Ok(false);
    }
    let progress = Progress::default();
    let poll = |_: Python<'_>| -> PyResult<()> {
        if let Some(cb) = &on_progress {
            cb.call1((progress.done.load(Ordering::Relaxed),))?;
        }
        Ok(())
    };
    run_watched(py, &progress, || hydrodynamics::table_watched(m, aspect_ratio, &progress), poll)??;
    Ok(true)
}

/// The registered table's stored form: (version, [4 series], tow).
#[pyfunction]
fn hydro_table_parts(
    py: Python<'_>,
    aspect_ratio: &Bound<'_, PyAny>,
    model_name: &str,
) -> PyResult<(u32, Vec<Vec<f64>>, f64)> {
    let aspect_ratio = real("aspect_ratio", aspect_ratio)?;
    let m = model(model_name)?;
    let t = py.detach(|| hydrodynamics::table(m, aspect_ratio))?;
    Ok((TABLE_VERSION, t.series.to_vec(), t.tow))
}

/// Registers a table from its stored form (a disk cache); a damaged one raises ValueError.
#[pyfunction]
fn hydro_register(aspect_ratio: f64, model_name: &str, version: u32, series: Vec<Vec<f64>>, tow: f64) -> PyResult<()> {
    if version != TABLE_VERSION {
        return Err(PyValueError::new_err(format!("table version must be {TABLE_VERSION}, got {version}")));
    }
    let s: [Vec<f64>; 4] =
        series.try_into().map_err(|_| PyValueError::new_err("series must hold 4 Chebyshev series (a, r, k, D)"))?;
    hydrodynamics::register(CoefficientTable::from_parts(model(model_name)?, aspect_ratio, s, tow)?);
    Ok(())
}

/// a, r, dr, b, k, d and `valid` at an array of α from the table of (model, L/R).
#[pyfunction]
fn hydro_coefficients<'py>(
    py: Python<'py>,
    alpha: &Bound<'py, PyAny>,
    aspect_ratio: &Bound<'py, PyAny>,
    model_name: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let aspect_ratio = real("aspect_ratio", aspect_ratio)?;
    let m = model(model_name)?;
    let t = py.detach(|| hydrodynamics::table(m, aspect_ratio))?;
    let al = &float_vec("alpha", alpha)?;
    for &x in al {
        if !(x.is_finite() && (0.0..=2.0 * std::f64::consts::PI).contains(&x)) {
            return Err(PyValueError::new_err(format!("alpha must be finite and in [0, 2π], got {x}")));
        }
    }
    let ev: Vec<[f64; 5]> = al.iter().map(|&x| t.evaluate(x)).collect();
    let d = PyDict::new(py);
    for (name, i) in [("a", 0), ("r", 1), ("dr", 2), ("k", 3), ("d", 4)] {
        d.set_item(name, ev.iter().map(|e| e[i]).collect::<Vec<_>>().into_pyarray(py))?;
    }
    d.set_item("b", ev.iter().map(|e| e[0] + e[2]).collect::<Vec<_>>().into_pyarray(py))?;
    d.set_item("valid", al.iter().map(|&x| t.valid(x)).collect::<Vec<bool>>().into_pyarray(py))?;
    Ok(d)
}

/// (valid α_min, unit drag η⊥ in μ units, tow ℛ_xx(π)/η⊥, RFT drag ratio) of (model, L/R).
#[pyfunction]
fn hydro_info(py: Python<'_>, aspect_ratio: &Bound<'_, PyAny>, model_name: &str) -> PyResult<(f64, f64, f64, f64)> {
    let aspect_ratio = real("aspect_ratio", aspect_ratio)?;
    let m = model(model_name)?;
    let t = py.detach(|| hydrodynamics::table(m, aspect_ratio))?;
    Ok((t.valid_min, hydrodynamics::unit_drag(m, aspect_ratio), t.tow, t.rft_ratio))
}

/// The smallest valid α of (model, L/R) (`hydrodynamics::valid_alpha_min`; no table needed).
#[pyfunction]
fn hydro_valid_min(aspect_ratio: &Bound<'_, PyAny>, model_name: &str) -> PyResult<f64> {
    let m = model(model_name)?;
    let aspect_ratio = hydrodynamics::check_aspect_for(m, real("aspect_ratio", aspect_ratio)?)?;
    Ok(hydrodynamics::valid_alpha_min(m, aspect_ratio))
}

/// The table format version (part of the cache key).
#[pyfunction]
fn hydro_table_version() -> u32 {
    TABLE_VERSION
}

/// Whether the table of (model, L/R) is built or loaded in this process.
#[pyfunction]
fn hydro_is_registered(aspect_ratio: &Bound<'_, PyAny>, model_name: &str) -> PyResult<bool> {
    let aspect_ratio = real("aspect_ratio", aspect_ratio)?;
    Ok(hydrodynamics::is_registered(model(model_name)?, aspect_ratio))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(hydro_table_version, m)?)?;
    m.add_function(wrap_pyfunction!(hydro_valid_min, m)?)?;
    m.add_function(wrap_pyfunction!(hydro_is_registered, m)?)?;
    m.add_function(wrap_pyfunction!(hydro_resistance, m)?)?;
    m.add_function(wrap_pyfunction!(hydro_table, m)?)?;
    m.add_function(wrap_pyfunction!(hydro_table_parts, m)?)?;
    m.add_function(wrap_pyfunction!(hydro_register, m)?)?;
    m.add_function(wrap_pyfunction!(hydro_coefficients, m)?)?;
    m.add_function(wrap_pyfunction!(hydro_info, m)?)?;
    Ok(())
}
