"""The 3-D station example: spatial7's controller and plant on the 6-DoF station module,
coupled by examples/station/OspSystemStructure_spatial7.xml under libcosim's fixed-step
master. It runs as written, every input has an output of its name, the station moves in all
six coordinates while the arm tracks, the passive arm and the station keep their total
energy to first order in the communication step, libcosim's run is the Jacobi scheme written over
fmpy (`station_osp.run_jacobi`), bit for bit, and the committed SSP file
(SystemStructure_spatial7.ssd, generated from the OSP file) is valid SSP 1.0 and runs under
libcosim as the OSP file does, bit for bit."""

import os
import pathlib
import xml.etree.ElementTree as ET

import numpy as np
from fmpy import read_model_description

import station_osp
from conftest import ROOT

FMU7_DIR = pathlib.Path(os.environ.get("FBRMS_FMU7_DIR", ROOT / "out" / "fmu-spatial7"))
SECONDS = 1.0


def structure(tmp_path):
    return station_osp.variant(tmp_path / "spatial7.xml", fmu_dir=FMU7_DIR, structure=station_osp.STRUCTURE_SPATIAL7)


def test_every_input_of_the_3d_example_is_connected_to_the_output_of_its_name(tmp_path):
    root = ET.parse(structure(tmp_path)).getroot()
    tag = station_osp._tag
    sources = {s.get("name"): s.get("source") for s in root.find(tag("Simulators"))}
    variables = {name: {v.name: v.causality for v in read_model_description(src).modelVariables} for name, src in sources.items()}
    connected = set()
    for c in root.find(tag("Connections")):
        (a, an), (b, bn) = [(v.get("simulator"), v.get("name")) for v in c]
        assert an == bn and variables[a][an] == "output" and variables[b][bn] == "input", (a, an, b, bn)
        connected.add((b, bn))
    inputs = {(sim, n) for sim, vs in variables.items() for n, c in vs.items() if c == "input"}
    # The controller's external reference and the plant's external base force stay at their starts.
    unconnected = {(sim, n) for sim, n in inputs - connected if not (n.endswith("_d") or n.startswith(("F_base", "M_base")))}
    assert unconnected == set()


def test_the_3d_example_runs_under_libcosim_as_the_jacobi_scheme(tmp_path):
    path = structure(tmp_path)
    cosim = station_osp.run(path, SECONDS, station_osp.RECORD_SPATIAL7)
    jacobi = station_osp.run_jacobi(path, SECONDS, station_osp.RECORD_SPATIAL7)
    for name, values in jacobi.items():
        assert np.array_equal(values, cosim[name]), name
    # The arm's reaction moves the station in every coordinate; the tracking holds.
    for n in station_osp.SIX:
        assert np.max(np.abs(cosim[f"station.{n}"])) > 0.0, n
    assert np.max(cosim["controller.tracking_error"][100:]) < 1e-3


def test_the_passive_arm_on_the_6_dof_station_keeps_its_energy_to_first_order(tmp_path):
    # Plant and station alone (no controller: no torque), no damping anywhere, both released
    # from a deflection: the energy they exchange through the wrench and the mount is lost
    # only to the Jacobi exchange's hold, first order in the step (with a wrong sign or
    # point of the wrench it would not be conserved at all).
    initial = {
        "plant": {f"q_b_start[{i + 1}]": v for i, v in enumerate([0.01, 0.01, 0.01, 0.001, 0.001, 0.001])},
        "station": {f"q_station_start[{i + 1}]": v for i, v in enumerate([0.004, -0.002, 0.003, 0.0008, -0.0005, 0.0008])},
    }
    record = {"plant": ["mechanical_energy"], "station": ["station_energy"]}
    drifts = []
    for h in [0.004, 0.002, 0.001]:
        path = station_osp.variant(tmp_path / f"passive_{h}.xml", fmu_dir=FMU7_DIR, structure=station_osp.STRUCTURE_SPATIAL7, without=("controller",), step=h, initial=initial)
        s = station_osp.run_jacobi(path, 2.0, record)
        total = s["plant.mechanical_energy"] + s["station.station_energy"]
        assert np.max(s["station.station_energy"]) > 0.5 * total[0], "the station takes a share of the energy"
        drifts.append(np.max(np.abs(total - total[0])) / total[0])
    orders = [np.log2(a / b) for a, b in zip(drifts, drifts[1:])]
    assert drifts[-1] < 1e-3 and all(abs(o - 1.0) < 0.05 for o in orders), (drifts, orders)


def test_the_committed_3d_ssp_file_is_generated_from_its_structure_and_valid_ssp():
    from fmpy.ssp.ssd import validate_tree
    from lxml import etree

    assert station_osp.SSD_SPATIAL7.read_text() == station_osp.ssd_text(station_osp.STRUCTURE_SPATIAL7), (
        "examples/station/SystemStructure_spatial7.ssd is stale: regenerate it with "
        "`.venv/bin/python examples/python/station_osp.py --scenario spatial7 --write-ssd`")
    validate_tree(etree.parse(str(station_osp.SSD_SPATIAL7)).getroot(), "SystemStructureDescription.xsd")


