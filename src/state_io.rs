//! Flat `f64` export and import of a run's evolving numbers, so that an adapter (the FMU's
//! serialized state) can save a simulation and restore it bitwise in another instance or
//! process without the core knowing the adapter's format. Counters travel as the bit
//! patterns of their `u64` and flags as 0/1, so nothing is rounded on the way.

use crate::error::{Error, Result};

/// Where exported numbers go.
pub trait PlainSink {
    fn put(&mut self, value: f64);
    fn put_all(&mut self, values: &[f64]) {
        for v in values {
            self.put(*v);
        }
    }
    fn put_u64(&mut self, value: u64) {
        self.put(f64::from_bits(value));
    }
    fn put_bool(&mut self, value: bool) {
        self.put(if value { 1.0 } else { 0.0 });
    }
}

impl PlainSink for Vec<f64> {
    fn put(&mut self, value: f64) {
        self.push(value);
    }
}

/// Reads back what a [`PlainSink`] received, refusing to run past the end.
#[derive(Debug, Clone)]
pub struct PlainSource<'a> {
    values: &'a [f64],
}

impl<'a> PlainSource<'a> {
    pub fn new(values: &'a [f64]) -> Self {
        PlainSource { values }
    }

    fn truncated() -> Error {
        Error::InvalidParameter { name: "saved state".into(), reason: "ends before all numbers were read (truncated or foreign)".into() }
    }

    pub fn take(&mut self) -> Result<f64> {
        let (first, rest) = self.values.split_first().ok_or_else(Self::truncated)?;
        self.values = rest;
        Ok(*first)
    }

    pub fn take_into(&mut self, out: &mut [f64]) -> Result<()> {
        if self.values.len() < out.len() {
            return Err(Self::truncated());
        }
        let (head, rest) = self.values.split_at(out.len());
        out.copy_from_slice(head);
        self.values = rest;
        Ok(())
    }

    pub fn take_u64(&mut self) -> Result<u64> {
        Ok(self.take()?.to_bits())
    }

    pub fn take_bool(&mut self) -> Result<bool> {
        let v = self.take()?;
        if v == 1.0 {
            Ok(true)
        } else if v == 0.0 {
            Ok(false)
        } else {
            Err(Error::InvalidParameter { name: "saved state".into(), reason: format!("a flag holds {v}, not 0 or 1") })
        }
    }

    pub fn remaining(&self) -> usize {
        self.values.len()
    }
}
