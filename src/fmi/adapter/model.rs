//! What the FMU layer needs of a model type beyond the seam ([`Multibody`]): its run
//! parameters out of the FMU's [`AnyRunParams`], and its mount to and from the port's flat
//! numbers. One implementation per dimension; the adapters are written once over it.

use nalgebra::{Vector3, Vector6};

use crate::error::{Error, Result};
use crate::multibody::{planar, spatial, Multibody};
use crate::params::{AnyRunParams, RunParams};

use super::super::signals::{flat, FlatMount};

/// A model the FMUs serve.
pub trait FmuModel<const NB: usize, const NT: usize, const NM: usize>: Multibody<NB, NT, NM, Params: crate::params::SystemDescription> {
    /// The run parameters of this model's dimension (the FMU was built for one, so the other
    /// is refused rather than misread).
    fn run_params(run: AnyRunParams) -> Result<RunParams<Self::Params>>;
    /// The mount the port's numbers describe, checked.
    fn mount_from(flat: &FlatMount) -> Result<Self::Mount>;
    /// The port's numbers of a mount.
    fn mount_to(mount: &Self::Mount) -> FlatMount;
}

/// The port's numbers of a planar mount (also the planar station's outputs).
pub fn planar_mount_flat(mount: &planar::Mount) -> FlatMount {
    FlatMount { pose: flat(&mount.pose), velocity: flat(&mount.velocity) }
}

fn wrong_model(expected: &str) -> Error {
    Error::InvalidParameter { name: "model".into(), reason: format!("the FMU's model is {expected}, its parameters describe another") }
}

impl<const NM: usize> FmuModel<3, 2, NM> for planar::Model<NM> {
    fn run_params(run: AnyRunParams) -> Result<RunParams<Self::Params>> {
        match run {
            AnyRunParams::Planar(run) => Ok(run),
            AnyRunParams::Spatial(_) => Err(wrong_model("planar")),
        }
    }

    fn mount_from(flat: &FlatMount) -> Result<planar::Mount> {
        let mount = planar::Mount { pose: Vector3::from_column_slice(&flat.pose[..3]), velocity: Vector3::from_column_slice(&flat.velocity[..3]) };
        if !mount.is_finite() {
            return Err(Error::NonFinite { name: "mount".into() });
        }
        Ok(mount)
    }

    fn mount_to(mount: &planar::Mount) -> FlatMount {
        planar_mount_flat(mount)
    }
}

impl<const NT: usize, const NM: usize> FmuModel<6, NT, NM> for spatial::Model<NT, NM> {
    fn run_params(run: AnyRunParams) -> Result<RunParams<Self::Params>> {
        match run {
            AnyRunParams::Spatial(run) => Ok(run),
            AnyRunParams::Planar(_) => Err(wrong_model("spatial")),
        }
    }

    fn mount_from(flat: &FlatMount) -> Result<spatial::Mount> {
        let mount = spatial::Mount { pose: Vector6::from_column_slice(&flat.pose), velocity: Vector6::from_column_slice(&flat.velocity) };
        if !mount.is_finite() {
            return Err(Error::NonFinite { name: "mount".into() });
        }
        // The rest (the chain's tilt limit, a task's plane) is the model's check where the
        // mount is taken (`Multibody::check_mount`).
        Ok(mount)
    }

    fn mount_to(mount: &spatial::Mount) -> FlatMount {
        FlatMount { pose: flat(&mount.pose), velocity: flat(&mount.velocity) }
    }
}

/// The sizes of a spatial model type, as constants (for the FMU's one dispatch).
pub trait SpatialSizes {
    const NT: usize;
    const NM: usize;
}

impl<const NT: usize, const NM: usize> SpatialSizes for spatial::Model<NT, NM> {
    const NT: usize = NT;
    const NM: usize = NM;
}
