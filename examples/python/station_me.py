"""Plant and station integrated as one ODE over their Model Exchange interfaces: a small
master over fmpy's low-level FMU2Model and scipy's solve_ivp.

The state is the plant's continuous states followed by the station's. In each derivative
evaluation the master sets both FMUs' states, reads the station's mount outputs (pose and
velocity: functions of its state), sets them on the plant, reads the plant's mount force
(a function of its state and the mount), sets it on the station, and reads both
derivatives. There is no exchange error: the coupled system is integrated by the master's
solver at the master's tolerance. With the controller (the station example), the
controller FMU (Co-Simulation, sampled-data) is stepped every `period` seconds between two
integrations, its torque held over each.

    .venv/bin/python examples/python/station_me.py [--fmu-dir out/fmu] [--seconds 4]

prints the passive system's energy drift and the station example's agreement with a
Co-Simulation master whose exchange step shrinks.
"""

import argparse
import ctypes
import pathlib
import shutil
import tempfile

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model, FMU2Slave
from scipy.integrate import solve_ivp

ROOT = pathlib.Path(__file__).resolve().parents[2]
# The passive case of tests/python/test_station.py: base and station released from a
# deflection, both at rest, no damping, the arm's torque zero.
BASE_DEFLECTION = [0.01, 0.01, 0.001]
STATION_POSE = [0.004, -0.002, 0.0008]
PASSIVE = {
    "plant": {f"q_b_start[{i + 1}]": v for i, v in enumerate(BASE_DEFLECTION)},
    "station": {f"q_station_start[{i + 1}]": v for i, v in enumerate(STATION_POSE)},
}


class Unit:
    """One FMU instantiated for Model Exchange (`me`) or Co-Simulation, with its names."""

    def __init__(self, path, name, me, start=None, workdir=None):
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.unzipped = extract(str(path), unzipdir=tempfile.mkdtemp(prefix=f"fbrms-{name}-", dir=workdir))
        kind = FMU2Model if me else FMU2Slave
        identifier = (self.md.modelExchange if me else self.md.coSimulation).modelIdentifier
        self.fmu = kind(guid=self.md.guid, unzipDirectory=self.unzipped, modelIdentifier=identifier, instanceName=name)
        self.fmu.instantiate()
        for key, value in (start or {}).items():
            self.fmu.setReal([self.vr[key]], [value])
        self.me = me
        self.states = [d.variable.derivative.name for d in self.md.derivatives] if me else []
        self.n = len(self.states)

    def refs(self, names):
        return [self.vr[n] for n in names]

    def initialize(self, inputs=None):
        """Initialization, with `inputs` (value references and values) set in initialization
        mode: the base's start pose is its deflection from the mount it is given there."""
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        if inputs:
            self.fmu.setReal(*inputs)
        self.fmu.exitInitializationMode()
        if self.me:
            self.fmu.newDiscreteStates()
            self.fmu.enterContinuousTimeMode()

    def free(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.unzipped, ignore_errors=True)


def port_names(plant, station):
    """The mount port: the station's mount outputs are the plant's mount inputs, the plant's
    mount force outputs the station's inputs, under the same names."""
    mount = [v.name for v in station.md.modelVariables if v.causality == "output" and v.name.startswith("mount_")]
    force = [v.name for v in station.md.modelVariables if v.causality == "input"]
    assert mount and force and all(n in plant.vr for n in mount + force)
    return mount, force


def mount_pose_names(station):
    """The station's mount pose outputs (planar `mount_x, mount_y, mount_theta`; 6-DoF
    `mount_x .. mount_z, mount_rx .. mount_rz`), without the velocities."""
    names = [v.name for v in station.md.modelVariables if v.causality == "output" and v.name.startswith("mount_")]
    return [n for n in names if not (n.startswith("mount_v") or n.startswith("mount_w") or n == "mount_omega")]


def ptr(a):
    """A C double pointer to a contiguous float64 array (what fmpy's low-level calls take)."""
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


