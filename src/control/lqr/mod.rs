//! LQR on the base state (paper eqs 30-38): the base reaction is driven to
//! `u* = -W^-1 B^T P x_b`, `P` the Riccati solution for the current `H_b`, kept up to date
//! along the run by [`BaseRegulator`] (proven predictions, warm-started Newton-Kleinman), at
//! the base's size: [`BaseRegulator3`] for the planar base (6 states), [`BaseRegulator6`]
//! for the spatial one (12 states), and two [`BaseRegulator3`] for a spatial base whose
//! `H_b`, `K_b` and `D_b` couple no in-plane coordinate `(x, y, rz)` to an out-of-plane one
//! `(z, rx, ry)` (an arm that moves in its base's plane): the 12-state Riccati equation is
//! then exactly two 6-state ones, solved as the planar base's is.

mod regulator;
pub use regulator::{BaseRegulator, BaseRegulator3, BaseRegulator6, RegulatorSlots3, RegulatorSlots6};

use nalgebra::{SMatrix, SVector};

use super::registry::{Law, LawInfo, PlotStyle};
use super::{require_positive_stiffness, ControllerConfig};
use crate::error::{Error, Result};
use crate::linalg::care::RiccatiStats;
use crate::multibody::Multibody;
use crate::params::GainParams;

pub const INFO: LawInfo = LawInfo {
    name: "lqr",
    code: 3,
    label: "LQR",
    note: None,
    description: "LQR on the base state: drive the base reaction to -W^-1 B^T P x_b (eqs 30-38)",
    style: PlotStyle { rgb: (0, 0, 0), width: 2, dash: None },
    gains: &["lqr_weight"],
    relative_step_cost: 1.3,
};

/// The regulator at the base's size. Stable Rust cannot name `BaseRegulator<NB, 2 NB, ...>`
/// for a generic `NB`, so the two sizes the models have are the two variants, and a base
/// vector or matrix crosses into them by copy ([`resize`]): when `NB` is 3 an
/// `SMatrix<f64, NB, NB>` is a `Matrix3` already, the copy keeps every bit.
#[derive(Debug, Clone)]
enum SizedRegulator {
    Base3(BaseRegulator3),
    Base6(Box<BaseRegulator6>),
    /// A spatial base split into its in-plane ([`IN_PLANE`]) and out-of-plane
    /// ([`OUT_OF_PLANE`]) halves, while `H_b` keeps them decoupled.
    Split(Box<[BaseRegulator3; 2]>),
}

/// A spatial base's in-plane coordinates `(x, y, rz)`, in the planar base's order `(x, y, theta)`.
const IN_PLANE: [usize; 3] = [0, 1, 5];
/// A spatial base's out-of-plane coordinates `(z, rx, ry)`.
const OUT_OF_PLANE: [usize; 3] = [2, 3, 4];
const HALVES: [[usize; 3]; 2] = [IN_PLANE, OUT_OF_PLANE];

/// Whether `m` (a spatial base's `6 x 6`) couples no in-plane coordinate to an out-of-plane
/// one: exactly zero, so that the split regulators solve exactly the 12-state equation.
fn plane_decoupled<const NB: usize>(m: &SMatrix<f64, NB, NB>) -> bool {
    NB == 6 && IN_PLANE.iter().all(|&i| OUT_OF_PLANE.iter().all(|&j| m[(i, j)] == 0.0 && m[(j, i)] == 0.0))
}

/// The `3 x 3` block of a spatial base's `m` on the coordinates `half`.
fn half_block<const NB: usize>(m: &SMatrix<f64, NB, NB>, half: &[usize; 3]) -> nalgebra::Matrix3<f64> {
    nalgebra::Matrix3::from_fn(|r, c| m[(half[r], half[c])])
}

/// The entries `half` of a spatial base's vector `v`.
fn half_vector<const NB: usize>(v: &SVector<f64, NB>, half: &[usize; 3]) -> nalgebra::Vector3<f64> {
    nalgebra::Vector3::from_fn(|r, _| v[half[r]])
}

