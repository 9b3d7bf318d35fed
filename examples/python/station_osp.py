"""The coupled station example under libcosim: FBRMS_Controller.fmu, FBRMS_Plant.fmu and
FBRMS_Station.fmu connected by examples/station/OspSystemStructure.xml and run by libcosim's
fixed-step master (through libcosimpy), whose scheme is Jacobi: every simulator steps from
t to t + h on the outputs the others had at t.

    tests/python/run.sh       # once: builds out/fmu (LQR), out/fmu-none (NONE) and the .venv
    .venv/bin/python examples/python/station_osp.py [--seconds 100] [--out out/station] [--png FILE]

runs the 100 s tracking scenario (figure-eight in 40 s, then the hold) on the station for
the laws LQR (the FMUs in out/fmu) and NONE (out/fmu-none: libcosim ignores FMI
enumerations, so the law is chosen when the FMUs are built, `fbrms fmu --law none`),
writes out/station/station_<law>.csv (every 10 ms) and plots the station's pose over time
for both into out/station/station_motion.png (examples/station/station_motion.png is one).

As a module it gives `variant` (the example's system structure with another step, other
FMUs, a simulator left out or other initial values: the tests derive theirs from the one
committed file), `run` (a structure run by libcosim to a time, the chosen outputs at every
step) and `run_jacobi` (the same by a Jacobi master written over fmpy, which gives
libcosim's numbers to the bit: the example without libcosim)."""

import argparse
import csv
import pathlib
import xml.etree.ElementTree as ET

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]
STRUCTURE = ROOT / "examples" / "station" / "OspSystemStructure.xml"
# The same system in 3-D: spatial7's controller and plant on the 6-DoF station module.
STRUCTURE_SPATIAL7 = ROOT / "examples" / "station" / "OspSystemStructure_spatial7.xml"
NAMESPACE = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
NANOSECONDS = 1_000_000_000
# What the example records: the station's pose (the mount) and energy, the plant's base and
# energies, the controller's tracking error.
RECORD = {
    "station": ["mount_x", "mount_y", "mount_theta", "station_energy"],
    "plant": ["q_b[1]", "q_b[2]", "q_b[3]", "base_energy", "mechanical_energy"],
    "controller": ["tracking_error"],
}
# The 3-D example's: the station's six coordinates (its mount frame, at the module's frame by
# default) and energy.
SIX = ["mount_x", "mount_y", "mount_z", "mount_rx", "mount_ry", "mount_rz"]
RECORD_SPATIAL7 = {
    "station": SIX + ["station_energy"],
    "plant": ["base_energy", "mechanical_energy"],
    "controller": ["tracking_error"],
}
# The end of the figure-eight: the hold starts.
PATH_END_S = 40.0


def _tag(name):
    return f"{{{NAMESPACE}}}{name}"


def variant(path, fmu_dir=None, step=None, without=(), initial=None, structure=STRUCTURE):
    """Writes to `path` the example's system structure with the FMUs taken from `fmu_dir`
    (default: the committed file's sources, out/fmu), the base step `step` (s), the
    simulators `without` and their connections left out (their inputs keep their start
    values), and `initial` = {simulator: {variable: real value}} added as initial values;
    `structure` the committed file it starts from (STRUCTURE_SPATIAL7 for the 3-D one).
    Returns `path`."""
    STRUCTURE = structure
    ET.register_namespace("", NAMESPACE)
    tree = ET.parse(STRUCTURE)
    root = tree.getroot()
    if step is not None:
        root.find(_tag("BaseStepSize")).text = repr(float(step))
    simulators = root.find(_tag("Simulators"))
    names = {s.get("name") for s in simulators}
    unknown = (set(without) | set(initial or {})) - names
    if unknown:
        raise ValueError(f"no simulator {sorted(unknown)} in {STRUCTURE} (it has {sorted(names)})")
    for sim in list(simulators):
        if sim.get("name") in without:
            simulators.remove(sim)
            continue
        source = (STRUCTURE.parent / sim.get("source")).resolve()
        if fmu_dir is not None:
            source = pathlib.Path(fmu_dir).resolve() / source.name
        sim.set("source", str(source))
        values = (initial or {}).get(sim.get("name"), {})
        if values:
            block = ET.SubElement(sim, _tag("InitialValues"))
            for variable, value in values.items():
                entry = ET.SubElement(block, _tag("InitialValue"), variable=variable)
                ET.SubElement(entry, _tag("Real"), value=repr(float(value)))
    connections = root.find(_tag("Connections"))
    for connection in list(connections):
        if any(v.get("simulator") in without for v in connection):
            connections.remove(connection)
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tree.write(path, encoding="utf-8", xml_declaration=True)
    return path


