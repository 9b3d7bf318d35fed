"""The plant FMU's two interfaces under fmpy: one FBRMS_Plant.fmu validates with both
Model Exchange and Co-Simulation, and fmpy's own CVode integration of the Model Exchange
plant (relative tolerance 1e-10) under a held torque agrees with the Co-Simulation plant's
RK4 at dt = 1e-4 s to the solvers' accuracy, for the planar arm and spatial7."""

import os
import pathlib

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from conftest import FMU_DIR, ROOT, TIMEOUT_S

FMU7_DIR = pathlib.Path(os.environ.get("FBRMS_FMU7_DIR", ROOT / "out" / "fmu-spatial7"))
PLANT = {"planar": FMU_DIR / "FBRMS_Plant.fmu", "spatial7": FMU7_DIR / "FBRMS_Plant.fmu"}
# A torque held on every joint (N m), from rest at the start posture; small enough that
# the base stays well inside the divergence bounds over the span.
TORQUE = {"planar": [2.0, -1.0, 0.5], "spatial7": [1.0, -0.5, 0.3, 0.2, -0.2, 0.1, 0.05]}
SECONDS = 2.0
DT = 1e-4
# What the comparison measured (max |x_ME - x_CS| over the states at 0.01 s output points):
# planar 2.3e-10, spatial7 4.6e-10, against states of order 0.1 to 1; both solvers' errors
# (CVode's relative 1e-10, RK4's O(dt^4)) are below this bound, anything wrong is far above.
AGREEMENT = 5e-8


def states(md):
    """The continuous states in fmi2GetContinuousStates' order: the variables the
    ModelStructure's derivatives name."""
    return [d.variable.derivative.name for d in md.derivatives]


@pytest.mark.parametrize("arm", PLANT)
def test_one_plant_fmu_validates_with_both_interfaces(arm):
    path = PLANT[arm]
    assert path.is_file(), f"{path} missing: run tests/python/run.sh"
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert md.modelExchange is not None and md.coSimulation is not None
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier == "FBRMS_Plant", "one binary"
    joints = len(TORQUE[arm])
    base = 3 if arm == "planar" else 6
    names = states(md)
    assert len(names) == 2 * (base + joints) and md.numberOfEventIndicators == 0
    assert names[:base] == [f"q_b[{i + 1}]" for i in range(base)] and names[-1] == f"qd_m[{joints}]"
    assert [d.variable.name for d in md.derivatives][0] == "der(q_b[1])"


@pytest.mark.parametrize("arm", PLANT)
def test_model_exchange_under_cvode_is_the_co_simulation_plant(arm):
    path = str(PLANT[arm])
    md = read_model_description(path)
    names = states(md)
    held = {f"tau[{i + 1}]": t for i, t in enumerate(TORQUE[arm])}
    me = simulate_fmu(path, fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-10, stop_time=SECONDS, output_interval=0.01, start_values=held, output=names, timeout=TIMEOUT_S)
    cs = simulate_fmu(path, fmi_type="CoSimulation", stop_time=SECONDS, step_size=DT, output_interval=DT, start_values={**held, "dt": DT}, output=names, timeout=TIMEOUT_S)
    assert me["time"][-1] == pytest.approx(SECONDS) and cs["time"][-1] == pytest.approx(SECONDS)
    # The CS samples at the ME output points (every 100th step).
    at = np.searchsorted(cs["time"], me["time"] - 1e-9)
    assert np.allclose(cs["time"][at], me["time"], atol=1e-9)
    moved = max(np.max(np.abs(cs[n] - cs[n][0])) for n in names)
    assert moved > 1e-2, f"the held torque moves the arm ({moved})"
    worst = max(np.max(np.abs(me[n] - cs[n][at])) for n in names)
    print(f"{arm}: max |x_ME - x_CS| = {worst:.3g} over {SECONDS} s (states move by {moved:.3g})")
    assert worst < AGREEMENT, f"{arm}: Model Exchange and Co-Simulation differ by {worst}"