fn split_regulators(memory: SplitMemory, h_b: &nalgebra::Matrix6<f64>, stiffness: &nalgebra::Matrix6<f64>, damping: &nalgebra::Matrix6<f64>, w: f64, tolerance: f64) -> Result<Box<[BaseRegulator3; 2]>> {
    let SplitMemory { slots: [first, second], pair } = memory;
    let a = BaseRegulator3::new_in(first, &half_block(h_b, &HALVES[0]), &half_block(stiffness, &HALVES[0]), &half_block(damping, &HALVES[0]), w, tolerance)?;
    let b = BaseRegulator3::new_in(second, &half_block(h_b, &HALVES[1]), &half_block(stiffness, &HALVES[1]), &half_block(damping, &HALVES[1]), w, tolerance)?;
    Ok(Box::write(pair, [a, b]))
}

/// What a spatial base's regulators are made in, allocated with the law so that their first
/// (cold) solves, inside a step, allocate nothing: the 12-state regulator's slots and its
/// box, and the split pair's.
#[derive(Debug)]
struct SpatialMemory {
    full: Option<(RegulatorSlots6, Box<std::mem::MaybeUninit<BaseRegulator6>>)>,
    split: Option<SplitMemory>,
}

#[derive(Debug)]
struct SplitMemory {
    slots: [RegulatorSlots3; 2],
    pair: Box<std::mem::MaybeUninit<[BaseRegulator3; 2]>>,
}

impl SpatialMemory {
    fn new() -> Self {
        SpatialMemory {
            full: Some((RegulatorSlots6::new(), Box::new_uninit())),
            split: Some(SplitMemory { slots: [RegulatorSlots3::new(), RegulatorSlots3::new()], pair: Box::new_uninit() }),
        }
    }

    /// The 12-state regulator at these blocks, in the memory kept for it (fresh memory if
    /// it was used: a copy of a law made after its first evaluation has none).
    fn full(&mut self, h_b: &nalgebra::Matrix6<f64>, stiffness: &nalgebra::Matrix6<f64>, damping: &nalgebra::Matrix6<f64>, w: f64, tolerance: f64) -> Result<Box<BaseRegulator6>> {
        let (slots, place) = self.full.take().unwrap_or_else(|| (RegulatorSlots6::new(), Box::new_uninit()));
        // The 12-state regulator never hands back to the split pair.
        self.split = None;
        // The model's H_b: its translational block, the total mass, never moves.
        Ok(Box::write(place, BaseRegulator6::new_in_presuming(slots, h_b, stiffness, damping, w, tolerance)?))
    }

    fn split(&mut self) -> SplitMemory {
        self.split.take().unwrap_or_else(|| SplitMemory { slots: [RegulatorSlots3::new(), RegulatorSlots3::new()], pair: Box::new_uninit() })
    }
}

/// A copy of a law gets memory of its own where the original still has some unused.
impl Clone for SpatialMemory {
    fn clone(&self) -> Self {
        SpatialMemory {
            full: self.full.as_ref().map(|_| (RegulatorSlots6::new(), Box::new_uninit())),
            split: self.split.as_ref().map(|_| SplitMemory { slots: [RegulatorSlots3::new(), RegulatorSlots3::new()], pair: Box::new_uninit() }),
        }
    }
}

/// The split regulators' reaction, assembled on the spatial base.
fn split_reaction<const NB: usize>(regs: &[BaseRegulator3; 2], deflection: &SVector<f64, NB>, deflection_rate: &SVector<f64, NB>) -> SVector<f64, NB> {
    let mut reaction = SVector::<f64, NB>::zeros();
    for (reg, half) in regs.iter().zip(&HALVES) {
        let part = reg.desired_reaction(&half_vector(deflection, half), &half_vector(deflection_rate, half));
        for (r, &i) in half.iter().enumerate() {
            reaction[i] = part[r];
        }
    }
    reaction
}

