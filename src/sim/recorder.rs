//! Time series of a run at a chosen output interval, and their CSV form.
//!
//! The recorder keeps plain rows in memory while the simulation runs and writes nothing
//! until asked: the step loop stays free of I/O. Its capacity is reserved up front for
//! the planned span, so recording never reallocates; a row past that span is counted as
//! dropped instead of growing the buffer (see [`Recorder::dropped`]). A plan of more than
//! [`MAX_RECORDED_ROWS`] rows is refused when the recorder is made, before the run, instead
//! of reserving gigabytes (or aborting on a failed allocation).

use std::io::{self, Write};

use nalgebra::SVector;

use crate::error::{g, Error, Result};
pub use crate::limits::MAX_RECORDED_ROWS;
use crate::multibody::{Multibody, State};
use crate::sim::trajectory::Trajectory;
use crate::sim::{Simulation, Snapshot};

/// The scenario's output interval, s.
pub const DEFAULT_OUTPUT_INTERVAL: f64 = 0.01;

/// How close below a target time a state may be and still count as reaching it.
fn row_tolerance(interval: f64) -> f64 {
    1e-9 * interval
}

/// The rows a recording of `[start_time, end_time]` every `interval` seconds holds, refused
/// past [`MAX_RECORDED_ROWS`]: what [`Recorder::new`] checks, without reserving anything.
pub fn planned_rows(start_time: f64, end_time: f64, interval: f64) -> Result<usize> {
    if !(interval > 0.0 && interval.is_finite()) {
        return Err(Error::InvalidParameter { name: "output interval".into(), reason: format!("must be positive and finite, got {}", g(interval)) });
    }
    if !(start_time.is_finite() && end_time.is_finite() && end_time >= start_time && (end_time - start_time).is_finite()) {
        return Err(Error::InvalidParameter { name: "recording span".into(), reason: format!("needs finite start <= end, got [{}, {}]", g(start_time), g(end_time)) });
    }
    let rows = ((end_time - start_time + row_tolerance(interval)) / interval).floor() + 1.0;
    if rows > MAX_RECORDED_ROWS as f64 {
        return Err(Error::LimitExceeded {
            what: format!("recorded rows ({} s every {} s; use a longer output interval)", g(end_time - start_time), g(interval)),
            value: rows,
            limit: MAX_RECORDED_ROWS as f64,
        });
    }
    Ok(rows as usize)
}

/// One recorded instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row<const NB: usize, const NT: usize, const NM: usize> {
    /// Simulation time, s.
    pub time: f64,
    pub state: State<NB, NM>,
    /// Tip position `x`, m.
    pub tip: SVector<f64, NT>,
    /// Reference position `x_d`, m.
    pub reference: SVector<f64, NT>,
    /// Base reaction of the arm `F_ext` (N for translations, N m for rotations).
    pub reaction: SVector<f64, NB>,
    /// `E_b`, J.
    pub base_energy: f64,
    /// `integral E_b dt` from the start of the run, J s.
    pub base_energy_integral: f64,
    /// Joint torques, N m.
    pub tau: SVector<f64, NM>,
}

impl<const NB: usize, const NT: usize, const NM: usize> Row<NB, NT, NM> {
    /// Tracking error `x - x_d`, m.
    pub fn error(&self) -> SVector<f64, NT> {
        self.tip - self.reference
    }
}

/// Takes a row at `start + k * interval` for k = 0, 1, ...: the first state at or after
/// each such time. Targets are computed from `k`, never accumulated, so they do not drift.
#[derive(Debug, Clone)]
pub struct Recorder<const NB: usize, const NT: usize, const NM: usize> {
    /// The CSV's column names (see [`csv_header`]).
    header: Vec<String>,
    start_time: f64,
    interval: f64,
    /// `k` of the next target time.
    next_index: u64,
    /// How close below a target a time may be and still count as reaching it (rounding of
    /// `start + n dt` against `start + k interval`).
    tolerance: f64,
    rows: Vec<Row<NB, NT, NM>>,
    dropped: u64,
}

