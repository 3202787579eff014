//! twolink: the buoyant two-link swimmer at low Reynolds number (Burton, Hatton, Choset &
//! Hosoi, Phys. Fluids 22, 091703, 2010). The numerical core needs no Python; the bindings
//! (`bindings.rs`) are behind the `python` feature that maturin turns on.

pub mod controller;
pub mod error;
pub mod hydrodynamics;
pub mod limit_cycle;
pub mod model;
pub mod collocation;
pub mod stepper;
pub mod stroke;
pub mod tableau;

pub use error::Error;
pub use limit_cycle::{limit_cycle, CycleOptions, LimitCycle, Status};
pub use model::{Kinematics, Swimmer};
pub use stepper::{integrate, Options, Stats, System};
pub use stroke::Stroke;
pub mod sweep;
pub mod fields;

#[cfg(feature = "python")]
mod bindings;
#[cfg(feature = "python")]
mod hydro_bindings;

/// The compiled module `twolink._core`.
#[cfg(feature = "python")]
#[pyo3::pymodule]
fn _core(m: &pyo3::Bound<'_, pyo3::types::PyModule>) -> pyo3::PyResult<()> {
    bindings::register(m)
}
