//! A task for any arm: the start posture and the figure-eight that `fbrms defaults --urdf`
//! proposes for an arm read from a URDF, on spatial7's base, with spatial7's run for every
//! other setting.
//!
//! **The start posture** is the one of a fixed, deterministic search that keeps the arm
//! farthest from a kinematic singularity: the centre of the joints' boxes and
//! [`POSTURE_CANDIDATES`] points of a Halton sequence inside them (each joint's URDF limits
//! less [`LIMIT_MARGIN`] of its range at either end; a continuous joint's box is
//! `[-pi, pi]`), the base undeflected. A posture's score is the smaller of its distances
//! from the two singularities that stop a run, each relative to spatial7's at its start
//! posture: the task Jacobian `J_m`'s smallest singular value over the arm's reach (the
//! kinematic one) and `H_bm S`'s health relative to `||H_bm||` (the one that stops the
//! reaction laws), so that a posture as far from both as spatial7's scores 1; a candidate
//! whose health is below [`HEALTH_MARGIN`] times the run's `relative_health_floor` is set
//! aside. The best [`REFINED_CANDIDATES`] are refined by a compass search inside the box, and
//! the best of them, rounded to 1e-4 rad, is the posture.
//!
//! **The figure-eight** is spatial7's (its proportions, tilt and period) scaled by the ratio
//! of the arm's reach (the workspace bound of the reach proof) to spatial7's, and shrunk by
//! steps of [`FIGURE_SHRINK`] until the arm can follow it: minimum-norm resolved-rate
//! kinematics along the figure on the rigid base (Newton steps on the tip's position every
//! [`FOLLOW_STEP`] of the period) stays inside the URDF limits with `J_m`'s smallest singular
//! value above [`FOLLOW_SIGMA_FRACTION`] of its start value and `H_bm S`'s health above
//! [`FOLLOW_HEALTH_MARGIN`] times `relative_health_floor`, and the reach proof ([`crate::sim::reach`]) passes over the run.
//! No size down to [`MIN_FIGURE_SCALE`] of the first: an error.
//!
//! **The joint damping** `D_mc` is spatial7's rate per unit of a joint's own inertia: each
//! joint's `H_m` diagonal at the start posture times the median of spatial7's `D_mc,i /
//! H_m,ii` (spatial7's 195 N m s/rad on a 1 kg arm would be a time constant far below the
//! 1 ms step). BEDP's `G` is spatial7's times the ratio of the arm's moving mass to
//! spatial7's (a 20 kg arm asked for the damping reaction of a 600 kg one drives its light
//! wrist without bound: UR5's BEDP reached 15 mm of tracking error and 19 kN m with
//! spatial7's `G`), and `relative_rank_cutoff` is [`URDF_RANK_CUTOFF`]: a wrist joint whose
//! axis carries the tip is a null-space direction that barely reaches the base, and the
//! exact laws spin it (UR5's LQR diverged at 97 s with the cut-off 0, panda's stopped at
//! `H_bm S`'s health floor at 5.4 s). The base, the task gains, the LQR's `W`, COUPLED's
//! weights, the guards and the durations are spatial7's.

use std::path::Path;

use nalgebra::SVector;
use serde_json::Value;

use crate::error::{g, Error, Result};
use crate::linalg::redundancy::{reaction_rank, ArmPseudoInverse, ReactionPseudoInverse};
use crate::multibody::{Coordinates, DataOf, MountFrame, Multibody};
use crate::params::spatial::{spatial7_run, SpatialSystemParams};
use crate::params::urdf::{self, UrdfArm, UrdfArmSource, UrdfLimits};
use crate::params::{AnyRunParams, FigureEightParams, RunParams, Scenario};
use crate::sim::reach::check_reach;
use crate::sim::scenario::start_tip;
use crate::sim::trajectory::{FigureEight, Trajectory};
use crate::sim::SimConfig;

/// The reaction laws drop directions of `H_bm S` below this fraction of the strongest.
pub const URDF_RANK_CUTOFF: f64 = 0.05;

