//! The spatial model's mount: the ground. Its base coordinates are the joints of the
//! `PX PY PZ RX RY RZ` chain from the world origin, so the deflection is `q_b` itself and
//! the springs' axes are the inertial ones. (A moving 6-DoF mount needs its own frame
//! conventions and the station's port; it is a type of its own when it comes, and the
//! laws, the plant and the closed loop take it through the same traits.)

use nalgebra::{Matrix6, SVector, Vector6};

use super::N_B;
use crate::error::Result;
use crate::multibody::{MountFrame, State, TaskFrame};
use crate::state_io::{PlainSink, PlainSource};

/// The fixed ground the spatial base's springs hold on to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Ground;

impl MountFrame<N_B> for Ground {
    const FIXED: Ground = Ground;

    fn is_finite(&self) -> bool {
        true
    }

    #[inline]
    fn moved(&self, _dt: f64) -> Ground {
        Ground
    }

    #[inline]
    fn velocity(&self) -> Vector6<f64> {
        Vector6::zeros()
    }

    #[inline]
    fn deflection<const NM: usize>(&self, state: &State<N_B, NM>) -> (Vector6<f64>, Vector6<f64>) {
        (state.q.base, state.qd.base)
    }

    #[inline]
    fn inertial_deflection<const NM: usize>(&self, state: &State<N_B, NM>) -> (Vector6<f64>, Vector6<f64>) {
        (state.q.base, state.qd.base)
    }

    #[inline]
    fn to_inertial(&self, v: &Vector6<f64>) -> Vector6<f64> {
        *v
    }

    #[inline]
    fn matrix_to_mount_axes(&self, m: &Matrix6<f64>) -> Matrix6<f64> {
        *m
    }

    fn base_pose(&self, deflection: &Vector6<f64>) -> Vector6<f64> {
        *deflection
    }

    fn export_plain(&self, _out: &mut impl PlainSink) {}

    fn import_plain(_input: &mut PlainSource) -> Result<Ground> {
        Ok(Ground)
    }
}

impl<const NT: usize> TaskFrame<NT> for Ground {
    #[inline]
    fn point_to_inertial(&self, p: &SVector<f64, NT>, v: &SVector<f64, NT>, a: &SVector<f64, NT>) -> (SVector<f64, NT>, SVector<f64, NT>, SVector<f64, NT>) {
        (*p, *v, *a)
    }

    fn point_to_mount(&self, p: &SVector<f64, NT>) -> SVector<f64, NT> {
        *p
    }
}
