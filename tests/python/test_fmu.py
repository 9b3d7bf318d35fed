"""The FMU as a strict FMI 2.0 importer (fmpy 0.3) sees it, against the native library."""

import math
import subprocess
import sys

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from conftest import LAW_CODE, LAWS, TIMEOUT_S, Master, metrics_of, native_metrics

OUTPUTS = ["tracking_error", "q_b[1]", "q_b[2]", "q_b[3]", "base_energy", "base_energy_integral", "tau[1]", "tau[2]", "tau[3]", "x_E", "y_E", "x_ref", "y_ref", "F_ext[1]", "redundancy_health"]


def simulate(fmu_path, stop_time=100.0, **kwargs):
    return simulate_fmu(fmu_path, stop_time=stop_time, step_size=1e-3, output_interval=1e-3, output=OUTPUTS, timeout=TIMEOUT_S, **kwargs)


def test_validate_fmu_finds_no_problem(fmu_path):
    assert validate_fmu(fmu_path) == []


@pytest.fixture(scope="module")
def fmu_runs(fmu_path):
    return {law: simulate(fmu_path, start_values={"controller": LAW_CODE[law]}) for law in LAWS}


@pytest.mark.parametrize("law", LAWS)
def test_each_law_matches_the_native_run(fmu_runs, law):
    result = fmu_runs[law]
    assert result["time"][-1] == pytest.approx(100.0, abs=1e-9), "the run must reach 100 s"
    assert len(result) == 100001, "one sample per 1 ms step, t = 0 included, as the native metrics"
    fmu = metrics_of(result)
    native = native_metrics(law)
    for key, value in fmu.items():
        expected = native[key]
        for a, b in zip(np.atleast_1d(value), np.atleast_1d(expected)):
            assert math.isclose(a, b, rel_tol=1e-9), f"{law} {key}: FMU {a!r} native {b!r}"


def test_laws_differ_as_the_paper_says(fmu_runs):
    integral = {law: fmu_runs[law]["base_energy_integral"][-1] for law in LAWS}
    assert integral["lqr"] < integral["bedp"] < integral["mbdf"], integral
    assert integral["coupled"] < integral["none"], "COUPLED (beyond the paper) shakes the base less than doing nothing"
    for law in LAWS:
        assert np.sqrt(np.mean(fmu_runs[law]["tracking_error"] ** 2)) < 1e-3, "all laws track well under a millimetre (RMS)"


def test_start_values_change_the_result_as_expected(fmu_path, fmu_runs):
    still = simulate(fmu_path, stop_time=10.0, start_values={"A_x": 0.0, "A_y": 0.0})
    assert np.max(np.abs(still["q_b[1]"])) < 1e-12, "no path, no reaction: the base stays at rest"
    assert np.max(still["tracking_error"]) < 1e-12
    half = simulate(fmu_path, stop_time=40.0, start_values={"A_x": 0.15, "A_y": 0.4})
    full = fmu_runs["lqr"]
    peak = lambda r, n: np.max(np.hypot(r["q_b[1]"][:n], r["q_b[2]"][:n]))
    ratio = peak(half, 40001) / peak(full, 40001)
    # The reaction grows with the path's accelerations (amplitude) and its centripetal terms (amplitude squared).
    assert 0.1 < ratio < 0.6, f"half the figure-eight, well under half the base deflection (ratio {ratio})"
    assert half["x_ref"][0] == full["x_ref"][0], "the figure-eight stays centred on the initial tip"
    damped = simulate(fmu_path, stop_time=100.0, start_values={"controller": 0, "D_b[1]": 300.0, "D_b[2]": 300.0, "D_b[3]": 3000.0})
    undamped = fmu_runs["none"]
    assert damped["base_energy_integral"][-1] < 0.5 * undamped["base_energy_integral"][-1], "base damping drains the base energy"


def test_fmu_state_restore_is_bitwise(model_description, unzipdir):
    m = Master(model_description, unzipdir, "state")
    m.run_to(50.0)
    state = m.fmu.getFMUstate()
    first = m.run_to(60.0)
    m.fmu.setFMUstate(state)
    m.n = 50000
    assert m.read().tobytes() != first[-1].tobytes()
    again = m.run_to(60.0)
    assert again.tobytes() == first.tobytes(), "the continuation after a restore must be bitwise the same"
    m.fmu.freeFMUstate(state)
    m.close()


def test_serialized_state_continues_in_another_instance(model_description, unzipdir):
    a = Master(model_description, unzipdir, "a", ints={"controller": 3})
    a.run_to(50.0)
    blob = a.fmu.serializeFMUstate(a.fmu.getFMUstate())
    expected = a.run_to(60.0)
    b = Master(model_description, unzipdir, "b", ints={"controller": 0}, reals={"Kp": 80.0})
    state = b.fmu.deSerializeFMUstate(blob)
    b.fmu.setFMUstate(state)
    b.n = 50000
    got = b.run_to(60.0)
    assert got.tobytes() == expected.tobytes()
    with pytest.raises(Exception):
        b.fmu.deSerializeFMUstate(blob[:-1])
    with pytest.raises(Exception):
        b.fmu.deSerializeFMUstate(b"\0" * len(blob))
    a.close()
    b.close()