/// Halton points tried in the joints' boxes (besides the boxes' centre).
pub const POSTURE_CANDIDATES: usize = 4096;
/// The best candidates refined by compass search.
pub const REFINED_CANDIDATES: usize = 8;
/// Fraction of a joint's range kept clear of either limit at the start.
pub const LIMIT_MARGIN: f64 = 0.15;
/// A candidate posture's `H_bm S` health must be this many times the run's
/// `relative_health_floor`.
pub const HEALTH_MARGIN: f64 = 2.0;
/// Each smaller figure is this fraction of the one before.
pub const FIGURE_SHRINK: f64 = 0.8;
/// The smallest figure tried, relative to the first.
pub const MIN_FIGURE_SCALE: f64 = 0.05;
/// The follow-through's time step, as a fraction of the figure's period.
pub const FOLLOW_STEP: f64 = 1.0 / 2000.0;
/// Along the follow-through `J_m`'s smallest singular value must stay above this fraction
/// of its start value.
pub const FOLLOW_SIGMA_FRACTION: f64 = 0.5;
/// Along the follow-through `H_bm S`'s relative health must stay above this many times the
/// run's `relative_health_floor`.
pub const FOLLOW_HEALTH_MARGIN: f64 = 1.5;
/// Newton steps on the tip's position per follow-through sample, and the residual they must
/// reach relative to the arm's reach.
const FOLLOW_NEWTON_STEPS: usize = 3;
const FOLLOW_RESIDUAL: f64 = 1e-6;
/// Compass search: first step relative to a joint's box, last step, rad.
const COMPASS_FIRST_STEP: f64 = 0.05;
const COMPASS_LAST_STEP: f64 = 1e-4;
/// The posture is rounded to this, rad.
const POSTURE_ROUNDING: f64 = 1e-4;

/// What [`propose_task`] chose, with the figures that chose it.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmTask {
    /// rad, one per joint.
    pub initial_arm_angles: Vec<f64>,
    pub trajectory: FigureEightParams,
    /// `D_mc`, N m s/rad, one per joint.
    pub joint_damping: Vec<f64>,
    /// `J_m`'s smallest singular value at the start posture, m.
    pub sigma_min: f64,
    /// `H_bm S`'s health relative to `||H_bm||` at the start posture.
    pub relative_health: f64,
    /// The posture's score: its distance from both singularities relative to spatial7's.
    pub score: f64,
    /// The arm's reach (the reach proof's bound), m.
    pub reach: f64,
    /// The figure's size relative to spatial7's figure scaled by reach.
    pub figure_scale: f64,
    /// Postures scored.
    pub postures_scored: usize,
}

impl ArmTask {
    /// One line for the user.
    pub fn summary(&self) -> String {
        format!(
            "start posture: smallest singular value of J_m {} m, H_bm S health {} of ||H_bm|| ({} of spatial7's, the best of {} postures inside the URDF limits); figure-eight {} x {} m (spatial7's scaled by reach {} m, times {}), tilt {} deg, period {} s",
            g(round_to(self.sigma_min, 1e-4)),
            g(round_to(self.relative_health, 1e-6)),
            g(round_to(self.score, 1e-3)),
            self.postures_scored,
            g(2.0 * self.trajectory.amplitude_x),
            g(2.0 * self.trajectory.amplitude_y),
            g(round_to(self.reach, 1e-4)),
            g(round_to(self.figure_scale, 1e-4)),
            g(round_to(self.trajectory.tilt.to_degrees(), 1e-6)),
            g(self.trajectory.period)
        )
    }
}

/// `v` to four significant digits.
fn significant(v: f64) -> f64 {
    format!("{v:.3e}").parse().unwrap_or(v)
}

/// `v` to the decimal digits of `step` (a power of ten), as the shortest decimal prints it.
fn round_to(v: f64, step: f64) -> f64 {
    let digits = (-step.log10()).round().max(0.0) as usize;
    format!("{v:.digits$}").parse().unwrap_or(v)
}

/// The joint boxes the search samples: each joint's URDF limits less the margin, or
/// `[-pi, pi]` for a joint without limits.
fn joint_boxes(limits: &[UrdfLimits], names: &[String]) -> Result<Vec<(f64, f64)>> {
    use std::f64::consts::PI;
    limits
        .iter()
        .zip(names)
        .map(|(l, name)| {
            let (lo, hi) = if l.lower.is_finite() && l.upper.is_finite() { (l.lower, l.upper) } else { (-PI, PI) };
            if !(hi > lo) {
                return Err(Error::InvalidParameter { name: format!("urdf <joint name=\"{name}\">"), reason: format!("its limits [{}, {}] rad leave no range to choose a start posture in", g(lo), g(hi)) });
            }
            let m = LIMIT_MARGIN * (hi - lo);
            Ok((lo + m, hi - m))
        })
        .collect()
}

