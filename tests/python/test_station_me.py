"""Plant and station integrated as one ODE by a master of ours over their Model Exchange
interfaces (examples/python/station_me.py: fmpy's FMU2Model, scipy's solve_ivp, the mount
and its force passed inside every derivative evaluation).

- The passive system (arm torque zero, no damping) keeps its energy to the solver's
  tolerance: the drift falls with the tolerance, far below the Co-Simulation exchange's
  first-order drift (the README's table: 4.9e-3 over 4 s at 8 ms, 2.4e-3 at 4 ms).
- The station example (controller sampled every 1 ms, its torque held) agrees with a
  Co-Simulation master in the limit of small exchange steps: the gap to the one-ODE run
  halves with the exchange step (first order) and is small at the finest.
The measured figures go to out/station/model_exchange.json."""

import json
import math
import os
import pathlib
import sys

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from conftest import FMU_DIR, ROOT

sys.path.insert(0, str(ROOT / "examples" / "python"))
import station_me  # noqa: E402

OUT = ROOT / "out" / "station"
FIGURES = {}
SECONDS = 4.0


@pytest.fixture(scope="module", autouse=True)
def write_figures():
    yield
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "model_exchange.json").write_text(json.dumps(FIGURES, indent=2))


def test_the_station_fmu_validates_with_both_interfaces():
    path = FMU_DIR / "FBRMS_Station.fmu"
    assert path.is_file(), f"{path} missing: run tests/python/run.sh"
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier == "FBRMS_Station"
    assert md.modelExchange.providesDirectionalDerivative and not md.coSimulation.providesDirectionalDerivative
    assert [d.variable.derivative.name for d in md.derivatives] == [f"q_station[{i}]" for i in (1, 2, 3)] + [f"qd_station[{i}]" for i in (1, 2, 3)]


def test_the_passive_system_as_one_ode_keeps_its_energy_to_the_solvers_tolerance(tmp_path):
    drifts = {}
    for rtol in (1e-6, 1e-8, 1e-10):
        drift, evaluations, e0 = station_me.passive_energy(FMU_DIR, SECONDS, rtol, workdir=tmp_path)
        drifts[rtol] = drift
        print(f"rtol {rtol:g}: relative energy drift {drift:.3e} over {SECONDS} s, {evaluations} evaluations")
        # At rest the energy is all in the springs (as in test_station.py).
        k_b, k_s = [1748.0, 751.0, 39321.0], [8.0e4, 6.0e4, 5.0e5]
        springs = 0.5 * sum(k * q * q for k, q in zip(k_b, station_me.BASE_DEFLECTION)) + 0.5 * sum(k * q * q for k, q in zip(k_s, station_me.STATION_POSE))
        assert e0 == pytest.approx(springs, rel=1e-12)
    FIGURES["passive_energy"] = {"seconds": SECONDS, "solver": "DOP853", "relative_drift_by_rtol": {f"{k:g}": v for k, v in drifts.items()}}
    # The solver's tolerance sets the drift: two orders of tolerance, at least one of drift.
    assert drifts[1e-8] < 0.1 * drifts[1e-6] and drifts[1e-10] < 0.1 * drifts[1e-8], drifts
    assert drifts[1e-10] < 1e-8, drifts
    # Against the Co-Simulation exchange's 4.9e-3 at 8 ms (README): no exchange error at all.
    assert drifts[1e-6] < 1e-4, drifts


# The 6-DoF pair: spatial7's plant on the 6-DoF station, released from the deflections of
# test_station_spatial7.py's passive case (both undamped, the arm's torque zero).
FMU7_DIR = pathlib.Path(os.environ.get("FBRMS_FMU7_DIR", ROOT / "out" / "fmu-spatial7"))
PASSIVE_6DOF = {
    "plant": {f"q_b_start[{i + 1}]": v for i, v in enumerate([0.01, 0.01, 0.01, 0.001, 0.001, 0.001])},
    "station": {f"q_station_start[{i + 1}]": v for i, v in enumerate([0.004, -0.002, 0.003, 0.0008, -0.0005, 0.0008])},
}
SECONDS_6DOF = 2.0