def figure_eight(t, center, a_x=0.3, a_y=0.8, period=40.0):
    """The scenario's reference, position, velocity and acceleration (SCENARIO.md)."""
    u = np.clip(t / period, 0.0, 1.0)
    inside = (t > 0) & (t < period)
    s = u ** 3 * (10 - 15 * u + 6 * u ** 2)
    ds = np.where(inside, 30 * u ** 2 * (1 - 2 * u + u ** 2) / period, 0.0)
    dds = np.where(inside, 60 * u * (1 - 3 * u + 2 * u ** 2) / period ** 2, 0.0)
    out = []
    for amplitude, omega, c in ((a_x, 4 * np.pi, center[0]), (a_y, 2 * np.pi, center[1])):
        sin, cos = np.sin(omega * s), np.cos(omega * s)
        out.append((c + amplitude * sin, amplitude * omega * cos * ds, amplitude * omega * (cos * dds - omega * sin * ds ** 2)))
    (x, vx, ax), (y, vy, ay) = out
    return x, y, vx, vy, ax, ay


def test_external_reference_reproduces_the_internal_one(fmu_path, fmu_runs):
    internal = fmu_runs["lqr"]
    center = (internal["x_ref"][0], internal["y_ref"][0])
    t = np.arange(0, 100001) * 1e-3
    x, y, vx, vy, ax, ay = figure_eight(t, center)
    assert np.max(np.abs(x - internal["x_ref"])) < 1e-12, "the Python figure-eight is the library's"
    signals = np.array(list(zip(t, x, y, vx, vy, ax, ay)), dtype=[("time", np.float64)] + [(n, np.float64) for n in ("x_d", "y_d", "vx_d", "vy_d", "ax_d", "ay_d")])
    external = simulate(fmu_path, input=signals, start_values={"reference_source": 1, "controller": 3})
    # Co-simulation holds inputs over a step: the outputs at t + h still see the reference
    # set at t (fmpy sets the next one after sampling). The motion is the same, so compare
    # states, and the tracking error against the reference at each sample's own time.
    error = np.hypot(external["x_E"] - x, external["y_E"] - y)
    assert np.max(np.abs(error - internal["tracking_error"])) < 1e-9
    assert math.isclose(np.sqrt(np.mean(error ** 2)), np.sqrt(np.mean(internal["tracking_error"] ** 2)), rel_tol=1e-6)
    for name in ("q_b[1]", "q_b[2]", "q_b[3]"):
        assert np.max(np.abs(external[name] - internal[name])) < 1e-9 * np.max(np.abs(internal[name])), name
    assert math.isclose(external["base_energy_integral"][-1], internal["base_energy_integral"][-1], rel_tol=1e-6)


def test_a_static_base_force_deflects_the_spring_by_f_over_k(fmu_path):
    k_x, k_y = 1748.0, 751.0
    force_x, force_y = 17.48, -7.51
    # The tip held still, the base given some damping so it settles: the plant alone says
    # that at rest the spring carries the whole force, q_b = F / K_b, and the arm none.
    start = {"A_x": 0.0, "A_y": 0.0, "controller": 0, "D_b[1]": 300.0, "D_b[2]": 300.0, "D_b[3]": 3000.0, "F_base_x": force_x, "F_base_y": force_y}
    result = simulate(fmu_path, stop_time=80.0, start_values=start)
    assert result["q_b[1]"][-1] == pytest.approx(force_x / k_x, rel=2e-3)
    assert result["q_b[2]"][-1] == pytest.approx(force_y / k_y, rel=2e-3)
    # The last of the transient is the slow self-motion settling; it keeps shrinking.
    gap = lambda i: abs(result["q_b[2]"][i] - force_y / k_y)
    assert gap(-1) < 0.5 * gap(40000)
    assert abs(result["q_b[3]"][-1]) < 5e-6, "a force at the root has no moment about it"
    assert abs(result["F_ext[1]"][-1]) < 1e-3 * force_x, "at rest the arm pushes (almost) no more on the base"
    # Released at zero deflection, the lightly damped spring overshoots the static deflection.
    assert np.max(result["q_b[1]"]) > 1.2 * force_x / k_x


# fmpy formats log messages through a native proxy that keeps the last Python logger in a
# process-wide static; once that logger is garbage collected, the next FMU that logs in the
# same process jumps into freed memory. A custom logger therefore runs in its own process.
REFUSAL_SCRIPT = """
import sys
from fmpy import simulate_fmu
messages = []
def logger(env, name, status, category, message):
    messages.append(message.decode())
try:
    simulate_fmu(sys.argv[1], stop_time=0.01, step_size=1e-3, start_values={"m_base": -1.0}, logger=logger, timeout=float(sys.argv[2]))
    print("ACCEPTED")
except Exception as e:
    print("REFUSED", type(e).__name__)
for m in messages:
    print("LOG", m)
"""


def test_bad_start_value_is_refused_with_a_logged_reason(fmu_path):
    run = subprocess.run([sys.executable, "-c", REFUSAL_SCRIPT, str(fmu_path), str(TIMEOUT_S)], capture_output=True, text=True, timeout=TIMEOUT_S)
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert lines and lines[0].startswith("REFUSED"), run.stdout
    assert any(line.startswith("LOG") and "m_base" in line for line in lines), run.stdout


def test_a_run_that_cannot_go_on_stops_early_with_finite_outputs(fmu_path):
    # A reference 3 m beyond reach: the FMU discards the step and reports termination, so
    # fmpy ends the run at the last good time instead of repeating the step forever.
    result = simulate(fmu_path, stop_time=20.0, start_values={"reference_source": 1, "x_d": 9.0, "y_d": 0.0})
    assert result["time"][-1] < 20.0
    for name in OUTPUTS:
        assert np.all(np.isfinite(result[name])), name
