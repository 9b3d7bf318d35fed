"""Couples FBRMS_Controller.fmu and FBRMS_Plant.fmu with a fixed-step co-simulation master
over fmpy's FMU2Slave, beside the closed loop FBRMS.fmu, for the four null-space laws.

Two masters (FMI 2.0 co-simulation has no direct feedthrough at a communication point, so
the controller FMU is sampled-data: its step from t to t + h computes the torque from the
state set at t and holds it over the step):
- Gauss-Seidel: the controller steps first on the plant's state at t, then the plant steps
  with the torque just read. This reproduces the closed loop exactly (same torques held
  over the same steps) when h equals the plant's dt.
- Jacobi: both step at once on the outputs of the last communication point (libcosim's
  fixed-step algorithm, fmpy's SSP loop): the plant applies each torque one step late.

    tests/python/run.sh                         # once: builds out/fmu/*.fmu and the .venv
    .venv/bin/python examples/python/cosim.py [FMU_DIR] [SECONDS]

prints, per law, the largest relative difference of the Gauss-Seidel pair from the closed
loop, and the scenario's figures under both masters.
"""

import pathlib
import sys
import tempfile

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

ROOT = pathlib.Path(__file__).resolve().parents[2]
LAWS = ["none", "mbdf", "bedp", "lqr", "coupled"]
GAUSS_SEIDEL, JACOBI = "gauss-seidel", "jacobi"


def start(md, unzipdir, name, stop_time, reals=None, ints=None):
    """An FMU2Slave instantiated, set up from t = 0 to stop_time, its start values (by
    name) set in initialization mode, and initialized."""
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0, stopTime=stop_time)
    fmu.enterInitializationMode()
    for k, v in (reals or {}).items():
        fmu.setReal([vr[k]], [v])
    for k, v in (ints or {}).items():
        fmu.setInteger([vr[k]], [v])
    fmu.exitInitializationMode()
    return fmu


class Slave:
    """One FMU instance stepped by hand: values by name, start values set in initialization mode."""

    def __init__(self, path, name, stop_time, reals=None, ints=None):
        self.md = read_model_description(path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.causality = {v.name: v.causality for v in self.md.modelVariables}
        unzipdir = extract(path, unzipdir=tempfile.mkdtemp(prefix=f"fbrms-{name}-"))
        self.fmu = start(self.md, unzipdir, name, stop_time, reals, ints)

    def names(self, causality):
        return [n for n, c in self.causality.items() if c == causality]

    def refs(self, names):
        return [self.vr[n] for n in names]

    def get(self, refs):
        return self.fmu.getReal(refs)

    def set(self, refs, values):
        self.fmu.setReal(refs, list(values))

    def step(self, k, h):
        # Communication points k h, never accumulated (as fmpy's own simulate_fmu).
        t = k * h
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=(k + 1) * h - t)

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def run_closed_loop(fmu_dir, law, stop_time=100.0, h=1e-3, record=("tracking_error", "base_energy", "tau[1]"), reals=None):
    """FBRMS.fmu stepped at h; `record` sampled at every communication point k h (k < N,
    before the step: the torque held over the coming step), and its values at the end."""
    loop = Slave(str(pathlib.Path(fmu_dir) / "FBRMS.fmu"), "closed_loop", stop_time, reals=reals, ints={"controller": LAWS.index(law)})
    refs = loop.refs(record)
    n = int(round(stop_time / h))
    rows = np.empty((n, len(record)))
    for k in range(n):
        rows[k] = loop.get(refs)
        loop.step(k, h)
    final = dict(zip(record, loop.get(refs)))
    loop.close()
    return {name: rows[:, i] for i, name in enumerate(record)}, final


