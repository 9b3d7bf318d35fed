"""Shared fixtures: the FMU under test, the native metrics from the CLI, and a small
master that drives the FMU step by step through fmpy's FMU2Slave."""

import json
import os
import pathlib
import shutil
import subprocess

import sys

import numpy as np
import pytest
from fmpy import extract, read_model_description

ROOT = pathlib.Path(__file__).resolve().parents[2]
# The example's co-simulation master is what the tests drive the FMUs with.
sys.path.insert(0, str(ROOT / "examples" / "python"))
import cosim  # noqa: E402
FMU = pathlib.Path(os.environ.get("FBRMS_FMU", ROOT / "out" / "fmu" / "FBRMS.fmu"))
# The FMUs of the default arm, of the 4-link arm of examples/params/four_links.json, and of
# the default arm with the law none (for libcosim, which cannot set the law's enumeration).
FMU_DIR = FMU.parent
FOUR_LINKS_PARAMS = ROOT / "examples" / "params" / "four_links.json"
FMU4_DIR = pathlib.Path(os.environ.get("FBRMS_FMU4_DIR", ROOT / "out" / "fmu4"))
FMU_NONE_DIR = pathlib.Path(os.environ.get("FBRMS_FMU_NONE_DIR", ROOT / "out" / "fmu-none"))
NATIVE_DIR = pathlib.Path(os.environ.get("FBRMS_NATIVE_DIR", ROOT / "out" / "fmu-native"))
KINDS = ["FBRMS", "FBRMS_Controller", "FBRMS_Plant", "FBRMS_Station"]
# The kinds sized by the arm (the station knows it only through the mount port).
ARM_KINDS = KINDS[:3]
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


def native_metrics(law, params=None):
    """The CLI's metrics of the native 100 s run, of the default arm or of a parameter file
    (computed once, cached in NATIVE_DIR)."""
    out = NATIVE_DIR / (law if params is None else f"{pathlib.Path(params).stem}-{law}")
    path = out / "metrics.json"
    if not path.is_file():
        cargo = shutil.which("cargo") or "cargo"
        extra = [] if params is None else ["--params", str(params)]
        subprocess.run([cargo, "run", "--release", "--quiet", "--", "simulate", "--law", law, "--out", str(out)] + extra, cwd=ROOT, check=True, stdout=subprocess.DEVNULL)
    return json.loads(path.read_text())[law]


def metrics_of(result, links=3):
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
        "peak_torque_Nm": [float(np.max(np.abs(result[f"tau[{i}]"]))) for i in range(1, links + 1)],
    }


class Master:
    """Drives one instance step by step with times t = n h, as fmpy's simulate_fmu does."""

    def __init__(self, md, unzipdir, name, reals=None, ints=None, stop_time=100.0, h=1e-3):
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.outputs = [v.name for v in md.modelVariables if v.causality == "output"]
        self.h = h
        self.n = 0
        self.fmu = cosim.start(md, unzipdir, name, stop_time, reals, ints)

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