/// The radical inverse of `i` in `base` (the Halton sequence's coordinate).
fn radical_inverse(mut i: usize, base: usize) -> f64 {
    let (mut value, mut scale) = (0.0, 1.0 / base as f64);
    while i > 0 {
        value += (i % base) as f64 * scale;
        i /= base;
        scale /= base as f64;
    }
    value
}

const HALTON_BASES: [usize; 7] = [2, 3, 5, 7, 11, 13, 17];

/// The kinematic figures of one posture on the undeflected base.
struct Scorer<'a, M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> {
    model: &'a M,
    data: DataOf<M, NB, NT, NM>,
    base: SVector<f64, NB>,
    health_floor: f64,
    /// The arm's reach, m.
    reach: f64,
    /// spatial7's figures at its start posture, `sigma_min` over its reach.
    reference: Figures,
}

/// `J_m`'s smallest singular value (m) and `H_bm S`'s relative health at a posture.
#[derive(Debug, Clone, Copy)]
struct Figures {
    sigma_min: f64,
    relative_health: f64,
}

impl<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize> Scorer<'_, M, NB, NT, NM> {
    fn figures(&mut self, arm: &SVector<f64, NM>) -> Figures {
        self.figures_and_inverse(arm).0
    }

    /// [`Self::figures`] with `J_m`'s pseudo-inverse it was computed from (`None` where `J_m`
    /// has none).
    fn figures_and_inverse(&mut self, arm: &SVector<f64, NM>) -> (Figures, Option<ArmPseudoInverse<NT, NM>>) {
        let q = Coordinates { base: self.base, arm: *arm };
        self.model.compute_kinematics(&mut self.data, &q);
        self.model.compute_mass_matrix(&mut self.data);
        self.model.compute_task_terms(&mut self.data, &Coordinates::zeros());
        let Some(pinv) = ArmPseudoInverse::new(&self.data.j_m, 0.0) else { return (Figures { sigma_min: 0.0, relative_health: 0.0 }, None) };
        let h_bm_s = self.data.h_bm * pinv.projector;
        let reaction = ReactionPseudoInverse::health_only(&h_bm_s, reaction_rank(NB, NT, NM), 0.0);
        let norm = self.data.h_bm.norm();
        let relative_health = if norm > 0.0 { reaction.health / norm } else { 0.0 };
        (Figures { sigma_min: pinv.sigma_min, relative_health }, Some(pinv))
    }

    /// The search's score: the smaller of `J_m`'s smallest singular value over the reach and
    /// `H_bm S`'s relative health, each relative to spatial7's at its start posture (a
    /// posture as far from both singularities as spatial7's scores 1); minus infinity where
    /// `H_bm S` is weaker than [`HEALTH_MARGIN`] times the floor (or a figure is not finite).
    fn score(&mut self, arm: &SVector<f64, NM>) -> f64 {
        let f = self.figures(arm);
        let kinematic = f.sigma_min / self.reach / self.reference.sigma_min;
        let reaction = f.relative_health / self.reference.relative_health;
        if kinematic.is_finite() && reaction.is_finite() && f.relative_health >= HEALTH_MARGIN * self.health_floor {
            kinematic.min(reaction)
        } else {
            f64::NEG_INFINITY
        }
    }
}