def run(structure, stop_time, record=None):
    """Runs the system structure `structure` from 0 to `stop_time` (s) under libcosim's
    fixed-step master and returns {"time": t, "simulator.variable": values} for the outputs
    `record` = {simulator: [variables]} (default RECORD, for the simulators present) at every
    step, t = 0 included. Raises RuntimeError with libcosim's reason when the run fails."""
    from libcosimpy.CosimExecution import CosimExecution

    _quiet()
    step = float(ET.parse(structure).getroot().find(_tag("BaseStepSize")).text)
    return _observe(CosimExecution.from_osp_config_file(str(structure)), stop_time, step, record)


def _quiet():
    """libcosim's errors only: it warns that it ignores the law's enumeration (said above)."""
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)


def _observe(execution, stop_time, step, record):
    """Runs a libcosim execution of base step `step` to `stop_time`, observing `record`."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimObserver import CosimObserver

    n = int(round(stop_time / step))
    if n < 1 or abs(n * step - stop_time) > 1e-9 * stop_time:
        raise ValueError(f"stop time {stop_time} s is not a whole number of steps of {step} s")
    index = {s.name.decode(): s.index for s in execution.slave_infos()}
    record = {sim: names for sim, names in (record or RECORD).items() if sim in index}
    refs = {}
    for sim, names in record.items():
        by_name = {v.name.decode(): v.reference for v in execution.slave_variables(index[sim])}
        missing = [name for name in names if name not in by_name]
        if missing:
            raise ValueError(f"{sim} has no variable {missing}")
        refs[sim] = {name: by_name[name] for name in names}
    observer = CosimObserver.create_time_series(buffer_size=n + 1)
    execution.add_observer(observer)
    for sim, names in refs.items():
        for ref in names.values():
            observer.start_time_series(index[sim], ref, CosimVariableType.REAL)
    if not execution.simulate_until(int(round(n * step * NANOSECONDS))):
        raise RuntimeError(f"libcosim stopped: {execution.status()}")
    series = {}
    for sim, names in refs.items():
        for name, ref in names.items():
            # libcosimpy drops a sample when step number 0 is among those asked for (it
            # trims by counting zero step numbers), so step 0 and steps 1..n are read apart.
            t0, _, v0 = observer.time_series_real_samples(index[sim], ref, from_step=0, sample_count=2)
            t, steps, v = observer.time_series_real_samples(index[sim], ref, from_step=1, sample_count=n)
            if len(v) != n or steps[-1] != n or t0[0] != 0:
                raise RuntimeError(f"{sim}.{name}: {len(v)} samples after t = 0, expected {n}")
            series.setdefault("time", np.array([t0[0]] + list(t)) / NANOSECONDS)
            series[f"{sim}.{name}"] = np.array([v0[0]] + list(v))
    return series


def run_jacobi(structure, stop_time, record=None):
    """The same as `run`, by a Jacobi master written here over fmpy's FMU2Slave in the order
    libcosim's fixed-step algorithm keeps: parameters set before fmi2SetupExperiment; in
    initialization mode as many rounds (set the inputs, read the outputs, pass them on) as
    there are simulators; then at each step every FMU takes the inputs passed on, steps from
    t_k to t_(k+1) (t_k = k h in whole nanoseconds, as libcosim counts time) and gives its
    outputs, which are passed on for the next step. No libcosim needed."""
    import shutil
    import tempfile

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    root = ET.parse(structure).getroot()
    step_ns = int(round(float(root.find(_tag("BaseStepSize")).text) * NANOSECONDS))
    n = int(round(stop_time * NANOSECONDS / step_ns))
    sims = {}
    unzipped = tempfile.mkdtemp(prefix="fbrms-jacobi-")
    for sim in root.find(_tag("Simulators")):
        name, source = sim.get("name"), sim.get("source")
        md = read_model_description(source)
        vr = {v.name: v.valueReference for v in md.modelVariables}
        unzipdir = extract(source, unzipdir=str(pathlib.Path(unzipped) / name))
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        fmu.instantiate()
        for entry in sim.iter(_tag("InitialValue")):
            fmu.setReal([vr[entry.get("variable")]], [float(entry.find(_tag("Real")).get("value"))])
        sims[name] = (fmu, vr)
    links = []
    for connection in root.find(_tag("Connections")):
        (a, an), (b, bn) = [(v.get("simulator"), v.get("name")) for v in connection]
        links.append((a, sims[a][1][an], b, sims[b][1][bn]))
    record = {sim: names for sim, names in (record or RECORD).items() if sim in sims}
    sources = {sim: sorted({svr for s_, svr, _, _ in links if s_ == sim}) for sim in sims}
    pending = {sim: {} for sim in sims}

    def exchange():
        """Reads every FMU's connected and recorded outputs and passes the connected ones on."""
        values = {sim: dict(zip(sources[sim], fmu.getReal(sources[sim]) if sources[sim] else [])) for sim, (fmu, _) in sims.items()}
        for a, avr, b, bvr in links:
            pending[b][bvr] = values[a][avr]
        return {f"{sim}.{name}": sims[sim][0].getReal([sims[sim][1][name]])[0] for sim, names in record.items() for name in names}

    def set_inputs():
        for sim, (fmu, _) in sims.items():
            if pending[sim]:
                fmu.setReal(list(pending[sim]), list(pending[sim].values()))

    for fmu, _ in sims.values():
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
    for _ in sims:
        set_inputs()
        exchange()
    set_inputs()
    for fmu, _ in sims.values():
        fmu.exitInitializationMode()
    rows = [exchange()]
    for k in range(n):
        set_inputs()
        t, t_next = k * step_ns / NANOSECONDS, (k + 1) * step_ns / NANOSECONDS
        for fmu, _ in sims.values():
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=t_next - t)
        rows.append(exchange())
    for fmu, _ in sims.values():
        fmu.terminate()
        fmu.freeInstance()
    shutil.rmtree(unzipped, ignore_errors=True)
    series = {"time": np.arange(n + 1) * step_ns / NANOSECONDS}
    series.update({name: np.array([row[name] for row in rows]) for name in rows[0]})
    return series


