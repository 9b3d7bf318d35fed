"""The plant FMU's two interfaces under fmpy: one FBRMS_Plant.fmu validates with both
Model Exchange and Co-Simulation, and fmpy's own CVode integration of the Model Exchange
plant under a held torque agrees with the Co-Simulation plant's RK4 at dt = 1e-4 s to the
solvers' accuracy, for the planar arm and spatial7: the gap is CVode's global error (it
shrinks with CVode's tolerance; RK4's error at 1e-4 s is below 1e-12, halving dt moves
nothing at 1e-12)."""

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
# What the comparison measured (max |x_ME - x_CS| over the states at the 0.01 s output
# points, states of order 1 rad): at CVode's relative tolerance 1e-10, planar 9.95e-8,
# spatial7 1.01e-7 (CVode's global error: its gap to itself at 1e-12 is the same); at 1e-12,
# planar 1.88e-9, spatial7 1.26e-9. The bounds keep a factor of 3 to 5.
AGREEMENT = {1e-10: 3e-7, 1e-12: 1e-8}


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
    cs = simulate_fmu(path, fmi_type="CoSimulation", stop_time=SECONDS, step_size=DT, output_interval=DT, start_values={**held, "dt": DT}, output=names, timeout=TIMEOUT_S)
    assert cs["time"][-1] == pytest.approx(SECONDS)
    moved = max(np.max(np.abs(cs[n] - cs[n][0])) for n in names)
    assert moved > 1e-2, f"the held torque moves the arm ({moved})"
    gaps = {}
    for rtol, bound in AGREEMENT.items():
        me = simulate_fmu(path, fmi_type="ModelExchange", solver="CVode", relative_tolerance=rtol, stop_time=SECONDS, output_interval=0.01, start_values=held, output=names, timeout=TIMEOUT_S)
        assert me["time"][-1] == pytest.approx(SECONDS)
        # The CS samples at the ME output points (every 100th step).
        at = np.searchsorted(cs["time"], me["time"] - 1e-9)
        assert np.allclose(cs["time"][at], me["time"], atol=1e-9)
        gaps[rtol] = max(np.max(np.abs(me[n] - cs[n][at])) for n in names)
        print(f"{arm}: CVode rtol {rtol:g}: max |x_ME - x_CS| = {gaps[rtol]:.3g} over {SECONDS} s (states move by {moved:.3g})")
        assert gaps[rtol] < bound, f"{arm}: Model Exchange (CVode, rtol {rtol}) and Co-Simulation differ by {gaps[rtol]}"
    assert gaps[1e-12] < 0.1 * gaps[1e-10], f"{arm}: the gap is the ME solver's error, so it shrinks with its tolerance: {gaps}"


# The closed loop (FBRMS.fmu): the sampled-data controller as time events at t_start + k dt.
LOOP = {"planar": FMU_DIR / "FBRMS.fmu", "spatial7": FMU7_DIR / "FBRMS.fmu"}
LAW_CODES = {"NONE": 0, "MBDF": 1, "BEDP": 2, "LQR": 3, "COUPLED": 4}
LOOP_SECONDS = {"planar": 1.0, "spatial7": 0.3}
# What the comparison measured, max |x_ME - x_CS| over the states at the 0.01 s output
# points at CVode's relative tolerance 1e-12: planar 7.5e-9 to 9.8e-9, spatial7 2.5e-9 to
# 6.0e-9 over the five laws (CVode's error: at 1e-10 planar LQR's is 1.84e-7, spatial7's
# 8.6e-8); the bound keeps a factor of 10.
LOOP_AGREEMENT = 1e-7


@pytest.mark.parametrize("arm", LOOP)
def test_one_closed_loop_fmu_validates_with_both_interfaces(arm):
    path = LOOP[arm]
    assert path.is_file(), f"{path} missing: run tests/python/run.sh"
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert md.modelExchange is not None and md.coSimulation is not None
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier == "FBRMS", "one binary"
    joints = len(TORQUE[arm])
    base = 3 if arm == "planar" else 6
    names = states(md)
    assert len(names) == 2 * (base + joints) and md.numberOfEventIndicators == 0
    assert names[:base] == [f"q_b[{i + 1}]" for i in range(base)] and names[-1] == f"qd_m[{joints}]"


@pytest.mark.parametrize("arm", LOOP)
@pytest.mark.parametrize("law", LAW_CODES)
def test_closed_loop_model_exchange_under_cvode_is_the_co_simulation(arm, law):
    path = str(LOOP[arm])
    md = read_model_description(path)
    names = states(md)
    seconds = LOOP_SECONDS[arm]
    start = {"controller": LAW_CODES[law], "dt": DT}
    outputs = names + ["tau[1]", "base_energy_integral", "rms_tracking_error"]
    cs = simulate_fmu(path, fmi_type="CoSimulation", stop_time=seconds, step_size=DT, output_interval=DT, start_values=start, output=outputs, timeout=TIMEOUT_S)
    me = simulate_fmu(path, fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-12, stop_time=seconds, output_interval=0.01, start_values=start, output=outputs, timeout=TIMEOUT_S)
    assert cs["time"][-1] == pytest.approx(seconds) and me["time"][-1] == pytest.approx(seconds)
    moved = max(np.max(np.abs(cs[n] - cs[n][0])) for n in names)
    assert moved > 1e-4, f"the loop moves ({moved})"
    # fmpy records an event's time twice (before and after the event): the states agree at
    # both; compare every ME point with the CS sample at its time.
    at = np.searchsorted(cs["time"], me["time"] - 1e-9)
    assert np.allclose(cs["time"][at], me["time"], atol=1e-9)
    gap = max(np.max(np.abs(me[n] - cs[n][at])) for n in names)
    # The metrics are sampled at the events, the co-simulation's samples: compared after
    # the event at the last output point before the stop time (fmpy ends on the stop time
    # without its event).
    t_cmp = me["time"][-1] - 0.01
    i_me = np.nonzero(np.abs(me["time"] - t_cmp) < 1e-9)[0][-1]
    i_cs = np.nonzero(np.abs(cs["time"] - t_cmp) < 1e-9)[0][-1]
    metrics_gap = {m: abs(me[m][i_me] - cs[m][i_cs]) for m in ("base_energy_integral", "rms_tracking_error")}
    print(f"{arm} {law}: CVode rtol 1e-12 vs RK4 dt {DT:g} over {seconds} s: max |x_ME - x_CS| = {gap:.3g} (states move by {moved:.3g}); metrics' gaps {metrics_gap}, of {cs['rms_tracking_error'][i_cs]:.3g} m and {cs['base_energy_integral'][i_cs]:.3g} J s")
    assert gap < LOOP_AGREEMENT, f"{arm} {law}: Model Exchange (CVode) and Co-Simulation differ by {gap}"
    # The metrics' gaps are the states' (the same samples of states that differ by `gap`).
    assert all(g < 10 * gap for g in metrics_gap.values()), metrics_gap