impl<const NB: usize, const NT: usize, const NM: usize> Recorder<NB, NT, NM> {
    /// A recorder for a run of `model` over `[start_time, end_time]`, sampled every
    /// `interval` seconds. Refuses a plan of more than [`MAX_RECORDED_ROWS`] rows (see [`planned_rows`]).
    pub fn new<M: Multibody<NB, NT, NM>>(model: &M, start_time: f64, end_time: f64, interval: f64) -> Result<Self> {
        let rows = planned_rows(start_time, end_time, interval)?;
        Ok(Recorder { header: csv_header(model), start_time, interval, next_index: 0, tolerance: row_tolerance(interval), rows: Vec::with_capacity(rows), dropped: 0 })
    }

    fn target(&self, index: u64) -> f64 {
        self.start_time + index as f64 * self.interval
    }

    /// Offers the simulation's current state; takes a row when a target time is due.
    /// Returns whether a row was taken. Call once before the run (for t = start) and then
    /// after every step.
    pub fn observe<M: Multibody<NB, NT, NM>, T: Trajectory<NT>>(&mut self, sim: &Simulation<M, T, NB, NT, NM>) -> bool {
        if !self.is_due(sim.time()) {
            return false;
        }
        self.take(&sim.snapshot(), sim.base_energy_integral())
    }

    /// Whether a row is due at `time`.
    pub fn is_due(&self, time: f64) -> bool {
        time >= self.target(self.next_index) - self.tolerance
    }

    /// Offers one snapshot with the energy integral up to its time (for callers that drive
    /// the simulation themselves); takes a row when due.
    pub fn record<Mt>(&mut self, snapshot: &Snapshot<'_, Mt, NB, NT, NM>, base_energy_integral: f64) -> bool {
        if !self.is_due(snapshot.time) {
            return false;
        }
        self.take(snapshot, base_energy_integral)
    }

    fn take<Mt>(&mut self, s: &Snapshot<'_, Mt, NB, NT, NM>, base_energy_integral: f64) -> bool {
        // A step longer than the interval passes several targets at once: skip to the
        // first target after this time.
        let passed = ((s.time - self.start_time + self.tolerance) / self.interval).floor();
        self.next_index = (passed.max(0.0) as u64 + 1).max(self.next_index + 1);
        if self.rows.len() == self.rows.capacity() {
            self.dropped += 1;
            return false;
        }
        self.rows.push(Row {
            time: s.time,
            state: *s.state,
            tip: s.control.tip,
            reference: s.reference.position,
            reaction: s.reaction,
            base_energy: s.control.base_energy,
            base_energy_integral,
            tau: s.control.tau,
        });
        true
    }

    pub fn rows(&self) -> &[Row<NB, NT, NM>] {
        &self.rows
    }

    pub fn interval(&self) -> f64 {
        self.interval
    }

    /// Rows reserved for the planned span.
    pub fn capacity(&self) -> usize {
        self.rows.capacity()
    }

    /// Rows that were due after the planned span was full (0 for a run within its span).
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Writes the rows as CSV with a header row (see [`csv_header`]). Pass a buffered writer.
    pub fn write_csv<W: Write>(&self, out: W) -> io::Result<()> {
        write_csv(&self.header, &self.rows, out)
    }
}

/// Column names, with units, in the order [`write_csv`] writes them, for a run of `model`:
/// the base coordinates and joints (`x_b_m`, `th_b_rad`, `q1_rad`), their rates, the tip,
/// reference and error per task row (`tip_x_m`), the base reaction (`F_ext_x_N`), the base
/// energy and its integral, and the torques.
pub fn csv_header<M: Multibody<NB, NT, NM>, const NB: usize, const NT: usize, const NM: usize>(model: &M) -> Vec<String> {
    let unit = |rotation: bool| if rotation { "rad" } else { "m" };
    let base = M::base_axes();
    let task = model.task_axes();
    let mut columns: Vec<String> = vec!["t_s".into()];
    columns.extend(base.iter().map(|a| format!("{}_b_{}", a.name, unit(a.rotation))));
    columns.extend((1..=NM).map(|i| format!("q{i}_rad")));
    columns.extend(base.iter().map(|a| format!("{}d_b_{}_per_s", a.name, unit(a.rotation))));
    columns.extend((1..=NM).map(|i| format!("qd{i}_rad_per_s")));
    for stem in ["tip", "ref", "err"] {
        columns.extend(task.iter().map(|axis| format!("{stem}_{axis}_m")));
    }
    columns.push("err_norm_m".into());
    columns.extend(base.iter().map(|a| a.reaction.to_string()));
    columns.extend(["E_b_J".to_string(), "E_b_integral_Js".into()]);
    columns.extend((1..=NM).map(|i| format!("tau{i}_Nm")));
    columns
}