def run_split(fmu_dir, law, master=GAUSS_SEIDEL, stop_time=100.0, h=1e-3, record=("tracking_error", "base_energy", "tau[1]"), controller_reals=None, plant_reals=None):
    """FBRMS_Controller.fmu and FBRMS_Plant.fmu connected by name (the plant's state outputs
    to the controller's inputs of the same names, the controller's torque to the plant),
    stepped at h by `master`; `record` (outputs of either FMU) sampled at every
    communication point k h (k < N) once the controller has stepped, and the plant's
    values at the end."""
    fmu_dir = pathlib.Path(fmu_dir)
    controller = Slave(str(fmu_dir / "FBRMS_Controller.fmu"), "controller", stop_time, reals=controller_reals, ints={"controller": LAWS.index(law)})
    plant = Slave(str(fmu_dir / "FBRMS_Plant.fmu"), "plant", stop_time, reals=plant_reals)
    state = [n for n in plant.names("output") if controller.causality.get(n) == "input"]
    torque = [n for n in controller.names("output") if plant.causality.get(n) == "input"]
    state_out, state_in = plant.refs(state), controller.refs(state)
    torque_out, torque_in = controller.refs(torque), plant.refs(torque)
    owner = {r: controller if controller.causality.get(r) == "output" else plant for r in record}
    # One read per FMU per step: the recorded columns each FMU owns.
    columns = [(fmu, [i for i, r in enumerate(record) if owner[r] is fmu], fmu.refs([r for r in record if owner[r] is fmu])) for fmu in (controller, plant)]
    n = int(round(stop_time / h))
    rows = np.empty((n, len(record)))
    for k in range(n):
        if master == GAUSS_SEIDEL:
            controller.set(state_in, plant.get(state_out))
            controller.step(k, h)
            plant.set(torque_in, controller.get(torque_out))
        elif master == JACOBI:
            # Both take the outputs of the last communication point: the torque the
            # controller computed one step ago, the state the plant reached now.
            tau = controller.get(torque_out)
            controller.set(state_in, plant.get(state_out))
            plant.set(torque_in, tau)
            controller.step(k, h)
        else:
            raise ValueError(f"unknown master {master}")
        for fmu, index, refs in columns:
            if refs:
                rows[k, index] = fmu.get(refs)
        plant.step(k, h)
    final = {r: plant.get([plant.vr[r]])[0] for r in record if owner[r] is plant}
    controller.close()
    plant.close()
    return {name: rows[:, i] for i, name in enumerate(record)}, final


def figures(series, final, h=1e-3):
    """The scenario's figures from a run sampled every step (tracking error at t_k, E_b at t_k)."""
    err = series["tracking_error"]
    e_b = np.append(series["base_energy"], final.get("base_energy", np.nan))
    return {
        "rms_error_mm": float(np.sqrt(np.mean(err ** 2))) * 1e3,
        "max_error_mm": float(np.max(err)) * 1e3,
        "base_energy_40s_J": float(e_b[int(round(40.0 / h))]) if len(e_b) > 40.0 / h else float("nan"),
        "base_energy_end_J": float(e_b[-1]),
        # Trapezoidal, as the FMU's base_energy_integral.
        "base_energy_integral_Js": float(h * (np.sum(e_b) - 0.5 * (e_b[0] + e_b[-1]))),
    }


RECORD = ("q_b[1]", "q_b[2]", "q_b[3]", "q_m[1]", "q_m[2]", "q_m[3]", "tau[1]", "tau[2]", "tau[3]", "tracking_error", "base_energy")


def largest_relative_difference(a, b):
    """max |a - b| / max |b| over each signal, the largest of these."""
    return max(float(np.max(np.abs(a[k] - b[k])) / max(np.max(np.abs(b[k])), 1e-300)) for k in b)


def main():
    fmu_dir = sys.argv[1] if len(sys.argv) > 1 else str(ROOT / "out" / "fmu")
    seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 100.0
    print(f"{'law':5s} {'GS vs closed loop':>18s}  {'RMS err mm GS / Jacobi':>24s}  {'E_b(end) J GS / Jacobi':>24s}  {'int E_b J s GS / Jacobi':>26s}")
    for law in LAWS:
        closed, closed_final = run_closed_loop(fmu_dir, law, seconds, record=RECORD)
        gs, gs_final = run_split(fmu_dir, law, GAUSS_SEIDEL, seconds, record=RECORD)
        jac, jac_final = run_split(fmu_dir, law, JACOBI, seconds, record=RECORD)
        diff = largest_relative_difference(gs, closed)
        f_gs, f_jac = figures(gs, gs_final), figures(jac, jac_final)
        print(
            f"{law:5s} {diff:18.1e}  {f_gs['rms_error_mm']:11.4f} / {f_jac['rms_error_mm']:<10.4f}  {f_gs['base_energy_end_J']:11.4g} / {f_jac['base_energy_end_J']:<10.4g}"
            f"  {f_gs['base_energy_integral_Js']:12.5g} / {f_jac['base_energy_integral_Js']:<11.5g}"
        )


if __name__ == "__main__":
    main()
