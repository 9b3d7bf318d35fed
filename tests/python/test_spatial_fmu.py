"""The spatial arm's FMUs (`fbrms fmu --scenario spatial7`) under fmpy: they validate, and
fmpy's own simulation of the closed loop gives the figures of merit `fbrms simulate
--scenario spatial7` writes."""

import json
import os
import pathlib
import shutil
import subprocess

import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from conftest import ARM_KINDS, LAW_CODE, ROOT, TIMEOUT_S

FMU7_DIR = pathlib.Path(os.environ.get("FBRMS_FMU7_DIR", ROOT / "out" / "fmu-spatial7"))
SECONDS = 10.0


@pytest.mark.parametrize("kind", ARM_KINDS)
def test_every_spatial_fmu_validates(kind):
    path = FMU7_DIR / f"{kind}.fmu"
    assert path.is_file(), f"{path} missing: run tests/python/run.sh"
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    names = {v.name for v in md.modelVariables}
    assert {"q_b[6]", "qd_b[6]", "q_m[7]", "qd_m[7]", "tau[7]"} <= names and "q_m[8]" not in names, kind
    assert "7-joint spatial arm on a 6-DoF spring base" in md.description


POSE = ["mount_x", "mount_y", "mount_z", "mount_rx", "mount_ry", "mount_rz"]
RATE = ["mount_vx", "mount_vy", "mount_vz", "mount_wx", "mount_wy", "mount_wz"]
WRENCH = ["mount_force_x", "mount_force_y", "mount_force_z", "mount_moment_x", "mount_moment_y", "mount_moment_z"]


def test_the_6_dof_station_validates_and_speaks_the_plants_port():
    path = FMU7_DIR / "FBRMS_Station.fmu"
    assert path.is_file(), f"{path} missing: run tests/python/run.sh"
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    by = {v.name: v for v in md.modelVariables}
    assert "(x, y, z, rx, ry, rz)" in md.description
    assert [n for n, v in by.items() if v.causality == "input"] == WRENCH
    # Its own coordinates and rates are outputs too: its continuous states (Model Exchange).
    states = [f"q_station[{i}]" for i in range(1, 7)] + [f"qd_station[{i}]" for i in range(1, 7)]
    assert {n for n, v in by.items() if v.causality == "output"} == set(POSE + RATE + ["station_energy"] + states)
    assert [d.variable.derivative.name for d in md.derivatives] == states and md.modelExchange.providesDirectionalDerivative
    assert {"station.mass", "station.inertia[6]", "station.mount_at.rpy[3]", "K_station[6]", "q_station_start[6]"} <= set(by)
    plant = {v.name: v.causality for v in read_model_description(str(FMU7_DIR / "FBRMS_Plant.fmu")).modelVariables}
    assert all(plant[n] == "input" for n in POSE + RATE) and all(plant[n] == "output" for n in WRENCH)


def test_fmpy_runs_the_6_dof_station_under_a_held_wrench():
    # A constant wrench on a damped module: it settles where its springs balance the
    # wrench's generalized force; a pure force along x alone moves x alone, to F / K.
    path = str(FMU7_DIR / "FBRMS_Station.fmu")
    damping = {f"D_station[{i + 1}]": d for i, d in enumerate([3e4, 3e4, 3e4, 2e5, 2e5, 2e5])}
    result = simulate_fmu(path, stop_time=30.0, step_size=1e-2, start_values={"mount_force_x": 2000.0, **damping}, output=POSE + ["station_energy"], timeout=TIMEOUT_S)
    assert result["mount_x"][-1] == pytest.approx(2000.0 / 8.0e4, rel=1e-9)
    assert max(abs(result[n][-1]) for n in POSE[1:]) < 1e-12
    assert result["station_energy"][-1] == pytest.approx(0.5 * 2000.0**2 / 8.0e4, rel=1e-8)


def native_metrics(law, out):
    cargo = shutil.which("cargo") or "cargo"
    subprocess.run([cargo, "run", "--release", "--quiet", "--", "simulate", "--scenario", "spatial7", "--law", law, "--duration", str(SECONDS), "--out", str(out)], cwd=ROOT, check=True, stdout=subprocess.DEVNULL)
    return json.loads((out / "metrics.json").read_text())[law]


@pytest.mark.parametrize("law", ["none", "lqr", "coupled"])
def test_fmpy_runs_the_spatial_closed_loop_as_fbrms_simulate(law, tmp_path):
    outputs = ["rms_tracking_error", "max_tracking_error", "peak_base_translation", "peak_base_rotation", "base_energy_integral"]
    result = simulate_fmu(str(FMU7_DIR / "FBRMS.fmu"), stop_time=SECONDS, step_size=1e-3, output_interval=SECONDS / 10, start_values={"controller": LAW_CODE[law]}, output=outputs, timeout=TIMEOUT_S)
    native = native_metrics(law, tmp_path / law)
    fmu = {
        "rms_error_mm": result["rms_tracking_error"][-1] * 1e3,
        "max_error_mm": result["max_tracking_error"][-1] * 1e3,
        "peak_base_translation_mm": result["peak_base_translation"][-1] * 1e3,
        "peak_base_rotation_mrad": result["peak_base_rotation"][-1] * 1e3,
    }
    for key, value in fmu.items():
        assert value == pytest.approx(native[key], rel=1e-12), key