def test_the_3d_ssp_file_runs_the_same_system_under_libcosim():
    """libcosim's SSP parser builds from SystemStructure_spatial7.ssd the system its OSP parser
    builds from OspSystemStructure_spatial7.xml (both the committed files, on the FMUs of
    out/fmu-spatial7): the same numbers to the bit, the station moving in all six coordinates."""
    osp = station_osp.run(station_osp.STRUCTURE_SPATIAL7, SECONDS, station_osp.RECORD_SPATIAL7)
    ssp = station_osp.run_ssd(station_osp.SSD_SPATIAL7, SECONDS, 1e-3, station_osp.RECORD_SPATIAL7)
    assert set(osp) == set(ssp)
    for name, values in osp.items():
        assert np.array_equal(values, ssp[name]), name
    for n in station_osp.SIX:
        assert np.max(np.abs(ssp[f"station.{n}"])) > 0.0, n


# NONE on the 6-DoF station (README, "In 3-D"): its run passes the base-rotation bound at
# 6.6 s. These pin down that this is the law's, not a fault of the coupling.
FMU7_NONE_DIR = pathlib.Path(os.environ.get("FBRMS_FMU7_NONE_DIR", ROOT / "out" / "fmu-spatial7-none"))
FMU_PLANAR6_NONE_DIR = pathlib.Path(os.environ.get("FBRMS_FMU_PLANAR6_NONE_DIR", ROOT / "out" / "fmu-planar6-none"))
FMU_NONE_DIR = pathlib.Path(os.environ.get("FBRMS_FMU_NONE_DIR", ROOT / "out" / "fmu-none"))


def test_under_none_the_3d_systems_energy_grows_by_the_joint_torques_work_alone(tmp_path):
    """Plant and station are undamped and nothing else acts on them, so their total energy
    changes by the work of the controller's torques on the joints, sum tau . qd_m dt (tau
    held over each step, qd_m by the trapezoid), up to the exchange's first-order error: a
    wrench of the wrong sign, point or axes would put energy in or take it out besides."""
    torques = [f"tau[{i}]" for i in range(1, 8)]
    rates = [f"qd_m[{i}]" for i in range(1, 8)]
    record = {"plant": ["mechanical_energy"] + torques + rates, "station": ["station_energy"]}
    residuals = []
    for h in [1e-3, 5e-4]:
        path = station_osp.variant(tmp_path / f"none_{h}.xml", fmu_dir=FMU7_NONE_DIR, structure=station_osp.STRUCTURE_SPATIAL7, step=h)
        s = station_osp.run_jacobi(path, 2.0, record)
        energy = s["plant.mechanical_energy"] + s["station.station_energy"]
        tau = np.array([s[f"plant.{n}"] for n in torques])
        qd = np.array([s[f"plant.{n}"] for n in rates])
        work = np.sum(tau[:, :-1] * (qd[:, :-1] + qd[:, 1:]) / 2.0) * h
        assert work > 1e-3, "the torques work on the arm"
        residuals.append(abs(energy[-1] - energy[0] - work) / work)
    # 7.1e-4 and 3.8e-4 of the work: first order in the step.
    assert residuals[0] < 1e-3 and 1.7 < residuals[0] / residuals[1] < 2.3, residuals


def _connected_where_both_have(path):
    """Drops the connections of names either FMU lacks (the 3-D structure on a smaller arm)."""
    ET.register_namespace("", station_osp.NAMESPACE)
    tree = ET.parse(path)
    root = tree.getroot()
    tag = station_osp._tag
    names = {s.get("name"): {v.name for v in read_model_description(s.get("source")).modelVariables} for s in root.find(tag("Simulators"))}
    connections = root.find(tag("Connections"))
    for c in list(connections):
        (a, an), (b, bn) = [(v.get("simulator"), v.get("name")) for v in c]
        if an not in names[a] or bn not in names[b]:
            connections.remove(c)
    tree.write(path, encoding="utf-8", xml_declaration=True)
    return path


def test_in_the_plane_the_3d_station_path_is_the_planar_one_under_none(tmp_path):
    """planar6 (the planar arm on the 6-DoF base: the spatial model, the spatial controller's
    mount handling, the 6-DoF station and wrench) under NONE on the 3-D structure is the
    planar NONE run on the planar station (the planar code throughout), to rounding: the
    3-D coupling has no fault in the plane, where NONE survives."""
    six = _connected_where_both_have(station_osp.variant(tmp_path / "planar6.xml", fmu_dir=FMU_PLANAR6_NONE_DIR, structure=station_osp.STRUCTURE_SPATIAL7))
    three = station_osp.variant(tmp_path / "planar.xml", fmu_dir=FMU_NONE_DIR)
    seconds = 5.0
    s6 = station_osp.run(six, seconds, {"station": ["mount_x", "mount_y", "mount_rz", "mount_z", "mount_rx", "mount_ry"], "plant": ["q_b[6]", "base_energy"], "controller": ["tracking_error"]})
    s3 = station_osp.run(three, seconds, {"station": ["mount_x", "mount_y", "mount_theta"], "plant": ["q_b[3]", "base_energy"], "controller": ["tracking_error"]})
    for a, b in [("station.mount_x", "station.mount_x"), ("station.mount_y", "station.mount_y"), ("station.mount_rz", "station.mount_theta"),
                 ("plant.q_b[6]", "plant.q_b[3]"), ("plant.base_energy", "plant.base_energy"), ("controller.tracking_error", "controller.tracking_error")]:
        assert np.max(np.abs(s6[a] - s3[b])) <= 1e-9 * np.max(np.abs(s3[b])), a
    assert all(np.max(np.abs(s6[f"station.mount_{n}"])) == 0.0 for n in ("z", "rx", "ry")), "nothing leaves the plane"
