//! # fbrms — flexible base redundant manipulator system
//!
//! A planar robot arm with more joints than its task needs, mounted on a springy base.
//! The arm tracks an end-effector path while its spare (null-space) motion shapes the
//! reaction it puts on the base: to zero (MBDF), to a damping force (BEDP), or to the
//! optimum of an LQR on the base's energy and reaction (LQR).
//!
//! The crate is layered, bottom up: [`multibody`] (the mechanics), [`linalg`] (the
//! numerics), [`control`] (the laws) and [`sim`] (plant, closed loop, references, metrics,
//! the builder) are plain Rust; [`capi`] (C ABI) and [`fmi`] (FMI 2.0 co-simulation) are
//! thin adapters on top, and the `fbrms` program's `cli` another.
//!
//! ```
//! use fbrms::multibody::planar;
//! use fbrms::sim::scenario;
//! use fbrms::{Law, RunParams};
//! let params = RunParams { duration: 1.0, ..RunParams::default() };
//! let mut sim = scenario::tracking::<planar::Model<3>, _, _, _>(&params, Law::Lqr, scenario::sim_config(&params)).unwrap();
//! sim.run_until(1.0, |_| {}).unwrap();
//! assert!(sim.metrics().max_error < 1e-3);
//! ```

pub mod capi;
pub mod control;
pub mod error;
pub(crate) mod ffi_guard;
pub mod fmi;
pub mod limits;
pub mod linalg;
pub mod multibody;
pub mod params;
pub mod sim;
pub mod state_io;

pub use control::{ControlOutput, Controller, ControllerConfig, Law, PlanarController};
pub use error::{Error, Result};
pub use sim::metrics::RunMetrics;
pub use multibody::{Coordinates, Data, MountFrame, Multibody, State};
pub use sim::plant::{PlanarPlant, Plant, PlantInputs, PlantOutputs};
pub use params::{BodyParams, FigureEightParams, GainParams, Guards, ModelKind, RunParams, SystemParams};
pub use sim::{PlanarSimulation, SimConfig, Simulation};
pub use sim::trajectory::{TaskPoint, Trajectory};

/// Largest planar arm the runtime-sized front ends (CLI, C ABI, FMU) instantiate.
pub const MAX_ARM_LINKS: usize = 6;

/// Largest spatial arm (joints) the runtime-sized front ends instantiate.
pub const MAX_SPATIAL_JOINTS: usize = 7;

/// Runs `$body` with the const `$nm` set to the runtime arm size `$n` (2..=6), or returns
/// an error for other sizes. `$body` must evaluate to a `fbrms::Result`.
#[macro_export]
macro_rules! with_arm_links {
    ($n:expr, $nm:ident => $body:expr) => {
        match $n {
            2 => { const $nm: usize = 2; $body }
            3 => { const $nm: usize = 3; $body }
            4 => { const $nm: usize = 4; $body }
            5 => { const $nm: usize = 5; $body }
            6 => { const $nm: usize = 6; $body }
            n => Err($crate::Error::InvalidParameter {
                name: "links".into(),
                reason: format!("arms of {} links are not supported (2..={})", n, $crate::MAX_ARM_LINKS),
            }),
        }
    };
}

/// Runs `$body` with the type `$model` set to the spatial model of the run-time task rows
/// `$nt` (2 or 3) and arm joints `$nm` (`$nt..=7`), or returns an error for other sizes:
/// the one place where a spatial parameter file's sizes become a type. `$body` must
/// evaluate to a `fbrms::Result`.
#[macro_export]
macro_rules! with_spatial_model {
    ($nt:expr, $nm:expr, $model:ident => $body:expr) => {
        $crate::with_spatial_model!(@sizes ($nt, $nm), $model, $body,
            (2, 2), (2, 3), (2, 4), (2, 5), (2, 6), (2, 7),
            (3, 3), (3, 4), (3, 5), (3, 6), (3, 7))
    };
    (@sizes $sizes:expr, $model:ident, $body:expr, $(($t:literal, $m:literal)),*) => {
        match $sizes {
            $(($t, $m) => {
                #[allow(dead_code)]
                type $model = $crate::multibody::spatial::Model<$t, $m>;
                $body
            })*
            (nt, nm) => Err($crate::Error::InvalidParameter {
                name: "joints".into(),
                reason: format!("spatial arms of {} joints tracking {} rows are not supported (2 or 3 rows, as many joints as rows up to {})", nm, nt, $crate::MAX_SPATIAL_JOINTS),
            }),
        }
    };
}
