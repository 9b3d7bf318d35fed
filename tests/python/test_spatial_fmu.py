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


def test_the_planar_station_is_not_built_for_a_spatial_arm():
    assert not (FMU7_DIR / "FBRMS_Station.fmu").exists()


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