/// The start posture, figure-eight and joint damping for the arm of `run` (whose
/// `initial_arm_angles`, `gains.joint_damping` and `trajectory` it replaces), `limits` the
/// URDF's per joint and `names` the joints' names (for messages). See the module's text.
pub fn propose_task<M, const NB: usize, const NT: usize, const NM: usize>(run: &RunParams<SpatialSystemParams>, limits: &[UrdfLimits], names: &[String]) -> Result<ArmTask>
where
    M: Multibody<NB, NT, NM, Params = SpatialSystemParams>,
{
    if limits.len() != NM || names.len() != NM {
        return Err(Error::WrongSize { name: "joint limits".into(), expected: NM, got: limits.len().min(names.len()) });
    }
    let model = M::from_params(&run.system)?;
    let boxes = joint_boxes(limits, names)?;
    let base = M::Mount::FIXED.base_pose(&SVector::zeros());
    let reach = model.workspace().reach;
    let spatial7 = Spatial7Reference::new()?;
    let mut scorer = Scorer { model: &model, data: DataOf::<M, NB, NT, NM>::new(), base, health_floor: run.relative_health_floor, reach, reference: spatial7.figures };
    let at = |u: &dyn Fn(usize) -> f64| SVector::<f64, NM>::from_fn(|i, _| boxes[i].0 + u(i) * (boxes[i].1 - boxes[i].0));

    // Candidates: the centre, then Halton points (index from 1: 0 is the box's corner).
    let mut scored: Vec<(f64, SVector<f64, NM>)> = Vec::with_capacity(POSTURE_CANDIDATES + 1);
    let centre = at(&|_| 0.5);
    scored.push((scorer.score(&centre), centre));
    for k in 1..=POSTURE_CANDIDATES {
        let q = at(&|i| radical_inverse(k, HALTON_BASES[i % HALTON_BASES.len()]));
        scored.push((scorer.score(&q), q));
    }
    let postures_scored = scored.len();
    // Best first; ties (and the order of equals) by index, so the choice is deterministic.
    let mut order: Vec<usize> = (0..scored.len()).collect();
    order.sort_by(|&a, &b| scored[b].0.total_cmp(&scored[a].0).then(a.cmp(&b)));
    let mut best: Option<(f64, SVector<f64, NM>)> = None;
    for &i in order.iter().take(REFINED_CANDIDATES) {
        let (score, q) = scored[i];
        if score == f64::NEG_INFINITY {
            break;
        }
        let refined = compass_search(&mut scorer, &boxes, q, score);
        if best.as_ref().is_none_or(|b| refined.0 > b.0) {
            best = Some(refined);
        }
    }
    let Some((_, q)) = best else {
        let strongest = order.iter().map(|&i| scorer.figures(&scored[i].1).relative_health).fold(0.0, f64::max);
        return Err(Error::InvalidParameter {
            name: "urdf arm".into(),
            reason: format!(
                "no start posture inside the joint limits keeps H_bm S's health above {} times relative_health_floor {} ({} postures tried, the strongest {} of ||H_bm||)",
                g(HEALTH_MARGIN),
                g(scorer.health_floor),
                postures_scored,
                g(strongest)
            ),
        });
    };
    // Rounded into the box (rounding may step just outside it).
    let q = SVector::<f64, NM>::from_fn(|i, _| round_to(q[i], POSTURE_ROUNDING).clamp(boxes[i].0, boxes[i].1));
    let score = scorer.score(&q);
    let start = scorer.figures(&q);
    if !(start.sigma_min > run.kinematic_floor) {
        return Err(Error::InvalidParameter { name: "urdf arm".into(), reason: format!("its best start posture is kinematically singular: smallest singular value of J_m {} m", g(start.sigma_min)) });
    }
    // `figures` left the start posture's H_m in the scorer's data.
    let joint_damping: Vec<f64> = (0..NM).map(|i| round_to(spatial7.damping_rate * scorer.data.h_m[(i, i)], 1e-6)).collect();

    let mut probe = run.clone();
    probe.initial_arm_angles = q.iter().copied().collect();
    probe.gains.joint_damping = joint_damping.clone();
    let centre = start_tip(&probe, &model)?;
    let config = SimConfig { dt: run.dt, ..SimConfig::default() };
    let mut scale = 1.0;
    while scale >= MIN_FIGURE_SCALE {
        let ratio = scale * reach / spatial7.reach;
        let trajectory = FigureEightParams { amplitude_x: round_to(spatial7.figure.amplitude_x * ratio, 1e-4), amplitude_y: round_to(spatial7.figure.amplitude_y * ratio, 1e-4), ..spatial7.figure };
        let figure = FigureEight::new(centre, trajectory)?;
        if trajectory.amplitude_x > 0.0 && follows(&mut scorer, &boxes_of_limits(limits), &figure, q, start.sigma_min, reach) && check_reach(&model, &figure, 0.0, run.duration, config.dt, config.reach_margin).is_ok() {
            return Ok(ArmTask { initial_arm_angles: probe.initial_arm_angles, trajectory, joint_damping, sigma_min: start.sigma_min, relative_health: start.relative_health, score, reach, figure_scale: scale, postures_scored });
        }
        scale *= FIGURE_SHRINK;
    }
    Err(Error::InvalidParameter {
        name: "trajectory".into(),
        reason: format!("no figure-eight down to {} of spatial7's scaled by the arm's reach ({} m) stays inside the workspace from the start posture", g(MIN_FIGURE_SCALE), g(reach)),
    })
}

/// The joints' full URDF ranges (the follow-through may use the margins).
fn boxes_of_limits(limits: &[UrdfLimits]) -> Vec<(f64, f64)> {
    limits.iter().map(|l| (l.lower, l.upper)).collect()
}

