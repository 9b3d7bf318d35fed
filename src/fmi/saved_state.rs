//! The serialized FMU state: a versioned, checksummed byte blob.
//!
//! Layout (little endian): magic `FBRMSFMU` (8 bytes), format version (u32), GUID length
//! (u32) and GUID bytes, number of payload values (u64), the payload as `f64` bit
//! patterns, and an FNV-1a checksum (u64) of everything before it. A blob from another
//! FMU, another interface version (GUID), a truncated or altered blob is refused.
//!
//! The payload: phase, experiment, every parameter and input through the instance's
//! variable table, then the running model's evolving numbers (`Running::export_plain`).
//! Restoring rebuilds the model from the saved parameters and inputs and overwrites those
//! numbers, so the continuation is bitwise the one of the saved instance. The GUID names
//! the interface (kind, arm, start values), so a blob of another FMU is refused.

use std::sync::Arc;

use crate::state_io::{PlainSink, PlainSource};

use super::adapter::start;
use super::description::fnv1a;
use super::instance::{ModelState, Phase};
use super::interface::Interface;
use super::variables::Causality;

const MAGIC: &[u8; 8] = b"FBRMSFMU";
/// 2: the LQR regulator saves its expansion and operator (proven predictions) instead of a
/// measured sensitivity; 3: and its residual reference (the tighter proof), without the chord
/// counter; 4: the controller FMU saves no staleness flag (every step samples its inputs);
/// 5: the controller keeps its mount inputs as last taken; 6: the plant and the closed loop
/// save whether they have moved from their start (until then an input places it again).
const VERSION: u32 = 6;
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
    for v in state.interface.variables.iter().filter(|v| !matches!(v.causality, Causality::Output | Causality::Local)) {
        out.put(v.get(&state.params, &state.signals));
    }
    out.put_bool(state.running.is_some());
    if let Some(running) = &state.running {
        running.export_plain(&mut out);
    }
    out
}

pub fn serialize(state: &ModelState) -> Vec<u8> {
    let values = payload(state);
    let guid = state.interface.guid().as_bytes();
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

/// Checks the frame against the interface's GUID and returns the payload values.
fn unframe(interface: &Interface, bytes: &[u8]) -> Result<Vec<f64>, String> {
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
    if saved_guid != interface.guid().as_bytes() {
        return Err(format!("saved by an FMU with GUID {}, this one ({}) is {}", String::from_utf8_lossy(saved_guid), interface.kind.model_identifier(), interface.guid()));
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

/// A state of an instance of `interface` from its serialized form.
pub fn deserialize(interface: &Arc<Interface>, bytes: &[u8]) -> Result<ModelState, String> {
    let values = unframe(interface, bytes)?;
    let mut input = PlainSource::new(&values);
    let e = |e: crate::Error| e.to_string();
    let mut state = ModelState::new(interface.clone());
    state.phase = Phase::from_code(input.take_u64().map_err(e)?).ok_or("unknown phase code")?;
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
    for v in interface.variables.iter().filter(|v| !matches!(v.causality, Causality::Output | Causality::Local)) {
        let value = input.take().map_err(e)?;
        v.check_value(value)?;
        v.set(&mut state.params, &mut state.signals, value);
    }
    if input.take_bool().map_err(e)? {
        let mut running = start(interface.kind, &state.params, &state.signals, state.start_time, state.stop_time).map_err(|err| format!("cannot rebuild the saved simulation: {err}"))?;
        running.import_plain(&mut input).map_err(e)?;
        state.running = Some(running);
    }
    if input.remaining() != 0 {
        return Err(format!("{} values left over after the state was read", input.remaining()));
    }
    Ok(state)
}
