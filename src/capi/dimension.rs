//! What the C ABI needs of a model type beyond the seam ([`Multibody`]): the scenario run a
//! model handle's simulations start from, and the mount built from the caller's two arrays.
//! One implementation per dimension; the controllers and simulations are written once over
//! it (as the FMU layer over `fmi::adapter::FmuModel`).

use nalgebra::SVector;

use super::status::Fault;
use crate::multibody::{planar, spatial, Multibody};
use crate::params::{RunParams, SpatialSystemParams, SystemDescription};

/// A model the C library's controllers and simulations serve.
pub(crate) trait CapiModel<const NB: usize, const NT: usize, const NM: usize>: Multibody<NB, NT, NM, Params: SystemDescription> + Send + Sync + 'static {
    /// The scenario's run around `system`: its initial angles, gains, figure-eight, step,
    /// duration and guards, the system replaced by this one (what `fbrms simulate --params`
    /// gives a file holding only this system).
    fn scenario_run(system: Self::Params) -> RunParams<Self::Params>;

    /// The mount of `pose` and `velocity` (`NB` finite numbers each, read and checked
    /// finite), or the refusal of a mount this model cannot stand on. The one place where
    /// the C arrays become a mount.
    fn mount_from(pose: SVector<f64, NB>, velocity: SVector<f64, NB>) -> Result<Self::Mount, Fault>;
}

impl<const NM: usize> CapiModel<3, 2, NM> for planar::Model<NM> {
    fn scenario_run(system: Self::Params) -> RunParams<Self::Params> {
        RunParams { system, ..RunParams::default() }
    }

    fn mount_from(pose: SVector<f64, 3>, velocity: SVector<f64, 3>) -> Result<planar::Mount, Fault> {
        Ok(planar::Mount { pose, velocity })
    }
}

/// The spatial scenario a system belongs to: planar6's run for planar6's system, spatial7's
/// for every other (the run a spatial file's missing fields take). A task of fewer than 3
/// rows has no plane to tilt spatial7's figure into: its figure lies untilted in the task's
/// own plane (a parameter file of such a system must say `"tilt": 0`; the C caller cannot).
pub(crate) fn spatial_scenario_run(system: SpatialSystemParams) -> RunParams<SpatialSystemParams> {
    let mut scenario = if system == spatial::planar6() { crate::params::spatial::planar6_run() } else { crate::params::spatial::spatial7_run() };
    if system.task_rows() < 3 {
        scenario.trajectory.tilt = 0.0;
    }
    RunParams { system, ..scenario }
}

impl<const NT: usize, const NM: usize> CapiModel<6, NT, NM> for spatial::Model<NT, NM> {
    fn scenario_run(system: Self::Params) -> RunParams<Self::Params> {
        spatial_scenario_run(system)
    }

    // The model checks the rest where the mount is taken (`Multibody::check_mount`: the
    // chain's tilt limit, a 2-row task's plane), refusing it with the mount in use kept.
    fn mount_from(pose: SVector<f64, 6>, velocity: SVector<f64, 6>) -> Result<spatial::Mount, Fault> {
        Ok(spatial::Mount { pose, velocity })
    }
}
