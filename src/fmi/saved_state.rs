//! The serialized FMU state: a versioned, checksummed byte blob.
//!
//! Layout (little endian): magic `FBRMSFMU` (8 bytes), format version (u32), GUID length
//! (u32) and GUID bytes, number of payload values (u64), the payload as `f64` bit
//! patterns, and an FNV-1a checksum (u64) of everything before it. A blob from another
//! FMU, another interface version (GUID), a truncated or altered blob is refused.
//!
//! The payload: phase, experiment, every parameter and input through the variable table,
//! then the simulation: its reference and its evolving numbers (`Simulation::export_plain`).
//! Restoring rebuilds the simulation from the saved parameters and overwrites those numbers,
//! so the continuation is bitwise the one of the saved instance.

use nalgebra::Vector2;

use crate::params::FigureEightParams;
use crate::state_io::{PlainSink, PlainSource};
use crate::trajectory::{FigureEight, TaskPoint};

use super::adapter::{build_simulation, Reference};
use super::description::{fnv1a, guid};
use super::instance::{ModelState, Phase};
use super::variables::{variables, Access};

const MAGIC: &[u8; 8] = b"FBRMSFMU";
const VERSION: u32 = 1;
const CHECKSUM_BASIS: u64 = 0xcbf2_9ce4_8422_2325;

fn payload(state: &ModelState) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    out.put_u64(state.phase as u64);
    out.put(state.start_time);
    out.put_bool(state.stop_time.is_some());
    out.put(state.stop_time.unwrap_or(0.0));
    out.put_bool(state.tolerance.is_some());
    out.put(state.tolerance.unwrap_or(0.0));
    out.put_bool(state.terminated);
    for v in variables() {
        match &v.access {
            Access::Parameter { get, .. } => out.put(get(&state.params)),
            Access::Input { get, .. } => out.put(get(&state.inputs)),
            Access::Output(_) => {}
        }
    }
    out.put_bool(state.sim.is_some());
    if let Some(sim) = &state.sim {
        match sim.trajectory() {
            Reference::FigureEight(f) => {
                out.put(0.0);
                out.put_all(f.center.as_slice());
                out.put_all(&[f.params.amplitude_x, f.params.amplitude_y, f.params.period]);
            }
            Reference::External(p) => {
                out.put(1.0);
                for v in [&p.position, &p.velocity, &p.acceleration] {
                    out.put_all(v.as_slice());
                }
            }
        }
        sim.export_plain(&mut out);
    }
    out
}

pub fn serialize(state: &ModelState) -> Vec<u8> {
    let values = payload(state);
    let guid = guid().as_bytes();
    let mut bytes = Vec::with_capacity(8 + 4 + 4 + guid.len() + 8 + 8 * values.len() + 8);
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&VERSION.to_le_bytes());
    bytes.extend_from_slice(&(guid.len() as u32).to_le_bytes());
    bytes.extend_from_slice(guid);
    bytes.extend_from_slice(&(values.len() as u64).to_le_bytes());
    for v in &values {
        bytes.extend_from_slice(&v.to_bits().to_le_bytes());
    }
    let checksum = fnv1a(&bytes, CHECKSUM_BASIS);
    bytes.extend_from_slice(&checksum.to_le_bytes());
    bytes
}

struct Cursor<'a>(&'a [u8]);

impl<'a> Cursor<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], String> {
        if self.0.len() < n {
            return Err(format!("the blob is truncated (ends inside the {what})"));
        }
        let (head, rest) = self.0.split_at(n);
        self.0 = rest;
        Ok(head)
    }

    fn u32(&mut self, what: &str) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.take(4, what)?.try_into().expect("4 bytes")))
    }

    fn u64(&mut self, what: &str) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8, what)?.try_into().expect("8 bytes")))
    }
}