class Coupled:
    """Plant and station as one ODE `x' = f(x)` over their ME interfaces."""

    def __init__(self, plant, station):
        assert plant.me and station.me
        self.plant, self.station = plant, station
        mount, force = port_names(plant, station)
        self.mount_out, self.mount_in = station.refs(mount), plant.refs(mount)
        self.force_out, self.force_in = plant.refs(force), station.refs(force)
        self.np, self.ns = plant.n, station.n
        self.evaluations = 0

    def initial_state(self):
        xp, xs = np.zeros(self.np), np.zeros(self.ns)
        self.plant.fmu.getContinuousStates(ptr(xp), self.np)
        self.station.fmu.getContinuousStates(ptr(xs), self.ns)
        return np.concatenate([xp, xs])

    def set(self, t, x):
        """States, time and the port's exchange at (t, x)."""
        x = np.array(x, dtype=float)
        for unit, part in ((self.plant, np.ascontiguousarray(x[: self.np])), (self.station, np.ascontiguousarray(x[self.np:]))):
            unit.fmu.setTime(t)
            unit.fmu.setContinuousStates(ptr(part), len(part))
        self.plant.fmu.setReal(self.mount_in, self.station.fmu.getReal(self.mount_out))
        self.station.fmu.setReal(self.force_in, self.plant.fmu.getReal(self.force_out))

    def __call__(self, t, x):
        self.evaluations += 1
        self.set(t, x)
        dp, ds = np.zeros(self.np), np.zeros(self.ns)
        self.plant.fmu.getDerivatives(ptr(dp), self.np)
        self.station.fmu.getDerivatives(ptr(ds), self.ns)
        return np.concatenate([dp, ds])

    def energy(self, t, x):
        """The coupled system's energy: the plant's mechanical energy plus the station's."""
        self.set(t, x)
        return self.plant.fmu.getReal([self.plant.vr["mechanical_energy"]])[0] + self.station.fmu.getReal([self.station.vr["station_energy"]])[0]


def passive_energy(fmu_dir, seconds, rtol, workdir=None, start=None):
    """The passive system under solve_ivp (DOP853) at relative tolerance `rtol`: the
    largest relative energy drift over the span (at 1 ms output points) and the number of
    derivative evaluations. `start`: the start values of the plant and the station
    (`PASSIVE`, the planar case, by default; a spatial pair takes six coordinates each)."""
    start = start or PASSIVE
    plant = Unit(fmu_dir / "FBRMS_Plant.fmu", "plant", True, start["plant"], workdir)
    station = Unit(fmu_dir / "FBRMS_Station.fmu", "station", True, start["station"], workdir)
    initialize_pair(plant, station)
    system = Coupled(plant, station)
    x0 = system.initial_state()
    grid = np.linspace(0.0, seconds, int(round(seconds / 1e-3)) + 1)
    solution = solve_ivp(system, (0.0, seconds), x0, method="DOP853", rtol=rtol, atol=rtol * 1e-2, t_eval=grid)
    assert solution.success, solution.message
    energy = np.array([system.energy(t, x) for t, x in zip(solution.t, solution.y.T)])
    drift = float(np.max(np.abs(energy - energy[0])) / energy[0])
    evaluations = system.evaluations
    for u in (plant, station):
        u.free()
    return drift, evaluations, float(energy[0])


def initialize_pair(plant, station, others=()):
    """The station first, then the plant given the station's mount in initialization mode
    (as a co-simulation master's initialization rounds pass it), then the others."""
    station.initialize()
    mount, _ = port_names(plant, station)
    plant.initialize((plant.refs(mount), station.fmu.getReal(station.refs(mount))))
    for u in others:
        u.initialize()


def controller_torque(controller, tau_refs, state_names, mount_names, plant_outputs, mount, t, period):
    """One sample of the controller at `t`: the measured state and mount set, one step of
    `period`, the torque it holds over that step."""
    controller.fmu.setReal(controller.refs(state_names), plant_outputs)
    controller.fmu.setReal(controller.refs(mount_names), mount)
    controller.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=period)
    return controller.fmu.getReal(tau_refs)