SSD = STRUCTURE.parent / "SystemStructure.ssd"
# The 3-D example's SSP file, generated from STRUCTURE_SPATIAL7 alike.
SSD_SPATIAL7 = STRUCTURE.parent / "SystemStructure_spatial7.ssd"
# What each committed structure's SSP file says its system is.
SSD_DESCRIPTIONS = {
    STRUCTURE: "The controller and plant of the arm on a station module carrying its mount",
    STRUCTURE_SPATIAL7: "The controller and plant of the 7-joint spatial arm on the 6-DoF station module carrying its mount",
}


def ssd_text(structure=STRUCTURE):
    """The SSP 1.0 system structure description (`.ssd`) of an OSP system structure: the
    same components (same sources, relative to the same directory), connectors and
    connections, and libcosim's fixed-step algorithm at the same base step in the OSP
    annotation of the default experiment. examples/station/SystemStructure.ssd is this text
    for the committed structure (regenerate it with `station_osp.py --write-ssd`; a test
    compares; SystemStructure_spatial7.ssd the 3-D one's, `--scenario spatial7 --write-ssd`).
    Each connection of the OSP file names its output first."""
    root = ET.parse(structure).getroot()
    step = root.find(_tag("BaseStepSize")).text
    connections = [[(v.get("simulator"), v.get("name")) for v in c] for c in root.find(_tag("Connections"))]
    connectors = {}
    for (a, an), (b, bn) in connections:
        connectors.setdefault(a, {})[an] = "output"
        connectors.setdefault(b, {})[bn] = "input"
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f"<!-- Generated by examples/python/station_osp.py from {structure.name}: do not edit. -->",
        '<ssd:SystemStructureDescription name="fbrms-station" version="1.0"',
        '                                xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"',
        '                                xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"',
        '                                xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations">',
        f'    <ssd:System name="station" description="{SSD_DESCRIPTIONS.get(structure, SSD_DESCRIPTIONS[STRUCTURE])}">',
        "        <ssd:Elements>",
    ]
    for sim in root.find(_tag("Simulators")):
        name = sim.get("name")
        lines.append(f'            <ssd:Component name="{name}" source="{sim.get("source")}">')
        lines.append("                <ssd:Connectors>")
        for connector, kind in connectors.get(name, {}).items():
            lines.append(f'                    <ssd:Connector name="{connector}" kind="{kind}"><ssc:Real/></ssd:Connector>')
        lines.append("                </ssd:Connectors>")
        lines.append("            </ssd:Component>")
    lines.append("        </ssd:Elements>")
    lines.append("        <ssd:Connections>")
    for (a, an), (b, bn) in connections:
        lines.append(f'            <ssd:Connection startElement="{a}" startConnector="{an}" endElement="{b}" endConnector="{bn}"/>')
    lines += [
        "        </ssd:Connections>",
        "    </ssd:System>",
        '    <ssd:DefaultExperiment startTime="0.0">',
        "        <ssd:Annotations>",
        '            <ssc:Annotation type="com.opensimulationplatform">',
        f'                <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="{step}"/></osp:Algorithm>',
        "            </ssc:Annotation>",
        "        </ssd:Annotations>",
        "    </ssd:DefaultExperiment>",
        "</ssd:SystemStructureDescription>",
        "",
    ]
    return "\n".join(lines)


