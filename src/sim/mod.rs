//! Simulation: the plant on its own, the closed loop, the references it tracks, the
//! workspace check, the metrics, the joint-limit report and recordings, the station module,
//! and the one builder of runs from parameters ([`scenario`]).

pub mod arm_task;
pub mod closed_loop;
pub mod joint_limits;
pub mod metrics;
pub mod plant;
pub mod reach;
pub mod recorder;
pub mod scenario;
pub mod station;
pub mod station6;
pub mod trajectory;

pub use closed_loop::*;
pub use plant::PlanarPlant;