/// Compass search for a higher score inside the boxes, from `q` of score `score`.
fn compass_search<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(scorer: &mut Scorer<'_, M, NB, NT, NM>, boxes: &[(f64, f64)], mut q: SVector<f64, NM>, mut score: f64) -> (f64, SVector<f64, NM>) {
    let widest = boxes.iter().map(|(lo, hi)| hi - lo).fold(0.0, f64::max);
    let mut step = COMPASS_FIRST_STEP * widest;
    while step >= COMPASS_LAST_STEP {
        let mut improved = false;
        for i in 0..NM {
            for sign in [1.0, -1.0] {
                let mut trial = q;
                trial[i] = (q[i] + sign * step).clamp(boxes[i].0, boxes[i].1);
                let s = scorer.score(&trial);
                if s > score {
                    (q, score, improved) = (trial, s, true);
                }
            }
        }
        if !improved {
            step *= 0.5;
        }
    }
    (score, q)
}

/// Whether minimum-norm resolved-rate kinematics follows `figure` from `q` on the rigid
/// base, inside the joint limits and away from singularities (see the module's text).
fn follows<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(scorer: &mut Scorer<'_, M, NB, NT, NM>, limits: &[(f64, f64)], figure: &FigureEight<NT>, mut q: SVector<f64, NM>, start_sigma: f64, reach: f64) -> bool {
    let period = figure.params.period;
    let steps = (1.0 / FOLLOW_STEP).round() as usize;
    for k in 1..=steps {
        let target = figure.sample(period * k as f64 / steps as f64).position;
        for _ in 0..FOLLOW_NEWTON_STEPS {
            let (f, pinv) = scorer.figures_and_inverse(&q);
            if !(f.sigma_min > FOLLOW_SIGMA_FRACTION * start_sigma && f.relative_health > FOLLOW_HEALTH_MARGIN * scorer.health_floor) {
                return false;
            }
            let Some(pinv) = pinv else { return false };
            q += pinv.pinv * (target - scorer.data.tip);
        }
        let q_full = Coordinates { base: scorer.base, arm: q };
        scorer.model.compute_kinematics(&mut scorer.data, &q_full);
        let residual = (target - scorer.data.tip).norm();
        if !(residual <= FOLLOW_RESIDUAL * reach) || (0..NM).any(|i| !(q[i] >= limits[i].0 && q[i] <= limits[i].1)) {
            return false;
        }
    }
    true
}

/// What an arm's task is scaled against: spatial7 at its start posture, its model built once.
struct Spatial7Reference {
    /// Its figures, `sigma_min` over its reach.
    figures: Figures,
    /// `D_mc,i / H_m,ii`, the median over its joints, 1/s.
    damping_rate: f64,
    /// Its figure-eight.
    figure: FigureEightParams,
    /// Its arm's reach, m.
    reach: f64,
}

impl Spatial7Reference {
    fn new() -> Result<Self> {
        let run = spatial7_run();
        let model = crate::multibody::spatial::Model::<3, 7>::from_params(&run.system)?;
        let reach = model.workspace().reach;
        let mut scorer = Scorer { model: &model, data: DataOf::<crate::multibody::spatial::Model<3, 7>, 6, 3, 7>::new(), base: SVector::zeros(), health_floor: run.relative_health_floor, reach, reference: Figures { sigma_min: 1.0, relative_health: 1.0 } };
        let f = scorer.figures(&SVector::from_column_slice(&run.initial_arm_angles));
        // `figures` left the start posture's H_m in the scorer's data.
        let mut rates: Vec<f64> = (0..7).map(|i| run.gains.joint_damping[i] / scorer.data.h_m[(i, i)]).collect();
        rates.sort_by(f64::total_cmp);
        Ok(Spatial7Reference { figures: Figures { sigma_min: f.sigma_min / reach, relative_health: f.relative_health }, damping_rate: rates[rates.len() / 2], figure: run.trajectory, reach })
    }
}

/// A run for an arm read from a URDF: the complete parameter file (the arm kept as its
/// `system.arm` source, so the file names the URDF), the parameters it loads to, the URDF's
/// report (one line per joint locked or merged) and the proposal.
#[derive(Debug, Clone)]
pub struct UrdfRun {
    pub file: Value,
    pub params: AnyRunParams,
    pub report: Vec<String>,
    pub task: ArmTask,
}