def run_ssd(ssd, stop_time, step, record=None):
    """Runs an SSP `.ssd` under libcosim's fixed-step master (its own parser:
    CosimExecution.from_ssp_file) and returns what `run` returns. `step` is the base step of
    the file's annotation, which libcosimpy cannot read back."""
    from libcosimpy.CosimExecution import CosimExecution

    _quiet()
    return _observe(CosimExecution.from_ssp_file(str(ssd)), stop_time, step, record)


def units_of(structure):
    """{"simulator.variable": unit} of every variable of the structure's FMUs, from their
    model descriptions ("1" where none is declared)."""
    from fmpy import read_model_description

    root = ET.parse(structure).getroot()
    units = {}
    for sim in root.find(_tag("Simulators")):
        for v in read_model_description(sim.get("source")).modelVariables:
            units[f"{sim.get('name')}.{v.name}"] = v.unit or (v.declaredType.unit if v.declaredType else None) or "1"
    return units


def write_csv(path, series, units, every=1):
    """The series as CSV, every `every`-th sample, one column per output named with its
    unit (`station.mount_x [m]`), the time first."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    names = list(series)
    with path.open("w", newline="") as f:
        out = csv.writer(f)
        out.writerow(["time [s]" if n == "time" else f"{n} [{units[n]}]" for n in names])
        for row in zip(*(series[n][::every] for n in names)):
            out.writerow([repr(float(v)) for v in row])


def plot(png, runs):
    """The station's x, y and rotation over time for each law of `runs` = {law: series}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axes_of = [("station.mount_x", "x (mm)", 1e3), ("station.mount_y", "y (mm)", 1e3), ("station.mount_theta", "rotation (mrad)", 1e3)]
    fig, axes = plt.subplots(len(axes_of), 1, figsize=(9, 7), sharex=True)
    for law, series in runs.items():
        for ax, (name, label, scale) in zip(axes, axes_of):
            ax.plot(series["time"], series[name] * scale, lw=0.9, label=law.upper())
    for ax, (_, label, _) in zip(axes, axes_of):
        ax.set_ylabel(label)
        ax.axvline(PATH_END_S, color="grey", lw=0.6)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", title="null-space law")
    axes[0].set_title("A 4 t station module carrying the arm: its motion while the arm\ntracks the figure-eight (0-40 s) and holds (libcosim, Jacobi, h = 1 ms)")
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    png = pathlib.Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)