/// `m` as the same matrix at sizes the compiler cannot see are equal (`R x C` to `R2 x C2`,
/// with `R C = R2 C2`; the callers' branches on the sizes make them so).
fn resize<const R: usize, const C: usize, const R2: usize, const C2: usize>(m: &SMatrix<f64, R, C>) -> SMatrix<f64, R2, C2> {
    SMatrix::from_column_slice(m.as_slice())
}

/// The LQR's weight and its Riccati solution (made at the first evaluation, at its `H_b`),
/// for a base of `NB` coordinates (3 or 6).
#[derive(Debug, Clone)]
pub struct Lqr<const NB: usize> {
    stiffness: SMatrix<f64, NB, NB>,
    damping: SMatrix<f64, NB, NB>,
    /// `W = w I`, 1/(N^2 s).
    weight: f64,
    tolerance: f64,
    regulator: Option<SizedRegulator>,
    /// The planar regulator's slots, allocated with the law so that its first (cold) solve,
    /// inside a step, allocates nothing; taken by that solve.
    planar_slots: Option<RegulatorSlots3>,
    /// The spatial base's, likewise.
    spatial_memory: Option<SpatialMemory>,
}

impl<const NB: usize> Lqr<NB> {
    pub fn new<M: Multibody<NB, NT, NM>, const NT: usize, const NM: usize>(model: &M, gains: &GainParams, config: &ControllerConfig) -> Result<Self> {
        require_positive_stiffness(model, Law::Lqr)?;
        if NB != 3 && NB != 6 {
            return Err(Error::InvalidParameter { name: "law".into(), reason: format!("the LQR law's regulator runs bases of 3 or 6 coordinates, not {NB}") });
        }
        let planar_slots = (NB == 3).then(RegulatorSlots3::new);
        let spatial_memory = (NB == 6).then(SpatialMemory::new);
        Ok(Lqr { stiffness: model.stiffness_matrix(), damping: model.damping_matrix(), weight: gains.lqr_weight, tolerance: config.riccati_tolerance, regulator: None, planar_slots, spatial_memory })
    }

    /// The planar base's regulator (None before the first evaluation or for a spatial base).
    pub fn regulator(&self) -> Option<&BaseRegulator3> {
        match &self.regulator {
            Some(SizedRegulator::Base3(r)) => Some(r),
            _ => None,
        }
    }

    /// The spatial base's regulator (None before the first evaluation or for a planar base).
    pub fn spatial_regulator(&self) -> Option<&BaseRegulator6> {
        match &self.regulator {
            Some(SizedRegulator::Base6(r)) => Some(r),
            _ => None,
        }
    }

    /// The split regulators of a spatial base kept in its plane (in-plane, out-of-plane).
    pub fn split_regulators(&self) -> Option<&[BaseRegulator3; 2]> {
        match &self.regulator {
            Some(SizedRegulator::Split(r)) => Some(r),
            _ => None,
        }
    }

    /// The regulator's bookkeeping (a split base's two regulators' summed, with any cold
    /// solve of the 12-state one that took over).
    pub fn stats(&self) -> Option<RiccatiStats> {
        self.regulator.as_ref().map(|r| match r {
            SizedRegulator::Base3(r) => r.stats,
            SizedRegulator::Base6(r) => r.stats,
            SizedRegulator::Split(r) => r[0].stats + r[1].stats,
        })
    }

