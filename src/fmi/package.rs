//! Packaging of the FMUs, one per kind, all for the arm (and the station) of one set of run
//! parameters: `modelDescription.xml`, the one cdylib copied as
//! `binaries/linux64/<modelIdentifier>.so`, `resources/fbrms.json` (the kind, the parameters
//! and the start law, which `fmi2Instantiate` reads) and `documentation/index.html`, all
//! generated from the kind's interface.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::control::Law;
use crate::error::{Error, Result};
use crate::params::{AnyRunParams, ModelKind};

use super::interface::Interface;
use super::kind::Kind;
use super::resources::{ResourceFile, RESOURCE_FILE};
use super::variables::{Causality, VarType};

/// File name cargo gives the crate's cdylib.
pub const CDYLIB_NAME: &str = "libfbrms.so";

/// Marks the sources a binary was built from (hash set by build.rs).
pub const SOURCE_MARK: &str = concat!("fbrms-source-mark:", env!("FBRMS_SOURCE_HASH"), ";");

const fn mark_bytes<const N: usize>(text: &str) -> [u8; N] {
    let bytes = text.as_bytes();
    let mut out = [0u8; N];
    let mut i = 0;
    while i < N {
        out[i] = bytes[i];
        i += 1;
    }
    out
}

/// The same mark as bytes in the cdylib: exported, so that the linker keeps it.
#[doc(hidden)]
#[no_mangle]
pub static fbrms_source_mark: [u8; SOURCE_MARK.len()] = mark_bytes(SOURCE_MARK);

/// Whether `binary` (a shared library's bytes) was built from the same sources as this program.
pub fn is_from_these_sources(binary: &[u8]) -> bool {
    let mark = SOURCE_MARK.as_bytes();
    binary.windows(mark.len()).any(|w| w == mark)
}

/// The crate's cdylib built from the same sources as the running executable: next to it,
/// in its `deps/` (where `cargo test` leaves the fresh one while the copy next to the program
/// may be an older build's) or one directory up (where cargo puts it for examples, tests and
/// benches). A copy from other sources is passed over; when every copy found is, that is the error.
pub fn find_library() -> Result<PathBuf> {
    let exe = std::env::current_exe()?;
    let here = exe.parent().ok_or_else(|| Error::Io(format!("{} has no parent directory", exe.display())))?;
    let candidates = [here.join(CDYLIB_NAME), here.join("deps").join(CDYLIB_NAME), here.parent().map(|p| p.join(CDYLIB_NAME)).unwrap_or_default()];
    let mut stale = None;
    for library in candidates.iter().filter(|p| p.is_file()) {
        let binary = std::fs::read(library).map_err(|e| Error::Io(format!("reading {}: {e}", library.display())))?;
        if is_from_these_sources(&binary) {
            return Ok(library.clone());
        }
        stale.get_or_insert(library);
    }
    Err(Error::Io(match stale {
        Some(library) => format!(
            "{} was built from other sources than this program (cargo run rebuilds the program, not the library); run `cargo build --release` first",
            library.display()
        ),
        None => format!("{CDYLIB_NAME} not found next to {} (looked at {:?}); build the library first (cargo build --release)", exe.display(), candidates),
    }))
}

/// What [`build_fmus`] wrote, and the kinds it could not build with why.
#[derive(Debug)]
pub struct Built {
    pub paths: Vec<PathBuf>,
    pub skipped: Vec<(Kind, Error)>,
}

/// Builds every kind's FMU for the arm of `params` into `out_dir` around the crate's cdylib
/// (see [`find_library`]), with `law` (when given) as the start law of the closed loop and
/// the controller. Parameters no kind accepts are an error; a kind that refuses them alone
/// (the closed loop, for a controller with its own model) is skipped.
pub fn build_fmus<R: Clone + Into<AnyRunParams>>(out_dir: &Path, params: &R, law: Option<Law>) -> Result<Built> {
    let params: AnyRunParams = params.clone().into();
    let params = &params;
    let library = find_library()?;
    let mut built = Built { paths: Vec::new(), skipped: Vec::new() };
    for kind in Kind::ALL {
        match Interface::with_law(kind, params, law) {
            Ok(interface) => built.paths.push(build_fmu_from(&library, out_dir, &interface, &ResourceFile::with_law(kind, params.clone(), law))?),
            Err(e) => built.skipped.push((kind, e)),
        }
    }
    if built.paths.is_empty() {
        return Err(built.skipped.swap_remove(0).1);
    }
    Ok(built)
}

