"""Controller and plant FMUs under fmpy's FMU2Slave: a Gauss-Seidel master reproduces the
closed loop FBRMS.fmu over the 100 s scenario for all four laws, a Jacobi master's
one-step torque delay is measured, and the 4-link FMUs built from a parameter file
validate and run the scenario."""

import json
import math
import pathlib

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from conftest import ARM_KINDS, FMU4_DIR, FMU_DIR, FOUR_LINKS_PARAMS, KINDS, LAW_CODE, LAWS, TIMEOUT_S, cosim, metrics_of, native_metrics

RECORD_3 = cosim.RECORD
RECORD_4 = ("q_b[1]", "q_b[2]", "q_b[3]", "q_m[1]", "q_m[2]", "q_m[3]", "q_m[4]", "tau[1]", "tau[2]", "tau[3]", "tau[4]", "tracking_error", "base_energy")


@pytest.mark.parametrize("directory", [FMU_DIR, FMU4_DIR], ids=["three_links", "four_links"])
@pytest.mark.parametrize("kind", KINDS)
def test_every_fmu_validates(directory, kind):
    path = pathlib.Path(directory) / f"{kind}.fmu"
    assert path.is_file(), f"{path} missing: run tests/python/run.sh"
    assert validate_fmu(str(path)) == []


def test_the_four_link_fmus_are_sized_by_the_parameter_file():
    from fmpy import read_model_description
    params = json.loads(FOUR_LINKS_PARAMS.read_text())
    for kind in ARM_KINDS:
        md = read_model_description(str(FMU4_DIR / f"{kind}.fmu"))
        names = {v.name: v for v in md.modelVariables}
        assert "tau[4]" in names and "tau[5]" not in names, kind
        assert "q_m[4]" in names and "m_link[4]" in names, kind
        assert float(names["m_link[4]"].start) == params["system"]["links"][3]["mass"], "the file's values are the start values"
        default = read_model_description(str(FMU_DIR / f"{kind}.fmu"))
        assert md.guid != default.guid and md.coSimulation.modelIdentifier == kind
    md = read_model_description(str(FMU4_DIR / "FBRMS.fmu"))
    assert float({v.name: v for v in md.modelVariables}["relative_rank_cutoff"].start) == params["relative_rank_cutoff"]


# The paper's four laws: COUPLED's pair is checked bit for bit in tests/fmi_split.rs, and its
# E_b(100 s) of 1e-14 J makes the Jacobi table's relative figures meaningless.
SPLIT_LAWS = LAWS[:4]


@pytest.fixture(scope="module")
def closed_loop_runs():
    return {law: cosim.run_closed_loop(FMU_DIR, law, 100.0, record=RECORD_3) for law in SPLIT_LAWS}


@pytest.fixture(scope="module")
def gauss_seidel_runs():
    return {law: cosim.run_split(FMU_DIR, law, cosim.GAUSS_SEIDEL, 100.0, record=RECORD_3) for law in SPLIT_LAWS}


@pytest.mark.parametrize("law", SPLIT_LAWS)
def test_gauss_seidel_controller_and_plant_reproduce_the_closed_loop(closed_loop_runs, gauss_seidel_runs, law):
    (closed, closed_final), (split, split_final) = closed_loop_runs[law], gauss_seidel_runs[law]
    assert len(split["tau[1]"]) == 100000, "one sample per 1 ms step over 100 s"
    # The same torques held over the same steps, and so the same states, to 1e-12 relative.
    assert cosim.largest_relative_difference(split, closed) <= 1e-12
    for name, value in split_final.items():
        assert math.isclose(value, closed_final[name], rel_tol=1e-12, abs_tol=1e-300), name
    # And the plant ends where the native run does (test_fmu.py checks the closed loop's
    # figures against the native ones).
    fig, native = cosim.figures(split, split_final), native_metrics(law)
    assert math.isclose(fig["base_energy_end_J"], native["base_energy_100s_J"], rel_tol=1e-9)
    assert math.isclose(fig["base_energy_40s_J"], native["base_energy_40s_J"], rel_tol=1e-9)


def test_a_jacobi_master_delays_each_torque_by_one_step(gauss_seidel_runs):
    """The one-step delay of a Jacobi master, measured over the 100 s scenario. Written to
    out/fmu/jacobi_delay.json (the README's table)."""
    table = {}
    for law in SPLIT_LAWS:
        jacobi, jacobi_final = cosim.run_split(FMU_DIR, law, cosim.JACOBI, 100.0, record=RECORD_3)
        split, split_final = gauss_seidel_runs[law]
        gs, jac = cosim.figures(split, split_final), cosim.figures(jacobi, jacobi_final)
        table[law] = {"gauss_seidel": gs, "jacobi": jac, "largest_state_difference": max(float(np.max(np.abs(jacobi[q] - split[q]))) for q in ("q_b[1]", "q_b[2]", "q_b[3]"))}
        # The delay changes the run, a little: the laws still track well under a millimetre,
        # and the figures move by a few per cent at most.
        assert table[law]["largest_state_difference"] > 0.0
        assert jac["rms_error_mm"] < 1.0
        for key in ("rms_error_mm", "base_energy_integral_Js"):
            assert abs(jac[key] / gs[key] - 1.0) < 0.05, (law, key, gs[key], jac[key])
    (FMU_DIR / "jacobi_delay.json").write_text(json.dumps(table, indent=2))