    /// The reaction the LQR asks for, after bringing `P` to `h_b`; `h_b`, the deflection and
    /// its rate and the result all in the mount's axes (the inertial ones on the fixed mount).
    pub fn target(&mut self, h_b: &SMatrix<f64, NB, NB>, deflection: &SVector<f64, NB>, deflection_rate: &SVector<f64, NB>) -> Result<SVector<f64, NB>> {
        let (stiffness, damping, w, tolerance) = (&self.stiffness, &self.damping, self.weight, self.tolerance);
        let planar_slots = &mut self.planar_slots;
        // Reached by the spatial base's branches only (a planar law has none and needs none).
        let memory = &mut self.spatial_memory;
        let reaction = match &mut self.regulator {
            Some(SizedRegulator::Base3(reg)) => {
                reg.update(&resize(h_b))?;
                resize(&reg.desired_reaction(&resize(deflection), &resize(deflection_rate)))
            }
            Some(SizedRegulator::Base6(reg)) => {
                reg.update(&resize(h_b))?;
                resize(&reg.desired_reaction(&resize(deflection), &resize(deflection_rate)))
            }
            Some(SizedRegulator::Split(regs)) if plane_decoupled(h_b) => {
                for (reg, half) in regs.iter_mut().zip(&HALVES) {
                    reg.update(&half_block(h_b, half))?;
                }
                split_reaction(regs, deflection, deflection_rate)
            }
            Some(SizedRegulator::Split(regs)) => {
                // The arm has left the base's plane: the 12-state regulator from here on, its
                // first solve cold (once), the halves' counts kept.
                let before = regs[0].stats + regs[1].stats;
                let mut reg = memory.get_or_insert_with(SpatialMemory::new).full(&resize(h_b), &resize(stiffness), &resize(damping), w, tolerance)?;
                reg.stats = reg.stats + before;
                let reaction = resize(&reg.desired_reaction(&resize(deflection), &resize(deflection_rate)));
                self.regulator = Some(SizedRegulator::Base6(reg));
                reaction
            }
            slot @ None if plane_decoupled(h_b) && plane_decoupled(stiffness) && plane_decoupled(damping) => {
                let regs = split_regulators(memory.get_or_insert_with(SpatialMemory::new).split(), &resize(h_b), &resize(stiffness), &resize(damping), w, tolerance)?;
                let reaction = split_reaction(&regs, deflection, deflection_rate);
                *slot = Some(SizedRegulator::Split(regs));
                reaction
            }
            slot @ None => match NB {
                3 => {
                    let slots = planar_slots.take().unwrap_or_default();
                    let reg = BaseRegulator3::new_in(slots, &resize(h_b), &resize(stiffness), &resize(damping), w, tolerance)?;
                    let reaction = resize(&reg.desired_reaction(&resize(deflection), &resize(deflection_rate)));
                    *slot = Some(SizedRegulator::Base3(reg));
                    reaction
                }
                _ => {
                    let reg = memory.get_or_insert_with(SpatialMemory::new).full(&resize(h_b), &resize(stiffness), &resize(damping), w, tolerance)?;
                    let reaction = resize(&reg.desired_reaction(&resize(deflection), &resize(deflection_rate)));
                    *slot = Some(SizedRegulator::Base6(reg));
                    reaction
                }
            },
        };
        Ok(reaction)
    }

    pub fn export_plain(&self, out: &mut impl crate::state_io::PlainSink) {
        out.put_bool(self.regulator.is_some());
        // A spatial base's form: split (both halves follow) or not.
        match &self.regulator {
            Some(SizedRegulator::Base3(reg)) => reg.export_plain(out),
            Some(SizedRegulator::Base6(reg)) => {
                out.put_bool(false);
                reg.export_plain(out)
            }
            Some(SizedRegulator::Split(regs)) => {
                out.put_bool(true);
                regs[0].export_plain(out);
                regs[1].export_plain(out);
            }
            None => {}
        }
    }

    /// Restores what [`Lqr::export_plain`] wrote, into a law made for a base of the same size.
    pub fn import_plain(&mut self, input: &mut crate::state_io::PlainSource) -> Result<()> {
        self.regulator = if input.take_bool()? {
            Some(match NB {
                3 => SizedRegulator::Base3(BaseRegulator3::import_plain(input)?),
                _ if input.take_bool()? => {
                    let in_plane = BaseRegulator3::import_plain(input)?;
                    SizedRegulator::Split(Box::new([in_plane, BaseRegulator3::import_plain(input)?]))
                }
                _ => SizedRegulator::Base6(Box::new(BaseRegulator6::import_plain(input)?)),
            })
        } else {
            None
        };
        Ok(())
    }
}