/// Builds `out_dir/<modelIdentifier>.fmu` of `interface` (made from `resources`) around the given shared library.
pub fn build_fmu_from(library: &Path, out_dir: &Path, interface: &Interface, resources: &ResourceFile) -> Result<PathBuf> {
    let binary = std::fs::read(library).map_err(|e| Error::Io(format!("reading {}: {e}", library.display())))?;
    std::fs::create_dir_all(out_dir)?;
    let identifier = interface.kind.model_identifier();
    let path = out_dir.join(format!("{identifier}.fmu"));
    let file = std::fs::File::create(&path).map_err(|e| Error::Io(format!("creating {}: {e}", path.display())))?;
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated).unix_permissions(0o644);
    let zip_err = |e: zip::result::ZipError| Error::Io(format!("writing {}: {e}", path.display()));
    let html = documentation(interface);
    let resources = resources.to_json();
    let entries: [(String, &[u8]); 4] = [
        ("modelDescription.xml".into(), interface.model_description_xml().as_bytes()),
        (format!("binaries/linux64/{identifier}.so"), &binary),
        (format!("resources/{RESOURCE_FILE}"), resources.as_bytes()),
        ("documentation/index.html".into(), html.as_bytes()),
    ];
    for (name, bytes) in entries.iter() {
        zip.start_file(name.as_str(), options).map_err(zip_err)?;
        zip.write_all(bytes)?;
    }
    zip.finish().map_err(zip_err)?;
    Ok(path)
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// What the kind is and how it steps, for its documentation page (HTML).
fn kind_text(kind: Kind, model: ModelKind, joints: usize, inputs: &str) -> String {
    let arm = super::kind::arm_phrase(model, joints);
    let (axes, mount_text) = match model {
        ModelKind::Planar => ("x, y, rotation", MOUNT_TEXT),
        ModelKind::Spatial => ("x, y, z, rx, ry, rz: a PX PY PZ RX RY RZ chain", SPATIAL_MOUNT_TEXT),
    };
    match kind {
        Kind::ClosedLoop => format!(
            r#"<p>A {arm} ({axes}). The controller tracks an
end-effector reference by resolved acceleration and uses the arm's redundant degrees of
freedom to shape the reaction on the base: not at all (<code>none</code>), to zero
(<code>mbdf</code>), to a damping force (<code>bedp</code>) or to an LQR optimum on the
base's energy (<code>lqr</code>). Defaults reproduce the reference scenario: a figure-eight
in 40 s, then a hold, 100 s in all.</p>
<h2>Stepping</h2>
<p>Each communication step is integrated by fixed RK4 steps of at most <code>dt</code>
(default 1 ms) at times <code>t + k dt</code>, the last one landing on <code>t + h</code>;
the joint torques are recomputed at every internal step and held over it. Inputs ({inputs})
are held over the communication step; an input set at a communication point re-evaluates
the current state, so the torque and the reaction outputs see it at once. A diverging run
or a singular configuration makes <code>fmi2DoStep</code> return <code>fmi2Discard</code>
with <code>fmi2Terminated</code> true and a logged reason. FMU states can be saved,
restored and serialized; a restored run continues bitwise.</p>
{mount_text}"#
        ),
        Kind::Controller => format!(
            r#"<p>The null-space reaction controller of a {arm},
alone: it measures the state (inputs <code>q_b</code>, <code>q_m</code>, <code>qd_b</code>,
<code>qd_m</code>, the plant FMU's output names) and commands the joint torques
<code>tau</code>. Its parameters are the law, the gains and its own model of the system,
under the closed loop's names; they may differ from the plant's (model mismatch).</p>
<h2>Stepping: a sampled-data controller</h2>
<p><code>fmi2DoStep(t, h)</code> samples the inputs ({inputs}) set before it, computes the
torque at <code>t</code> and holds it over <code>[t, t + h]</code>; the outputs after the
step are that torque and the diagnostics of the same sample. No input reaches an output
before the next step (FMI 2.0 forbids reading outputs after setting inputs without a step
in between), so the outputs declare no direct dependency. A Gauss-Seidel master (this FMU's
step, then the plant's with the torque just read) reproduces the closed loop
<code>FBRMS.fmu</code> exactly at <code>h = dt</code>; a Jacobi master applies each torque one
step late. The mount inputs are the controller's measurement of where the base springs'
far end is: the reference is in the mount's frame, and BEDP and LQR act on the base's
deflection from it.</p>"#
        ),
        Kind::Plant => format!(
            r#"<p>The plant of the flexible-base redundant manipulator, alone: a {arm}. It knows no controller: its inputs are the joint torques
<code>tau</code>, an external force on the base and the mount port; its outputs the state
(<code>q_b</code>, <code>q_m</code>, <code>qd_b</code>, <code>qd_m</code>, the controller
FMU's input names), the tip, the base energy, the arm's reaction on the base and what the
springs put on the mount.</p>
<h2>Stepping</h2>
<p>Each communication step is integrated by fixed RK4 steps of at most <code>dt</code>
(default 1 ms), the last one landing on <code>t + h</code>. The inputs ({inputs}) are held
over the whole communication step (zero-order hold; the mount's pose moves on with its
velocity), the torque included: with
<code>h = dt</code> and a controller stepped first (Gauss-Seidel), plant and controller
reproduce the closed loop exactly. An input set at a communication point re-evaluates the
outputs there: the reaction and the mount force feel it at once, the state does not. A
diverging run makes <code>fmi2DoStep</code> return <code>fmi2Discard</code> with
<code>fmi2Terminated</code> true.</p>
<h2>Model Exchange</h2>
<p>The same FMU (the same binary and model identifier) also provides Model Exchange
(<code>fmi_type='ModelExchange'</code> in fmpy): the master integrates the plant with its own
solver. The continuous states are <code>q_b</code>, <code>q_m</code>, <code>qd_b</code>,
<code>qd_m</code> in that order, their derivatives <code>der(q_b[1])</code>..
<code>der(qd_m[N])</code> (the rates, then the accelerations of the forward dynamics); there is
no internal integrator, no event and no event indicator. Every input is the master's to hold or
interpolate, and the mount is no exception: under Model Exchange its pose and velocity are
inputs the master sets at each time it evaluates (there is no step to hold the velocity over,
so the pose is not moved on with it as in co-simulation; a master coupling a station sets both
from the station's state at every evaluation). <code>fmi2GetDerivatives</code> at a state past
the divergence bounds (<code>max_base_translation</code>, <code>max_base_rotation</code>) or where
the dynamics cannot be solved returns <code>fmi2Discard</code> with the reason logged and
writes nothing; a non-finite state is refused by <code>fmi2SetContinuousStates</code>. The
<code>dt</code> parameter is not used. <code>fmi2GetDirectionalDerivative</code> gives the
exact tangent of the derivatives (the forward dynamics' derivative from the chain's exact
tangents, no finite differences) along any direction of the states and the inputs, the
mount's pose and velocity included: the Jacobian an implicit solver needs.</p>
{mount_text}"#
        ),
        Kind::Station if model == ModelKind::Spatial => format!(
            r#"<p>A 6-DoF station module for the flexible-base redundant manipulator: one rigid body
(mass, centre of mass, 3x3 inertia about it) on springs and dampers to the inertial frame
acting on its chain coordinates <code>s = (x, y, z, rx, ry, rz)</code> (the frame
Trans(x, y, z) Rx(rx) Ry(ry) Rz(rz), q_b's convention; potential <code>1/2 s^T K s</code>,
damping <code>D sdot</code>, both diagonal), carrying the mount frame at
<code>station.mount_at</code> of it. It is the other half of the spatial plant's mount port:
its input is the wrench the mount puts on it (<code>mount_force_x/y/z</code> in inertial
axes, <code>mount_moment_x/y/z</code> in inertial axes about the mount origin, the plant
FMU's output names), its outputs the mount frame's origin and Rx Ry Rz angles
(<code>mount_x</code> .. <code>mount_rz</code>), the origin's velocity and the angular
velocity in inertial axes (<code>mount_vx</code> .. <code>mount_wz</code>, the plant's and
the controller's input names) and its energy <code>station_energy</code>. The dynamics are
the rigid body's exact ones (Newton-Euler about the body origin mapped to the chain
coordinates); no gravity. A pose within 0.08 degrees of the chain's singularity
<code>ry = +-pi/2</code> stops the run.</p>
<h2>Stepping</h2>
<p>Each communication step is integrated by fixed RK4 steps of at most <code>dt</code>
(default 1 ms), the last one landing on <code>t + h</code>, with the inputs ({inputs}) held
over the whole communication step. The outputs are the module's state: no input reaches
them before the next step, so plant and station coupled either way have no algebraic loop.
A diverging run makes <code>fmi2DoStep</code> return <code>fmi2Discard</code> with
<code>fmi2Terminated</code> true. FMU states can be saved, restored and serialized.</p>
<h2>Model Exchange</h2>
<p>The same FMU (the same binary and model identifier) also provides Model Exchange: the
continuous states are the module's own coordinates <code>q_station</code> and rates
<code>qd_station</code> (outputs), their derivatives <code>der(q_station[1])</code>..
<code>der(qd_station[N])</code> the rates and the accelerations every RK4 stage of the
co-simulation evaluates, under the mount force the master sets at each time (a master
integrating plant and station as one system passes the mount and its force inside every
evaluation). <code>fmi2GetDirectionalDerivative</code> gives their exact tangent along any
direction of the states and the mount force.</p>"#
        ),
        Kind::Station => format!(
            r#"<p>A station module for the flexible-base redundant manipulator: one rigid body (x, y,
rotation) on its own springs and dampers to the inertial frame, carrying the point where
the arm's base springs are mounted. It is the other half of the plant's mount port: its
input is the force the mount puts on it (<code>mount_force_x</code>,
<code>mount_force_y</code>, <code>mount_moment_z</code>, the plant FMU's output names), its
outputs where the mount is (<code>mount_x</code> .. <code>mount_omega</code>, the plant's
and the controller's input names) and its energy <code>station_energy</code>.</p>
<h2>Stepping</h2>
<p>Each communication step is integrated by fixed RK4 steps of at most <code>dt</code>
(default 1 ms), the last one landing on <code>t + h</code>, with the inputs ({inputs}) held
over the whole communication step. The outputs are the module's state: no input reaches
them before the next step, and the plant's mount force depends on the plant's state and
the mount only, so plant and station coupled either way (Gauss-Seidel or Jacobi) have no
algebraic loop. With no damping anywhere and the arm passive, the plant's
<code>mechanical_energy</code> plus <code>station_energy</code> is conserved up to the
exchange's hold, first order in the communication step. A diverging run makes
<code>fmi2DoStep</code> return <code>fmi2Discard</code> with <code>fmi2Terminated</code>
true. FMU states can be saved, restored and serialized.</p>
<h2>Model Exchange</h2>
<p>The same FMU (the same binary and model identifier) also provides Model Exchange: the
continuous states are the module's own coordinates <code>q_station</code> and rates
<code>qd_station</code> (outputs), their derivatives <code>der(q_station[1])</code>..
<code>der(qd_station[N])</code> the rates and the accelerations every RK4 stage of the
co-simulation evaluates, under the mount force the master sets at each time (a master
integrating plant and station as one system passes the mount and its force inside every
evaluation). <code>fmi2GetDirectionalDerivative</code> gives their exact tangent along any
direction of the states and the mount force.</p>"#
        ),
    }
}

/// How the mount port works, for the kinds that have it.
const MOUNT_TEXT: &str = r#"<h2>The mount port</h2>
<p>The base springs' far end follows the inputs <code>mount_x</code>, <code>mount_y</code>,
<code>mount_theta</code> (m, rad) with velocity <code>mount_vx</code>, <code>mount_vy</code>,
<code>mount_omega</code> (m/s, rad/s), inertial frame: the velocity is held over a step and
the pose moves on with it (first-order hold), so a mount set once glides on and one set at
every communication point is followed;
<code>mount_force_x</code>, <code>mount_force_y</code>, <code>mount_moment_z</code> are what
the springs and dampers put on the mount. They depend on the state and the mount only, so a
structure that integrates its own motion and takes this force has no algebraic loop.
<code>q_b</code> is the base root's pose in the inertial frame (its deflection on the fixed
mount); the springs act along the mount's axes on the deflection; the tip reference is in the
mount's frame (a worksite on the station); <code>base_energy</code> is the energy of the
deflection and of the rate relative to the mount. All mount inputs zero is the fixed ground.</p>"#;

/// The spatial mount port.
const SPATIAL_MOUNT_TEXT: &str = r#"<h2>The mount port</h2>
<p>The base springs' far end is a frame of the station: its pose <code>mount_x</code>,
<code>mount_y</code>, <code>mount_z</code> (m) and <code>mount_rx</code>, <code>mount_ry</code>,
<code>mount_rz</code> (rad: <code>Rx(rx) Ry(ry) Rz(rz)</code>, the convention of
<code>q_b</code>), inertial frame, with the velocity of its origin <code>mount_vx</code>..
<code>mount_vz</code> (m/s) and its angular velocity <code>mount_wx</code>..<code>mount_wz</code>
(rad/s), both in inertial axes. The velocity is held over a step and the pose moves on with it
(the rotation integrated exactly for the constant angular velocity), so a mount set once moves
on and one set at every communication point is followed. The springs act on the deflection,
the chain coordinates of the base's pose relative to the mount's (<code>1/2 d^T K_b d</code>);
<code>mount_force_x/y/z</code> (N, inertial axes) and <code>mount_moment_x/y/z</code> (N m,
about the mount's origin, inertial axes) are what the springs and dampers put on the mount.
They depend on the state and the mount only. The tip reference is in the mount's frame;
<code>base_energy</code> is the energy of the deflection and of the rate relative to the
mount. A mount tilted past |ry| = 1.4 rad is refused (the chain's angles are singular at
pi/2), and a task of fewer than three rows refuses a mount turned out of its rows' plane.
All mount inputs zero is the fixed ground.</p>"#;

/// `documentation/index.html`: what the FMU is, how it steps, and every variable with its
/// unit, start value and meaning.
pub fn documentation(interface: &Interface) -> String {
    let mut rows = String::new();
    for v in &interface.variables {
        let kind = match v.ty {
            VarType::Real => "Real".to_string(),
            VarType::Enumeration(e) => format!("Enumeration {} ({})", e.name, e.items.iter().enumerate().map(|(i, (n, _))| format!("{i} = {n}")).collect::<Vec<_>>().join(", ")),
        };
        let start = v.start.map(|s| format!("{s}")).unwrap_or_default();
        rows.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            escape(&v.name),
            v.value_reference,
            v.causality.name(),
            escape(&kind),
            escape(v.unit.unwrap_or("1")),
            start,
            escape(&v.description)
        ));
    }
    let inputs: Vec<&str> = interface.variables.iter().filter(|v| v.causality == Causality::Input).map(|v| v.name.as_str()).collect();
    let identifier = interface.kind.model_identifier();
    let law = if interface.kind == Kind::ClosedLoop { "\n                      start_values={'controller': 3},       # 0 none, 1 mbdf, 2 bedp, 3 lqr" } else { "" };
    let outputs = match interface.kind {
        Kind::ClosedLoop => "['tracking_error', 'base_energy', 'base_energy_integral']",
        Kind::Controller => "['tau[1]', 'tracking_error']",
        Kind::Plant => "['q_b[1]', 'mount_force_x']",
        Kind::Station => "['mount_x', 'station_energy']",
    };
    format!(
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{identifier} FMU</title>
<style>body{{font-family:sans-serif;max-width:70em;margin:2em auto}}td,th{{border-bottom:1px solid #ccc;padding:2px 6px;text-align:left}}</style>
</head><body>
<h1>{identifier}: flexible-base redundant manipulator (FMI 2.0 {interfaces})</h1>
{text}
<h2>Example (Python, fmpy)</h2>
<pre>
from fmpy import simulate_fmu
result = simulate_fmu('{identifier}.fmu', stop_time=100.0, step_size=1e-3, output_interval=1e-3,{law}
                      output={outputs})
</pre>
<h2>Variables</h2>
<table><tr><th>name</th><th>value reference</th><th>causality</th><th>type</th><th>unit</th><th>start</th><th>description</th></tr>
{rows}</table>
</body></html>
"#,
        text = kind_text(interface.kind, interface.params.model(), interface.links(), &inputs.join(", ")),
        interfaces = if interface.kind.has_model_exchange() { "co-simulation and model exchange" } else { "co-simulation" },
    )
}
