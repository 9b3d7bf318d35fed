"""The coupled station example under libcosim's fixed-step master (Jacobi), through
libcosimpy: the committed OspSystemStructure.xml runs as written and connects every input
that has an output of its name; with the arm passive and no damping the total energy (the
plant's mechanical energy plus the station's) drifts by an amount first order in the
communication step, which the FMUs' internal step does not change; and the coupled
example's error against a fine-step run shrinks at first order in the step. The measured
figures go to out/station/convergence.json (the README's numbers)."""

import json
import math

import numpy as np
import pytest
from fmpy import read_model_description

import station_osp
from conftest import FMU_DIR, FMU_NONE_DIR, ROOT

OUT = ROOT / "out" / "station"
FIGURES = {}
SECONDS = 4.0
# The passive case: base and station released from a deflection, both at rest.
BASE_DEFLECTION = [0.01, 0.01, 0.001]
STATION_POSE = [0.004, -0.002, 0.0008]
PASSIVE = {
    "plant": {f"q_b_start[{i + 1}]": v for i, v in enumerate(BASE_DEFLECTION)},
    "station": {f"q_station_start[{i + 1}]": v for i, v in enumerate(STATION_POSE)},
}
ENERGY = {"plant": ["mechanical_energy"], "station": ["station_energy"]}
POSE = ["station.mount_x", "station.mount_y", "station.mount_theta"]


@pytest.fixture(scope="module", autouse=True)
def write_figures():
    yield
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "convergence.json").write_text(json.dumps(FIGURES, indent=2))


def observed_orders(values, ratio=2.0):
    return [math.log(a / b) / math.log(ratio) for a, b in zip(values, values[1:])]


def test_the_committed_structure_runs_as_written_and_connects_every_input_by_name():
    import xml.etree.ElementTree as ET

    root = ET.parse(station_osp.STRUCTURE).getroot()
    ns = {"osp": station_osp.NAMESPACE}
    sources = {s.get("name"): (station_osp.STRUCTURE.parent / s.get("source")).resolve() for s in root.find("osp:Simulators", ns)}
    assert set(sources) == {"controller", "plant", "station"}
    causality = {sim: {v.name: v.causality for v in read_model_description(str(path)).modelVariables} for sim, path in sources.items()}
    connected = set()
    for connection in root.find("osp:Connections", ns):
        (a, an), (b, bn) = [(v.get("simulator"), v.get("name")) for v in connection]
        assert an == bn, "inputs take the output of their own name"
        assert (causality[a][an], causality[b][bn]) == ("output", "input"), (a, an, b, bn)
        assert (b, bn) not in connected, f"{b}.{bn} is connected twice"
        connected.add((b, bn))
    # Every input with an output of its name elsewhere in the system is connected to it:
    # the torque, the measured state, the mount (plant and controller) and the mount force.
    expected = {(sim, name) for sim, variables in causality.items() for name, c in variables.items()
                if c == "input" and any(causality[other].get(name) == "output" for other in causality if other != sim)}
    assert connected == expected
    assert len(connected) == 3 + 12 + 2 * 6 + 3
    # As written, its FMUs are out/fmu's: the run is the one of the variant naming them.
    as_written = station_osp.run(station_osp.STRUCTURE, 0.5)
    named = station_osp.run(station_osp.variant(OUT / "structure_out_fmu.xml", fmu_dir=FMU_DIR), 0.5)
    assert len(as_written["time"]) == 501 and as_written["time"][-1] == pytest.approx(0.5)
    for name, values in as_written.items():
        assert np.array_equal(values, named[name]), name
    # The arm moves the station, and the law changes how.
    assert np.max(np.abs(as_written["station.mount_x"])) > 0.0
    none = station_osp.run(station_osp.variant(OUT / "structure_none.xml", fmu_dir=FMU_NONE_DIR), 0.5)
    assert not np.array_equal(none["station.mount_x"], as_written["station.mount_x"])


def passive_energy(step, dt=None):
    """Plant and station alone (the arm passive: no controller, so its torque inputs keep
    their start value 0; no damping anywhere) released from a deflection, at communication
    step `step` and internal step `dt` (default the FMUs' 1 ms): the total energy at every step."""
    initial = {sim: dict(values) for sim, values in PASSIVE.items()}
    if dt is not None:
        for values in initial.values():
            values["dt"] = dt
    structure = station_osp.variant(OUT / f"passive_{step:g}_{dt}.xml", fmu_dir=FMU_DIR, step=step, without=("controller",), initial=initial)
    series = station_osp.run(structure, SECONDS, ENERGY)
    return series["plant.mechanical_energy"] + series["station.station_energy"]


def relative_drift(energy):
    return float(np.max(np.abs(energy - energy[0])) / energy[0])


def test_a_passive_arm_on_the_station_conserves_energy_to_first_order_in_the_step():
    steps = [8e-3, 4e-3, 2e-3]
    energies = [passive_energy(h) for h in steps]
    # At rest at t = 0 the energy is all in the springs: the base's on its deflection, the station's on its pose.
    k_b, k_s = [1748.0, 751.0, 39321.0], [8.0e4, 6.0e4, 5.0e5]
    springs = 0.5 * sum(k * q * q for k, q in zip(k_b, BASE_DEFLECTION)) + 0.5 * sum(k * q * q for k, q in zip(k_s, STATION_POSE))
    for e in energies:
        assert e[0] == pytest.approx(springs, rel=1e-12)
    drifts = [relative_drift(e) for e in energies]
    orders = observed_orders(drifts)
    FIGURES["passive_energy"] = {"seconds": SECONDS, "steps_s": steps, "relative_drift": drifts, "observed_orders": orders, "initial_energy_J": springs}
    for order in orders:
        assert 0.9 < order < 1.1, (drifts, orders)
    assert drifts[-1] < 2e-3, drifts