/// Checks the frame and returns the payload values.
fn unframe(bytes: &[u8]) -> Result<Vec<f64>, String> {
    let mut c = Cursor(bytes);
    if c.take(8, "magic number")? != MAGIC {
        return Err("not an FBRMS FMU state (wrong magic number)".into());
    }
    let version = c.u32("version")?;
    if version != VERSION {
        return Err(format!("state format version {version}, this binary reads version {VERSION}"));
    }
    let guid_len = c.u32("GUID length")? as usize;
    let saved_guid = c.take(guid_len, "GUID")?;
    if saved_guid != guid().as_bytes() {
        return Err(format!("saved by an FMU with GUID {}, this one is {}", String::from_utf8_lossy(saved_guid), guid()));
    }
    let count = c.u64("payload length")?;
    let body = usize::try_from(count).ok().and_then(|n| n.checked_mul(8)).ok_or("the payload length is absurd")?;
    if c.0.len() != body + 8 {
        return Err(format!("the blob holds {} bytes after its header, its header announces {}", c.0.len(), body + 8));
    }
    let payload = c.take(body, "payload")?;
    let checksum = c.u64("checksum")?;
    if fnv1a(&bytes[..bytes.len() - 8], CHECKSUM_BASIS) != checksum {
        return Err("checksum mismatch: the blob was altered or damaged".into());
    }
    Ok(payload.chunks_exact(8).map(|b| f64::from_bits(u64::from_le_bytes(b.try_into().expect("8 bytes")))).collect())
}

pub fn deserialize(bytes: &[u8]) -> Result<ModelState, String> {
    let values = unframe(bytes)?;
    let mut input = PlainSource::new(&values);
    let e = |e: crate::Error| e.to_string();
    let mut state = ModelState { phase: Phase::from_code(input.take_u64().map_err(e)?).ok_or("unknown phase code")?, ..ModelState::default() };
    if state.phase == Phase::Fatal {
        return Err("the saved instance was in the fatal state".into());
    }
    state.start_time = input.take().map_err(e)?;
    let stop_defined = input.take_bool().map_err(e)?;
    let stop = input.take().map_err(e)?;
    state.stop_time = stop_defined.then_some(stop);
    let tolerance_defined = input.take_bool().map_err(e)?;
    let tolerance = input.take().map_err(e)?;
    state.tolerance = tolerance_defined.then_some(tolerance);
    state.terminated = input.take_bool().map_err(e)?;
    for v in variables() {
        let value = match &v.access {
            Access::Output(_) => continue,
            _ => input.take().map_err(e)?,
        };
        v.check_value(value)?;
        match &v.access {
            Access::Parameter { set, .. } => set(&mut state.params, value),
            Access::Input { set, .. } => set(&mut state.inputs, value),
            Access::Output(_) => unreachable!(),
        }
    }
    if input.take_bool().map_err(e)? {
        let mut sim = build_simulation(&state.params, &state.inputs, state.start_time).map_err(|err| format!("cannot rebuild the saved simulation: {err}"))?;
        let tag = input.take().map_err(e)?;
        let reference = if tag == 0.0 {
            let mut n = [0.0; 5];
            input.take_into(&mut n).map_err(e)?;
            let params = FigureEightParams { amplitude_x: n[2], amplitude_y: n[3], period: n[4] };
            Reference::FigureEight(FigureEight::new(Vector2::new(n[0], n[1]), params).map_err(e)?)
        } else if tag == 1.0 {
            let mut n = [0.0; 6];
            input.take_into(&mut n).map_err(e)?;
            let point = TaskPoint { position: Vector2::new(n[0], n[1]), velocity: Vector2::new(n[2], n[3]), acceleration: Vector2::new(n[4], n[5]) };
            if !point.is_finite() {
                return Err("the saved external reference is not finite".into());
            }
            Reference::External(point)
        } else {
            return Err(format!("unknown reference kind {tag}"));
        };
        if std::mem::discriminant(&reference) != std::mem::discriminant(sim.trajectory()) {
            return Err("the saved reference kind contradicts the saved reference_source".into());
        }
        *sim.trajectory_mut() = reference;
        sim.import_plain(&mut input).map_err(e)?;
        if !sim.state().is_finite() || !sim.time().is_finite() {
            return Err("the saved simulation state is not finite".into());
        }
        state.sim = Some(sim);
    }
    if input.remaining() != 0 {
        return Err(format!("{} values left over after the state was read", input.remaining()));
    }
    Ok(state)
}