def example_me(fmu_dir, seconds, period, rtol, workdir=None, max_step=np.inf):
    """The station example (controller, plant, station) with plant and station as one ODE
    (DOP853 at `rtol`), the controller sampled every `period` with its torque held: the
    station's mount pose at every sample."""
    controller = Unit(fmu_dir / "FBRMS_Controller.fmu", "controller", False, None, workdir)
    plant = Unit(fmu_dir / "FBRMS_Plant.fmu", "plant", True, None, workdir)
    station = Unit(fmu_dir / "FBRMS_Station.fmu", "station", True, None, workdir)
    initialize_pair(plant, station, (controller,))
    system = Coupled(plant, station)
    mount_names, _ = port_names(plant, station)
    state_names = plant.states
    tau_names = [n for n in plant.vr if n.startswith("tau[")]
    tau_c, tau_p = controller.refs(tau_names), plant.refs(tau_names)
    pose = station.refs(mount_pose_names(station))
    x = system.initial_state()
    steps = int(round(seconds / period))
    rows = []
    for k in range(steps + 1):
        t = k * period
        system.set(t, x)
        rows.append(station.fmu.getReal(pose))
        if k == steps:
            break
        tau = controller_torque(controller, tau_c, state_names, mount_names, list(x[: system.np]), station.fmu.getReal(station.refs(mount_names)), t, period)
        plant.fmu.setReal(tau_p, tau)
        solution = solve_ivp(system, (t, t + period), x, method="DOP853", rtol=rtol, atol=rtol * 1e-2, max_step=max_step)
        assert solution.success, solution.message
        x = solution.y[:, -1]
    for u in (controller, plant, station):
        u.free()
    return np.array(rows)


def example_cs(fmu_dir, seconds, period, exchanges, workdir=None):
    """The same example over the Co-Simulation interfaces: the controller sampled every
    `period` as above; plant and station exchanging the mount and its force (Jacobi) at
    `exchanges` steps per period. The station's mount pose at every sample."""
    controller = Unit(fmu_dir / "FBRMS_Controller.fmu", "controller", False, None, workdir)
    plant = Unit(fmu_dir / "FBRMS_Plant.fmu", "plant", False, None, workdir)
    station = Unit(fmu_dir / "FBRMS_Station.fmu", "station", False, None, workdir)
    initialize_pair(plant, station, (controller,))
    mount_names, force_names = port_names(plant, station)
    state_names = [v.name for v in controller.md.modelVariables if v.causality == "input" and v.name.split("[")[0] in ("q_b", "q_m", "qd_b", "qd_m")]
    tau_names = [n for n in plant.vr if n.startswith("tau[")]
    pose = station.refs(mount_pose_names(station))
    h = period / exchanges
    steps = int(round(seconds / period))
    rows = []
    for k in range(steps + 1):
        t = k * period
        mount = station.fmu.getReal(station.refs(mount_names))
        rows.append(station.fmu.getReal(pose))
        if k == steps:
            break
        plant.fmu.setReal(plant.refs(mount_names), mount)
        tau = controller_torque(controller, controller.refs(tau_names), state_names, mount_names, plant.fmu.getReal(plant.refs(state_names)), mount, t, period)
        plant.fmu.setReal(plant.refs(tau_names), tau)
        for j in range(exchanges):
            s = t + j * h
            mount = station.fmu.getReal(station.refs(mount_names))
            force = plant.fmu.getReal(plant.refs(force_names))
            plant.fmu.setReal(plant.refs(mount_names), mount)
            station.fmu.setReal(station.refs(force_names), force)
            plant.fmu.doStep(currentCommunicationPoint=s, communicationStepSize=h)
            station.fmu.doStep(currentCommunicationPoint=s, communicationStepSize=h)
    for u in (controller, plant, station):
        u.free()
    return np.array(rows)


def relative_distance(a, b):
    """The largest difference of the station's pose over the run, per coordinate relative
    to its peak in `b`, the worst coordinate."""
    return float(max(np.max(np.abs(a[:, i] - b[:, i])) / np.max(np.abs(b[:, i])) for i in range(a.shape[1])))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--fmu-dir", type=pathlib.Path, default=ROOT / "out" / "fmu")
    parser.add_argument("--seconds", type=float, default=4.0)
    args = parser.parse_args()
    for rtol in (1e-6, 1e-8, 1e-10):
        drift, evaluations, e0 = passive_energy(args.fmu_dir, args.seconds, rtol)
        print(f"passive plant + station, one ODE (DOP853, rtol {rtol:g}): relative energy drift {drift:.2e} over {args.seconds:g} s ({evaluations} evaluations, E0 = {e0:.4g} J)")
    period = 1e-3
    me = example_me(args.fmu_dir, args.seconds, period, 1e-10)
    for m in (1, 2, 4, 8):
        cs = example_cs(args.fmu_dir, args.seconds, period, m)
        print(f"station example: Co-Simulation exchange step {period / m:g} s vs one ODE: pose differs by {relative_distance(cs, me):.3e} of its peak")


if __name__ == "__main__":
    main()