def plot_spatial7(png, runs):
    """The 6-DoF station's six coordinates over time for each law of `runs` = {law: series}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = ["x (mm)", "y (mm)", "z (mm)", "rx (mrad)", "ry (mrad)", "rz (mrad)"]
    fig, axes = plt.subplots(3, 2, figsize=(11, 7), sharex=True)
    for law, series in runs.items():
        for k, ax in enumerate(axes.T.flat):
            ax.plot(series["time"], series[f"station.{SIX[k]}"] * 1e3, lw=0.9, label=law.upper())
    for k, ax in enumerate(axes.T.flat):
        ax.set_ylabel(labels[k])
        ax.axvline(PATH_END_S, color="grey", lw=0.6)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="upper right", title="null-space law")
    fig.suptitle("The 7-joint spatial arm on a 4 t 6-DoF station module: the module's six coordinates while\nthe arm tracks the figure-eight (0-40 s) and holds (libcosim, Jacobi, h = 1 ms)")
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.tight_layout()
    png = pathlib.Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)


def main_spatial7(args):
    """The 3-D example: spatial7's controller and plant on the 6-DoF station, LQR and NONE."""
    fmu_dirs = {"none": ROOT / "out" / "fmu-spatial7-none", "lqr": ROOT / "out" / "fmu-spatial7"}
    for law, directory in fmu_dirs.items():
        if not (directory / "FBRMS_Station.fmu").is_file():
            option = "" if law == "lqr" else " --law none"
            raise SystemExit(f"{directory}/FBRMS_Station.fmu is missing: run `target/release/fbrms fmu --scenario spatial7{option} --out {directory.relative_to(ROOT)}`")
    runs = {}
    for law, directory in fmu_dirs.items():
        structure = variant(args.out / f"OspSystemStructure_spatial7_{law}.xml", fmu_dir=directory, step=args.step, structure=STRUCTURE_SPATIAL7)
        try:
            series = run(structure, args.seconds, RECORD_SPATIAL7)
        except RuntimeError as e:
            # NONE leaves the base to the springs while it follows the worksite on the moving
            # station: its base's rotation grows, fed by its torques' work (README, "In 3-D"),
            # and passes the plant's divergence bound (0.05 rad) at 6.6 s, which stops the run.
            # MBDF, BEDP, LQR and COUPLED act on the base and survive the 100 s.
            print(f"{law:4s} stopped: {e}")
            continue
        every = max(1, int(round(args.csv_interval / (series["time"][1] - series["time"][0]))))
        write_csv(args.out / f"station_spatial7_{law}.csv", series, units_of(structure), every)
        runs[law] = series
        peak = ", ".join(f"|{n[6:]}| {float(np.max(np.abs(series[f'station.{n}']))) * 1e3:.3f}" for n in SIX)
        print(f"{law:4s} peak station (mm, mrad) {peak}; station energy at the end {series['station.station_energy'][-1]:.3g} J; "
              f"RMS tracking error {np.sqrt(np.mean(series['controller.tracking_error'] ** 2)) * 1e3:.4f} mm")
    png = args.png or args.out / "station_spatial7_motion.png"
    plot_spatial7(png, runs)
    print(f"wrote {png} and the CSV files in {args.out}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=100.0, help="simulated time (s)")
    parser.add_argument("--step", type=float, default=None, help="communication step (s); default the structure's 1 ms")
    parser.add_argument("--csv-interval", type=float, default=0.01, help="time between the CSV rows (s), a multiple of the step")
    parser.add_argument("--out", type=pathlib.Path, default=ROOT / "out" / "station", help="directory of the CSV files, the structures run and the plot")
    parser.add_argument("--png", type=pathlib.Path, default=None, help="the plot (default OUT/station_motion.png)")
    parser.add_argument("--write-ssd", action="store_true", help=f"only (re)write {SSD.relative_to(ROOT)} (with --scenario spatial7 {SSD_SPATIAL7.relative_to(ROOT)}) from its OSP structure")
    parser.add_argument("--scenario", choices=["planar", "spatial7"], default="planar", help="the planar example (OspSystemStructure.xml) or the 3-D one (OspSystemStructure_spatial7.xml)")
    args = parser.parse_args()
    if args.write_ssd:
        ssd, structure = (SSD_SPATIAL7, STRUCTURE_SPATIAL7) if args.scenario == "spatial7" else (SSD, STRUCTURE)
        ssd.write_text(ssd_text(structure))
        print(f"wrote {ssd}")
        return
    if args.scenario == "spatial7":
        return main_spatial7(args)
    fmu_dirs = {"none": ROOT / "out" / "fmu-none", "lqr": ROOT / "out" / "fmu"}
    for law, directory in fmu_dirs.items():
        if not (directory / "FBRMS_Station.fmu").is_file():
            option = "" if law == "lqr" else " --law none"
            raise SystemExit(f"{directory}/FBRMS_Station.fmu is missing: run `target/release/fbrms fmu{option} --out {directory.relative_to(ROOT)}` (tests/python/run.sh builds both)")
    runs = {}
    for law, directory in fmu_dirs.items():
        structure = variant(args.out / f"OspSystemStructure_{law}.xml", fmu_dir=directory, step=args.step)
        series = run(structure, args.seconds)
        every = max(1, int(round(args.csv_interval / (series["time"][1] - series["time"][0]))))
        write_csv(args.out / f"station_{law}.csv", series, units_of(structure), every)
        runs[law] = series
        peak = {axis: float(np.max(np.abs(series[f"station.mount_{axis}"]))) * 1e3 for axis in ("x", "y", "theta")}
        print(f"{law:4s} peak station |x| {peak['x']:.3f} mm, |y| {peak['y']:.3f} mm, |theta| {peak['theta']:.3f} mrad; "
              f"station energy at the end {series['station.station_energy'][-1]:.3g} J; RMS tracking error {np.sqrt(np.mean(series['controller.tracking_error'] ** 2)) * 1e3:.4f} mm")
    png = args.png or args.out / "station_motion.png"
    plot(png, runs)
    print(f"wrote {png} and the CSV files in {args.out}")


if __name__ == "__main__":
    main()
