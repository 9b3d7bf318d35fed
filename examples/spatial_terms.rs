//! The spatial model's terms at given states, as JSON: what other tools compare with
//! (tests/python/test_spatial_pinocchio.py checks them against Pinocchio).
//!
//! ```text
//! cargo run --release --example spatial_terms < input.json > terms.json
//! cargo run --release --example spatial_terms -- --print spatial7   # a scenario's system
//! ```
//!
//! Input: `{"system": <SpatialSystemParams>, "states": [{"q": [...], "qd": [...],
//! "tau": [...], "f_base": [...]}]}` (`tau` and `f_base` may be left out: zeros). Output:
//! `{"n_t": NT, "n_m": NM, "terms": [...]}`, per state the tip, tip velocity, `H` (rows),
//! `C`, `J` (rows), `Jdot qd`, the accelerations of forward dynamics (springs, dampers,
//! `tau` and `f_base` applied) and the total energy. Arms of 2..=7 joints, tasks of 2 or 3 rows.

use std::io::Read;

use fbrms::multibody::spatial::{self, compute_all_terms, forward_dynamics, total_energy, Coordinates, Data, Ground, Model, SpatialSystemParams, State, N_B};
use fbrms::{Error, Result};
use nalgebra::{SVector, Vector6};
use serde::Deserialize;
use serde_json::{json, Value};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Input {
    system: SpatialSystemParams,
    states: Vec<StateInput>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StateInput {
    q: Vec<f64>,
    qd: Vec<f64>,
    #[serde(default)]
    tau: Option<Vec<f64>>,
    #[serde(default)]
    f_base: Option<Vec<f64>>,
}

fn sized(name: &str, values: &[f64], expected: usize) -> Result<()> {
    if values.len() == expected {
        Ok(())
    } else {
        Err(Error::WrongSize { name: name.into(), expected, got: values.len() })
    }
}

fn terms<const NT: usize, const NM: usize>(input: &Input) -> Result<Value> {
    let model = Model::<NT, NM>::new(&input.system)?;
    let n = N_B + NM;
    let mut data = Data::<NT, NM>::new();
    let mut out = Vec::with_capacity(input.states.len());
    for (i, s) in input.states.iter().enumerate() {
        let zeros_m = vec![0.0; NM];
        let zeros_b = vec![0.0; N_B];
        let tau = s.tau.as_deref().unwrap_or(&zeros_m);
        let f_base = s.f_base.as_deref().unwrap_or(&zeros_b);
        sized(&format!("states[{i}].q"), &s.q, n)?;
        sized(&format!("states[{i}].qd"), &s.qd, n)?;
        sized(&format!("states[{i}].tau"), tau, NM)?;
        sized(&format!("states[{i}].f_base"), f_base, N_B)?;
        let state = State { q: Coordinates::from_slice(&s.q), qd: Coordinates::from_slice(&s.qd) };
        let qdd = forward_dynamics(&model, &mut data, &state, &SVector::from_column_slice(tau), &Vector6::from_column_slice(f_base), &Ground)?;
        compute_all_terms(&model, &mut data, &state);
        let h: Vec<Vec<f64>> = (0..n).map(|r| (0..n).map(|c| data.mass_matrix_entry(r, c)).collect()).collect();
        let j: Vec<Vec<f64>> = (0..NT).map(|r| (0..N_B).map(|c| data.j_b[(r, c)]).chain((0..NM).map(|c| data.j_m[(r, c)])).collect()).collect();
        let mut qdd_all = vec![0.0; n];
        qdd.write_to(&mut qdd_all);
        out.push(json!({
            "tip": data.tip.as_slice(),
            "tip_position": data.kinematics.tip_position.as_slice(),
            "tip_velocity": data.tip_velocity.as_slice(),
            "h": h,
            "c": data.c_b.iter().chain(data.c_m.iter()).collect::<Vec<_>>(),
            "j": j,
            "jdot_qd": data.jdot_qd.as_slice(),
            "qdd": qdd_all,
            "energy": total_energy(&model, &data, &state, &Ground),
        }));
    }
    Ok(json!({"n_t": NT, "n_m": NM, "terms": out}))
}

/// Runs `terms` with `NT` and `NM` set to the system's sizes.
macro_rules! dispatch {
    ($input:expr, $nt:expr, $nm:expr; $($t:literal),*; $($m:literal),*) => {
        dispatch!(@rows $input, $nt, $nm; [$($t),*]; [$($m),*])
    };
    (@rows $input:expr, $nt:expr, $nm:expr; [$($t:literal),*]; $ms:tt) => {
        match $nt {
            $($t => dispatch!(@joints $input, $t, $nm; $ms),)*
            other => Err(Error::InvalidParameter { name: "task".into(), reason: format!("tasks of {other} rows are not supported here (2 or 3)") }),
        }
    };
    (@joints $input:expr, $t:literal, $nm:expr; [$($m:literal),*]) => {
        match $nm {
            $($m => terms::<$t, $m>($input),)*
            other => Err(Error::InvalidParameter { name: "joints".into(), reason: format!("arms of {other} joints are not supported here (2..=7)") }),
        }
    };
}

fn run() -> Result<String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let [flag, name] = &args[..] {
        if flag == "--print" {
            let system = match name.as_str() {
                "spatial7" => spatial::spatial7(),
                "planar6" => spatial::planar6(),
                other => return Err(Error::InvalidParameter { name: "--print".into(), reason: format!("unknown system {other:?} (spatial7 or planar6)") }),
            };
            return Ok(serde_json::to_string_pretty(&system)?);
        }
    }
    if !args.is_empty() {
        return Err(Error::InvalidParameter { name: "arguments".into(), reason: "none (input on stdin) or --print spatial7|planar6".into() });
    }
    let mut text = String::new();
    std::io::stdin().read_to_string(&mut text)?;
    let input: Input = serde_json::from_str(&text)?;
    input.system.validate()?;
    let out = dispatch!(&input, input.system.task_len(), input.system.arm_joints(); 2, 3; 2, 3, 4, 5, 6, 7)?;
    Ok(serde_json::to_string(&out)?)
}

fn main() {
    match run() {
        Ok(text) => println!("{text}"),
        Err(e) => {
            eprintln!("spatial_terms: {e}");
            std::process::exit(1);
        }
    }
}