/// The run of the arm `source` names (its URDF found relative to `folder`) on spatial7's
/// base, with the start posture, figure-eight and joint damping [`propose_task`] chooses and
/// spatial7's other settings; `overrides` (a spatial parameter file's JSON that names no
/// arm) laid over it. The file is checked by loading it as `fbrms simulate --params` would
/// (reach proof included).
pub fn urdf_run(source: &UrdfArmSource, folder: &Path, overrides: Option<&Value>) -> Result<UrdfRun> {
    let arm: UrdfArm = urdf::load_arm(source, folder)?;
    let source_json = serde_json::to_value(source).expect("plain data always serializes");
    // spatial7's run with the arm in place of its own: the file, then its parameters.
    let mut file = serde_json::to_value(spatial7_run()).expect("plain data always serializes");
    let system = file["system"].as_object_mut().expect("a run's system is an object");
    system.remove("joints");
    system.remove("tip_offset");
    system.insert("arm".into(), source_json);
    if let Some(over) = overrides {
        crate::params::lay_over(&mut file, over.clone());
    }
    let loaded = |file: &Value| -> Result<(AnyRunParams, Vec<String>)> {
        let (_, params, report) = AnyRunParams::load_in(Some(&file.to_string()), Some(Scenario::Spatial7), folder)?;
        Ok((params, report))
    };
    // The sizes first: spatial7's per-joint entries replaced by placeholders of the arm's.
    let n = arm.joints.len();
    let mut sized = file.clone();
    sized["initial_arm_angles"] = serde_json::to_value(vec![0.0; n]).expect("numbers serialize");
    sized["gains"]["joint_damping"] = serde_json::to_value(vec![0.0; n]).expect("numbers serialize");
    let (AnyRunParams::Spatial(sized_params), _) = loaded(&sized)? else { unreachable!("a spatial7 file loads as spatial") };
    let task = crate::with_spatial_model!(sized_params.system.task_len(), n, M => propose_task::<M, 6, _, _>(&sized_params, &arm.limits, &arm.joint_names))?;
    let given = |key: &str| overrides.is_some_and(|o| o.get(key).is_some());
    if !given("initial_arm_angles") {
        file["initial_arm_angles"] = serde_json::to_value(&task.initial_arm_angles).expect("numbers serialize");
    }
    if overrides.is_none_or(|o| o.get("gains").and_then(|g| g.get("joint_damping")).is_none()) {
        file["gains"]["joint_damping"] = serde_json::to_value(&task.joint_damping).expect("numbers serialize");
    }
    // BEDP's G for the arm's mass, and the weak directions of H_bm S dropped (see the
    // module's text).
    let moved = |system: &SpatialSystemParams| system.joints.iter().filter_map(|j| j.body.map(|b| b.mass)).sum::<f64>();
    let mass_ratio = moved(&sized_params.system) / moved(&spatial7_run().system);
    let given_gain = |key: &str| overrides.is_some_and(|o| o.get("gains").and_then(|g| g.get(key)).is_some());
    if !given_gain("energy_gain") {
        file["gains"]["energy_gain"] = serde_json::to_value(sized_params.gains.energy_gain.iter().map(|v| significant(v * mass_ratio)).collect::<Vec<_>>()).expect("numbers serialize");
    }
    if !given("relative_rank_cutoff") {
        file["relative_rank_cutoff"] = URDF_RANK_CUTOFF.into();
    }
    let mut trajectory = serde_json::to_value(task.trajectory).expect("numbers serialize");
    if let Some(given) = overrides.and_then(|o| o.get("trajectory")) {
        crate::params::lay_over(&mut trajectory, given.clone());
    }
    file["trajectory"] = trajectory;
    let (params, report) = loaded(&file)?;
    if let AnyRunParams::Spatial(p) = &params {
        crate::with_spatial_model!(p.system.task_len(), n, M => check_file_reach::<M, 6, _, _>(p))?;
    }
    Ok(UrdfRun { file, params, report, task })
}

/// The reach proof of a tracking run over its duration, as the run will do it.
fn check_file_reach<M, const NB: usize, const NT: usize, const NM: usize>(params: &RunParams<SpatialSystemParams>) -> Result<()>
where
    M: Multibody<NB, NT, NM, Params = SpatialSystemParams>,
{
    let model = M::from_params(params.controller_system.as_ref().unwrap_or(&params.system))?;
    let figure = FigureEight::new(start_tip(params, &model)?, params.trajectory)?;
    let config = crate::sim::scenario::sim_config(params);
    check_reach(&model, &figure, 0.0, params.duration, config.dt, config.reach_margin)
}