def test_the_passive_6_dof_system_as_one_ode_keeps_its_energy_to_the_solvers_tolerance(tmp_path):
    """As the planar pair: the spatial7 plant and the 6-DoF station as one ODE, 26 + 12
    states; the drift is the solver's (the Co-Simulation run of test_station_spatial7.py
    drifts to first order in the exchange step instead)."""
    for name in ("FBRMS_Plant.fmu", "FBRMS_Station.fmu"):
        assert (FMU7_DIR / name).is_file(), f"{FMU7_DIR / name} missing: run tests/python/run.sh"
    drifts = {}
    for rtol in (1e-6, 1e-8, 1e-10):
        drift, evaluations, e0 = station_me.passive_energy(FMU7_DIR, SECONDS_6DOF, rtol, workdir=tmp_path, start=PASSIVE_6DOF)
        drifts[rtol] = drift
        print(f"6-DoF, rtol {rtol:g}: relative energy drift {drift:.3e} over {SECONDS_6DOF} s, {evaluations} evaluations")
        assert e0 > 0.0
    FIGURES["passive_energy_6dof"] = {"seconds": SECONDS_6DOF, "solver": "DOP853", "relative_drift_by_rtol": {f"{k:g}": v for k, v in drifts.items()}}
    assert drifts[1e-8] < 0.1 * drifts[1e-6] and drifts[1e-10] < 0.1 * drifts[1e-8], drifts
    assert drifts[1e-10] < 1e-8, drifts
    assert drifts[1e-6] < 1e-4, drifts


def test_the_station_example_is_the_co_simulation_run_in_the_limit_of_small_exchange_steps(tmp_path):
    period, seconds = 1e-3, 2.0
    me = station_me.example_me(FMU_DIR, seconds, period, 1e-10, workdir=tmp_path)
    # The one-ODE run's own error: against steps eight times shorter at a tighter tolerance.
    me_fine = station_me.example_me(FMU_DIR, seconds, period, 1e-12, workdir=tmp_path, max_step=period / 8)
    assert np.max(np.abs(me[:, 0])) > 1e-6, "the arm moves the station"
    exchanges = [1, 2, 4, 8]
    gaps = [station_me.relative_distance(station_me.example_cs(FMU_DIR, seconds, period, m, workdir=tmp_path), me) for m in exchanges]
    solver = station_me.relative_distance(me, me_fine)
    orders = [math.log(a / b, 2) for a, b in zip(gaps, gaps[1:])]
    FIGURES["example"] = {"seconds": seconds, "controller_period_s": period, "exchange_steps_s": [period / m for m in exchanges], "relative_gap_to_one_ode": gaps, "observed_orders": orders, "one_ode_vs_finer_steps": solver}
    print(f"gaps {gaps}, orders {orders}, ME solver's own {solver:.2e}")
    # First order in the exchange step: the gap halves as the step halves.
    for order in orders:
        assert 0.9 < order < 1.1, (gaps, orders)
    # The one-ODE run is the limit: its own solver error is far below the finest gap.
    assert solver < 1e-2 * gaps[-1], (solver, gaps)


def test_the_3d_station_example_is_the_co_simulation_run_in_the_limit_of_small_exchange_steps(tmp_path):
    """As the planar example, for spatial7's controller, plant and the 6-DoF station: the
    Co-Simulation run's gap to the one-ODE run is first order in the exchange step and the
    one-ODE run's own solver error is far below the finest gap (every one of the station's
    six pose coordinates, relative to its peak)."""
    period, seconds = 1e-3, 1.0
    me = station_me.example_me(FMU7_DIR, seconds, period, 1e-10, workdir=tmp_path)
    me_fine = station_me.example_me(FMU7_DIR, seconds, period, 1e-12, workdir=tmp_path, max_step=period / 8)
    assert me.shape[1] == 6
    print("6-DoF: peak of each pose coordinate", np.max(np.abs(me), axis=0))
    assert np.min(np.max(np.abs(me), axis=0)) > 1e-9, "the arm moves the station in every coordinate"
    exchanges = [1, 2, 4, 8]
    gaps = [station_me.relative_distance(station_me.example_cs(FMU7_DIR, seconds, period, m, workdir=tmp_path), me) for m in exchanges]
    solver = station_me.relative_distance(me, me_fine)
    orders = [math.log(a / b, 2) for a, b in zip(gaps, gaps[1:])]
    FIGURES["example_6dof"] = {"seconds": seconds, "controller_period_s": period, "exchange_steps_s": [period / m for m in exchanges], "relative_gap_to_one_ode": gaps, "observed_orders": orders, "one_ode_vs_finer_steps": solver}
    print(f"6-DoF: gaps {gaps}, orders {orders}, ME solver's own {solver:.2e}")
    for order in orders:
        assert 0.9 < order < 1.1, (gaps, orders)
    assert solver < 1e-2 * gaps[-1], (solver, gaps)
