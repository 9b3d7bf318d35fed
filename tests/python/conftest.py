"""Shared fixtures: the FMU under test, the native metrics from the CLI, and a small
master that drives the FMU step by step through fmpy's FMU2Slave."""

import json
import os
import pathlib
import shutil
import subprocess

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

ROOT = pathlib.Path(__file__).resolve().parents[2]
FMU = pathlib.Path(os.environ.get("FBRMS_FMU", ROOT / "out" / "fmu" / "FBRMS.fmu"))
NATIVE_DIR = pathlib.Path(os.environ.get("FBRMS_NATIVE_DIR", ROOT / "out" / "fmu-native"))
LAWS = ["none", "mbdf", "bedp", "lqr", "coupled"]
LAW_CODE = {law: i for i, law in enumerate(LAWS)}
# simulate_fmu must never hang a CI job (an FMU that discards forever would).
TIMEOUT_S = 300


@pytest.fixture(scope="session")
def fmu_path():
    if not FMU.is_file():
        pytest.fail(f"{FMU} does not exist: run tests/python/run.sh (it builds the FMU first)")
    return str(FMU)


@pytest.fixture(scope="session")
def model_description(fmu_path):
    return read_model_description(fmu_path)


@pytest.fixture(scope="session")
def unzipdir(fmu_path, tmp_path_factory):
    target = tmp_path_factory.mktemp("fmu")
    return extract(fmu_path, unzipdir=str(target))


def native_metrics(law):
    """The CLI's metrics of the native 100 s run (computed once, cached in NATIVE_DIR)."""
    out = NATIVE_DIR / law
    path = out / "metrics.json"
    if not path.is_file():
        cargo = shutil.which("cargo") or "cargo"
        subprocess.run([cargo, "run", "--release", "--quiet", "--", "simulate", "--law", law, "--out", str(out)], cwd=ROOT, check=True, stdout=subprocess.DEVNULL)
    return json.loads(path.read_text())[law]


def metrics_of(result):
    """The scenario's figures of merit from an FMU result sampled at every 1 ms step."""
    t = result["time"]
    def at(name, time):
        i = int(np.argmin(np.abs(t - time)))
        assert abs(t[i] - time) < 1e-6, f"no sample at {time} s"
        return float(result[name][i])
    err = result["tracking_error"]
    return {
        "rms_error_mm": float(np.sqrt(np.mean(err ** 2))) * 1e3,
        "max_error_mm": float(np.max(err)) * 1e3,
        "peak_base_translation_mm": float(np.max(np.hypot(result["q_b[1]"], result["q_b[2]"]))) * 1e3,
        "peak_base_rotation_mrad": float(np.max(np.abs(result["q_b[3]"]))) * 1e3,
        "base_energy_40s_J": at("base_energy", 40.0),
        "base_energy_100s_J": at("base_energy", 100.0),
        "base_energy_integral_Js": float(result["base_energy_integral"][-1]),
        "peak_torque_Nm": [float(np.max(np.abs(result[f"tau[{i}]"]))) for i in (1, 2, 3)],
    }


class Master:
    """Drives one instance step by step with times t = n h, as fmpy's simulate_fmu does."""

    def __init__(self, md, unzipdir, name, reals=None, ints=None, stop_time=100.0, h=1e-3):
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.outputs = [v.name for v in md.modelVariables if v.causality == "output"]
        self.h = h
        self.n = 0
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0, stopTime=stop_time)
        self.fmu.enterInitializationMode()
        for k, v in (reals or {}).items():
            self.fmu.setReal([self.vr[k]], [v])
        for k, v in (ints or {}).items():
            self.fmu.setInteger([self.vr[k]], [v])
        self.fmu.exitInitializationMode()

    @property
    def time(self):
        return self.n * self.h

    def run_to(self, t_end, every=1000):
        """Steps to t_end and returns the outputs every `every` steps (and at the end)."""
        rows = []
        n_end = int(round(t_end / self.h))
        while self.n < n_end:
            t = self.n * self.h
            self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=(self.n + 1) * self.h - t)
            self.n += 1
            if self.n % every == 0 or self.n == n_end:
                rows.append(self.read())
        return np.array(rows)

    def read(self):
        return np.array(self.fmu.getReal([self.vr[o] for o in self.outputs]))

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