def test_refining_the_fmus_internal_step_leaves_the_exchange_error_as_it_is():
    coarse, fine = relative_drift(passive_energy(2e-3)), relative_drift(passive_energy(2e-3, dt=2.5e-4))
    FIGURES["internal_step"] = {"step_s": 2e-3, "dt_s": [1e-3, 2.5e-4], "relative_drift": [coarse, fine]}
    # RK4 at 1 ms is far below the exchange's error: four times finer changes the drift by
    # under 0.1 % of itself.
    assert abs(fine - coarse) < 1e-3 * coarse, (coarse, fine)


def test_the_coupled_example_converges_at_first_order_in_the_communication_step():
    """The example (controller LQR, plant, station) over the figure-eight's first seconds:
    the station's pose against a run at a step 8 times finer than the finest, and the order
    from successive differences (which needs no reference)."""
    reference_step, steps, halvings = 1.25e-4, [4e-3, 2e-3, 1e-3], [4e-3, 2e-3, 1e-3, 5e-4]
    runs = {h: station_osp.run(station_osp.variant(OUT / f"coupled_{h:g}.xml", fmu_dir=FMU_DIR, step=h), SECONDS, {"station": ["mount_x", "mount_y", "mount_theta"]}) for h in [reference_step] + halvings}

    def distance(coarse, fine):
        """Largest difference of the pose at the coarser run's points, relative to the reference's peak."""
        stride = int(round(coarse["time"][1] / fine["time"][1]))
        assert np.allclose(fine["time"][::stride], coarse["time"], rtol=0, atol=1e-12)
        return max(float(np.max(np.abs(coarse[n] - fine[n][::stride])) / np.max(np.abs(runs[reference_step][n]))) for n in POSE)

    errors = [distance(runs[h], runs[reference_step]) for h in steps]
    differences = [distance(runs[a], runs[b]) for a, b in zip(halvings, halvings[1:])]
    FIGURES["coupled_error"] = {
        "seconds": SECONDS, "reference_step_s": reference_step, "steps_s": steps,
        "error_vs_reference": errors, "observed_orders_vs_reference": observed_orders(errors),
        "halvings_s": halvings, "successive_differences": differences, "observed_order_from_differences": observed_orders(differences),
    }
    # The error shrinks with the step, about halving each time (the reference's own error
    # lifts the ratios a little above 2: (h - h_ref) / (h / 2 - h_ref)).
    for a, b in zip(errors, errors[1:]):
        assert 1.9 < a / b < 2.3, errors
    # Successive differences: first order, the Jacobi exchange's and the controller's sample-and-hold.
    for order in observed_orders(differences):
        assert 0.9 < order < 1.1, differences
    assert errors[-1] < 5e-3, errors


@pytest.mark.parametrize("case", ["example", "passive"])
def test_libcosim_is_the_jacobi_master_written_over_fmpy_bit_for_bit(case):
    """libcosim's fixed-step algorithm and station_osp.run_jacobi (a Jacobi master over
    fmpy's FMU2Slave, no libcosim) give the same numbers to the bit: libcosim's scheme is
    that Jacobi exchange, and the example runs without libcosim too."""
    if case == "example":
        structure, seconds = station_osp.variant(OUT / "bitwise_example.xml", fmu_dir=FMU_DIR), 1.0
    else:
        structure, seconds = station_osp.variant(OUT / "bitwise_passive.xml", fmu_dir=FMU_DIR, step=4e-3, without=("controller",), initial=PASSIVE), 2.0
    libcosim, fmpy = station_osp.run(structure, seconds), station_osp.run_jacobi(structure, seconds)
    assert set(libcosim) == set(fmpy)
    for name, values in libcosim.items():
        assert np.array_equal(values, fmpy[name]), (name, float(np.max(np.abs(values - fmpy[name]))))
    assert np.max(np.abs(libcosim["station.mount_x"])) > 0.0


def test_the_committed_ssp_file_is_generated_from_the_structure_and_valid_ssp():
    from fmpy.ssp.ssd import validate_tree
    from lxml import etree

    assert station_osp.SSD.read_text() == station_osp.ssd_text(), "examples/station/SystemStructure.ssd is stale: regenerate it with `.venv/bin/python examples/python/station_osp.py --write-ssd`"
    # Against the SSP 1.0 schema fmpy ships (raises with the schema's complaints).
    validate_tree(etree.parse(str(station_osp.SSD)).getroot(), "SystemStructureDescription.xsd")


def test_the_ssp_file_runs_the_same_system_under_libcosim():
    """libcosim's SSP parser and its OSP parser build the same system: the same numbers to the bit."""
    osp, ssp = station_osp.run(station_osp.STRUCTURE, 1.0), station_osp.run_ssd(station_osp.SSD, 1.0, 1e-3)
    assert set(osp) == set(ssp)
    for name, values in osp.items():
        assert np.array_equal(values, ssp[name]), name