/// Shortest text that reads back to the same `f64`, in exponent form for tiny or huge
/// magnitudes (plain `Display` spells 1e-11 with eleven zeros).
fn write_number(line: &mut String, v: f64) {
    use std::fmt::Write as _;
    let magnitude = v.abs();
    let written = if v != 0.0 && !(1e-4..1e15).contains(&magnitude) { write!(line, "{v:e}") } else { write!(line, "{v}") };
    written.expect("writing to a String cannot fail");
}

/// Writes `rows` as CSV with a header row. Numbers use the shortest form that reads back
/// to the same `f64`.
pub fn write_csv<const NB: usize, const NT: usize, const NM: usize, W: Write>(header: &[String], rows: &[Row<NB, NT, NM>], mut out: W) -> io::Result<()> {
    writeln!(out, "{}", header.join(","))?;
    let mut line = String::with_capacity(32 * (2 * NB + 4 * NT + 3 * NM + 4));
    for row in rows {
        line.clear();
        let error = row.error();
        let q = &row.state.q;
        let qd = &row.state.qd;
        let fields = std::iter::once(row.time)
            .chain(q.base.iter().copied())
            .chain(q.arm.iter().copied())
            .chain(qd.base.iter().copied())
            .chain(qd.arm.iter().copied())
            .chain(row.tip.iter().copied())
            .chain(row.reference.iter().copied())
            .chain(error.iter().copied())
            .chain(std::iter::once(error.norm()))
            .chain(row.reaction.iter().copied())
            .chain([row.base_energy, row.base_energy_integral])
            .chain(row.tau.iter().copied());
        for (i, v) in fields.enumerate() {
            if i > 0 {
                line.push(',');
            }
            write_number(&mut line, v);
        }
        line.push('\n');
        out.write_all(line.as_bytes())?;
    }
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::multibody::planar::Model;
    use crate::sim::scenario;
    use crate::{Law, RunParams};

    #[test]
    fn rows_land_on_the_first_step_at_or_after_each_multiple_without_drift() {
        // dt = 3 ms does not divide 10 ms: rows fall at 0, 12, 21, 30, 42, ... ms.
        let params = RunParams { duration: 1.0, dt: 0.003, ..RunParams::default() };
        let mut sim = scenario::tracking::<Model<3>, _, _, _>(&params, Law::None, scenario::sim_config(&params)).unwrap();
        let mut rec = Recorder::new(sim.model(), 0.0, 1.0, 0.01).unwrap();
        rec.observe(&sim);
        sim.run_until(1.0, |s| {
            rec.observe(s);
        })
        .unwrap();
        let times: Vec<f64> = rec.rows().iter().map(|r| r.time).collect();
        assert_eq!(times.len(), 101);
        assert_eq!(rec.dropped(), 0);
        for (k, t) in times.iter().enumerate() {
            let target = k as f64 * 0.01;
            assert!(*t >= target - 1e-12 && *t < target + 0.003 - 1e-12, "row {k} at {t}");
            // The run's last step is shortened to land on 1 s.
            let expected = ((target / 0.003 - 1e-9).ceil() * 0.003).min(1.0);
            assert!((t - expected).abs() < 1e-12, "row {k} at {t}, expected {expected}");
        }
    }

    #[test]
    fn capacity_is_reserved_up_front_and_never_grows() {
        let params = RunParams { duration: 2.0, ..RunParams::default() };
        let mut sim = scenario::tracking::<Model<3>, _, _, _>(&params, Law::Mbdf, scenario::sim_config(&params)).unwrap();
        let mut rec = Recorder::new(sim.model(), 0.0, 2.0, 0.01).unwrap();
        let reserved = rec.capacity();
        assert_eq!(reserved, 201);
        rec.observe(&sim);
        sim.run_until(2.0, |s| {
            rec.observe(s);
        })
        .unwrap();
        assert_eq!(rec.rows().len(), 201);
        assert_eq!(rec.capacity(), reserved);
        // Running past the planned span drops rows rather than reallocating.
        sim.run_until(2.05, |s| {
            rec.observe(s);
        })
        .unwrap();
        assert_eq!(rec.capacity(), reserved);
        assert_eq!(rec.dropped(), 5);
    }

    #[test]
    fn rows_carry_the_snapshot_and_the_integral() {
        let params = RunParams { duration: 0.5, ..RunParams::default() };
        let mut sim = scenario::tracking::<Model<3>, _, _, _>(&params, Law::Lqr, scenario::sim_config(&params)).unwrap();
        let mut rec = Recorder::new(sim.model(), 0.0, 0.5, 0.1).unwrap();
        rec.observe(&sim);
        sim.run_until(0.5, |s| {
            rec.observe(s);
        })
        .unwrap();
        let last = rec.rows().last().unwrap();
        let snap = sim.snapshot();
        assert!((last.time - 0.5).abs() < 1e-12);
        assert_eq!(last.state, *snap.state);
        assert_eq!(last.tau, snap.control.tau);
        assert_eq!(last.reaction, snap.reaction);
        assert_eq!(last.base_energy_integral, sim.base_energy_integral());
        assert!(last.base_energy_integral > 0.0);
    }

    #[test]
    fn csv_has_a_header_and_one_line_per_row_with_matching_columns() {
        let params = RunParams { duration: 0.2, ..RunParams::default() };
        let mut sim = scenario::tracking::<Model<3>, _, _, _>(&params, Law::Bedp, scenario::sim_config(&params)).unwrap();
        let mut rec = Recorder::new(sim.model(), 0.0, 0.2, 0.01).unwrap();
        rec.observe(&sim);
        sim.run_until(0.2, |s| {
            rec.observe(s);
        })
        .unwrap();
        let mut bytes = Vec::new();
        rec.write_csv(&mut bytes).unwrap();
        let text = String::from_utf8(bytes).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        let header: Vec<&str> = lines[0].split(',').collect();
        assert_eq!(header.len(), 1 + 6 + 6 + 7 + 3 + 2 + 3);
        assert_eq!(header[0], "t_s");
        assert_eq!(lines.len(), 1 + 21);
        let idx = |name: &str| header.iter().position(|h| *h == name).unwrap();
        for (line, row) in lines[1..].iter().zip(rec.rows()) {
            let values: Vec<f64> = line.split(',').map(|v| v.parse().unwrap()).collect();
            assert_eq!(values.len(), header.len());
            assert_eq!(values[idx("t_s")], row.time);
            assert_eq!(values[idx("q2_rad")], row.state.q.arm[1]);
            assert_eq!(values[idx("E_b_J")], row.base_energy);
            assert_eq!(values[idx("tau3_Nm")], row.tau[2]);
            let e = (values[idx("err_x_m")].powi(2) + values[idx("err_y_m")].powi(2)).sqrt();
            assert!((e - values[idx("err_norm_m")]).abs() <= 1e-15);
        }
    }

    fn model() -> Model<3> {
        Model::new(&crate::SystemParams::default()).unwrap()
    }

    #[test]
    fn bad_intervals_are_refused() {
        assert!(Recorder::new(&model(), 0.0, 1.0, 0.0).is_err());
        assert!(Recorder::new(&model(), 0.0, 1.0, f64::NAN).is_err());
        assert!(Recorder::new(&model(), 1.0, 0.0, 0.01).is_err());
        assert!(Recorder::new(&model(), -1e308, 1e308, 0.01).is_err());
    }

    #[test]
    fn plans_past_the_row_limit_are_refused_before_reserving() {
        // What aborted with "memory allocation failed" before: 1e11 and 1e308 rows.
        for (end, interval) in [(100.0, 1e-9), (1e308, 0.01), (1e9, 0.01)] {
            let e = Recorder::new(&model(), 0.0, end, interval).unwrap_err();
            assert!(matches!(e, Error::LimitExceeded { limit, .. } if limit == MAX_RECORDED_ROWS as f64), "{e:?}");
            let text = e.to_string();
            assert!(text.len() < 200 && text.contains("exceeds the limit of 1e+06"), "{text}");
        }
        // The limit itself is allowed: 1e6 rows.
        let at_limit = Recorder::new(&model(), 0.0, (MAX_RECORDED_ROWS - 1) as f64 * 0.01, 0.01).unwrap();
        assert_eq!(at_limit.capacity(), MAX_RECORDED_ROWS as usize);
    }
}