FOUR_LINK_LAWS = ["mbdf", "bedp", "lqr"]


@pytest.fixture(scope="module")
def four_link_runs():
    output = ["tracking_error", "q_b[1]", "q_b[2]", "q_b[3]", "base_energy", "base_energy_integral"] + [f"tau[{i}]" for i in range(1, 5)]
    return {law: simulate_fmu(str(FMU4_DIR / "FBRMS.fmu"), stop_time=100.0, step_size=1e-3, output_interval=1e-3, output=output, start_values={"controller": LAW_CODE[law]}, timeout=TIMEOUT_S) for law in FOUR_LINK_LAWS}


@pytest.mark.parametrize("law", FOUR_LINK_LAWS)
def test_the_four_link_closed_loop_runs_the_scenario_as_natively(four_link_runs, law):
    result = four_link_runs[law]
    assert result["time"][-1] == pytest.approx(100.0, abs=1e-9)
    fmu, native = metrics_of(result, links=4), native_metrics(law, FOUR_LINKS_PARAMS)
    for key, value in fmu.items():
        for a, b in zip(np.atleast_1d(value), np.atleast_1d(native[key])):
            assert math.isclose(a, b, rel_tol=1e-9), f"{law} {key}: FMU {a!r} native {b!r}"
    assert fmu["rms_error_mm"] < 1.0


def test_the_four_link_laws_keep_the_papers_order(four_link_runs):
    energy = {law: float(four_link_runs[law]["base_energy"][-1]) for law in FOUR_LINK_LAWS}
    assert energy["lqr"] < energy["bedp"] < energy["mbdf"], energy


def test_the_four_link_controller_and_plant_reproduce_their_closed_loop():
    closed, closed_final = cosim.run_closed_loop(FMU4_DIR, "lqr", 100.0, record=RECORD_4)
    split, split_final = cosim.run_split(FMU4_DIR, "lqr", cosim.GAUSS_SEIDEL, 100.0, record=RECORD_4)
    assert cosim.largest_relative_difference(split, closed) <= 1e-12
    assert math.isclose(split_final["q_b[1]"], closed_final["q_b[1]"], rel_tol=1e-12)


def controller_inputs_at_zero():
    from fmpy import read_model_description
    md = read_model_description(str(FMU_DIR / "FBRMS_Controller.fmu"))
    return {v.name: 0.0 for v in md.modelVariables if v.causality == "input"}


@pytest.mark.parametrize("law", LAWS)
def test_a_controller_initialised_before_the_plant_with_its_inputs_at_zero_runs_the_same(law):
    """A sequential master initialising in list order: the controller before any plant
    output has reached it, every input zero (a straight arm, a kinematic singularity). It
    exits initialisation, and the Gauss-Seidel run is the one of a controller initialised
    on the plant's state (its start values), bit for bit."""
    record = RECORD_3 + ("x_ref", "y_ref", "redundancy_health", "q_b[1]")
    connected, connected_final = cosim.run_split(FMU_DIR, law, cosim.GAUSS_SEIDEL, 5.0, record=record)
    zeroed, zeroed_final = cosim.run_split(FMU_DIR, law, cosim.GAUSS_SEIDEL, 5.0, record=record, controller_reals=controller_inputs_at_zero())
    for name in record:
        assert np.array_equal(zeroed[name], connected[name]), name
    assert zeroed_final == connected_final
    assert np.ptp(connected["tau[1]"]) > 0.0, "the torque moves"


def test_a_controller_never_connected_shows_zero_torque_and_discards_its_first_step():
    from fmpy.fmi1 import FMICallException
    controller = cosim.Slave(str(FMU_DIR / "FBRMS_Controller.fmu"), "unconnected", 1.0, reals=controller_inputs_at_zero(), ints={"controller": LAW_CODE["lqr"]})
    outputs = controller.names("output")
    values = controller.get(controller.refs(outputs))
    assert [v for n, v in zip(outputs, values) if n.startswith("tau[")] == [0.0, 0.0, 0.0]
    assert dict(zip(outputs, values))["redundancy_health"] == 0.0
    with pytest.raises(FMICallException) as raised:
        controller.step(0, 1e-3)
    assert raised.value.status == 2, "fmi2Discard: a singular measured state"
    assert all(math.isfinite(v) for v in controller.get(controller.refs(outputs)))
    controller.close()
