//! twolink: the buoyant two-link swimmer at low Reynolds number (Burton, Hatton, Choset &
//! Hosoi, Phys. Fluids 22, 091703, 2010); the model is written down in docs/model.md.
//!
//! Modules, from the bottom up: `error`, `trig` (sin and cos), `kept` (per-thread caches); the model (`model`, `stroke`, `fields`, `linearised`,
//! and `hydrodynamics`, the slender-body resistance of the two links with their interactions);
//! the integrator (`tableau`, `controller`, `stepper`); the limit cycle (`cycle`: options,
//! results and the accuracy contract; the solvers `shooting` and `collocation`; the dispatcher
//! `limit_cycle`); parallel sweeps (`sweep`). The Python bindings (`bindings`) are behind the
//! `python` feature that maturin turns on (`hydro_bindings` for the hydrodynamics).

// `!(x > 0.0)` is how this crate refuses NaN together with the values out of range.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod error;
mod kept;
pub mod trig;

pub mod fields;
pub mod hydrodynamics;
pub mod linearised;
pub mod model;
pub mod stroke;

pub mod controller;
pub mod stepper;
pub mod tableau;

pub mod collocation;
pub mod cycle;
pub mod limit_cycle;
pub mod shooting;
pub mod time_map;

pub mod sweep;

#[cfg(feature = "python")]
mod bindings;
#[cfg(feature = "python")]
mod hydro_bindings;

pub use error::Error;
pub use limit_cycle::{limit_cycle, CycleOptions, LimitCycle, Status};
pub use model::{Kinematics, Swimmer};
pub use stepper::{integrate, Options, Stats, System};
pub use stroke::Stroke;

/// The compiled module `twolink._core`.
#[cfg(feature = "python")]
#[pyo3::pymodule]
fn _core(m: &pyo3::Bound<'_, pyo3::types::PyModule>) -> pyo3::PyResult<()> {
    bindings::register(m)
}
