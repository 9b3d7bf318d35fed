//! Where a parameter file's model and sizes become types: every job that runs the model is
//! a [`TypedJob`], handed the typed parameters once by [`dispatch`] (planar arms through
//! `with_arm_links!`, spatial ones through `with_spatial_model!`).

use fbrms::multibody::planar;
use fbrms::params::spatial::{task_rows, SpatialSystemParams};
use fbrms::params::{AnyRunParams, SystemDescription};
use fbrms::{Law, Multibody, RunParams};

use super::CliError;

/// A job over the run of one model type `M` (base coordinates `NB`, task rows `NT`, arm
/// joints `NM`).
pub trait TypedJob {
    type Output;

    fn run<M, const NB: usize, const NT: usize, const NM: usize>(self, params: &RunParams<M::Params>) -> Result<Self::Output, CliError>
    where
        M: Multibody<NB, NT, NM>,
        M::Params: SystemDescription;
}

/// Runs `job` on the model type of `params`.
pub fn dispatch<J: TypedJob>(params: &AnyRunParams, job: J) -> Result<J::Output, CliError> {
    match params {
        AnyRunParams::Planar(p) => fbrms::with_arm_links!(p.system.arm_links(), NM => Ok(job.run::<planar::Model<NM>, 3, 2, NM>(p)))?,
        AnyRunParams::Spatial(p) => fbrms::with_spatial_model!(p.system.task_len(), p.system.arm_joints(), M => Ok(job.run::<M, _, _, _>(p)))?,
    }
}

/// Why COUPLED cannot run on the system of `params`, if it cannot.
///
/// An arm that moves only in its base's x-y plane (joints turning about z, every offset,
/// centre of mass and inertia product in that plane, a task of x and y rows: planar6) on a
/// base whose z, rx and ry springs are undamped and apart from the in-plane ones: by the
/// reflection symmetry through the plane, the null-space motion, which is in-plane, cannot
/// reach the out-of-plane base modes, so COUPLED's Riccati problem is not stabilizable (its
/// solver's sign iteration fails). The controller's model is the one it linearises.
pub fn coupled_unavailable(params: &AnyRunParams) -> Option<&'static str> {
    let AnyRunParams::Spatial(p) = params else { return None };
    let system = p.controller_system.as_ref().unwrap_or(&p.system);
    in_plane_only(system).then_some(
        "its arm moves in the base's x-y plane only, so the null-space motion cannot reach the undamped base modes z, rx and ry: its Riccati problem is not stabilizable",
    )
}

fn in_plane_only(s: &SpatialSystemParams) -> bool {
    // Indices: z of a point; ixz and iyz of an inertia; z, rx, ry among the base coordinates.
    const OUT_OF_PLANE: [usize; 3] = [2, 3, 4];
    const IN_PLANE: [usize; 3] = [0, 1, 5];
    let body_in_plane = |b: &fbrms::params::spatial::SpatialBodyParams| b.com[2] == 0.0 && b.inertia[2] == 0.0 && b.inertia[4] == 0.0;
    let joints_in_plane = s.joints.iter().all(|j| j.axis[0] == 0.0 && j.axis[1] == 0.0 && j.rpy[0] == 0.0 && j.rpy[1] == 0.0 && j.xyz[2] == 0.0 && j.body.as_ref().map_or(true, body_in_plane));
    let task_in_plane = task_rows(&s.task).is_ok_and(|rows| rows.iter().all(|r| *r < 2));
    let (k, d) = (s.stiffness_matrix(), s.damping_matrix());
    let undamped = OUT_OF_PLANE.iter().all(|&i| (0..6).all(|j| d[(i, j)] == 0.0 && d[(j, i)] == 0.0));
    let apart = OUT_OF_PLANE.iter().all(|&i| IN_PLANE.iter().all(|&j| k[(i, j)] == 0.0 && k[(j, i)] == 0.0));
    joints_in_plane && body_in_plane(&s.base) && s.tip_offset[2] == 0.0 && task_in_plane && undamped && apart
}

/// Refuses COUPLED where it cannot run, with the reason.
pub fn check_law(params: &AnyRunParams, law: Law) -> Result<(), CliError> {
    match coupled_unavailable(params) {
        Some(reason) if law == Law::Coupled => Err(CliError(format!("COUPLED cannot run on this system: {reason}"))),
        _ => Ok(()),
    }
}
