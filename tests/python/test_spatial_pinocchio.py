"""The spatial model (src/multibody/spatial) against Pinocchio.

The same systems are built with Pinocchio's API: the base as the joints PX, PY, PZ, RX,
RY, RZ from the world origin with bodies of zero inertia except the last, which carries
the base body; then one JointModelRevoluteUnaligned per arm joint, with the joint's axis
and placement SE3(R(rpy), xyz) (URDF's convention, R = Rz Ry Rx), its body in the frame
after the turn, and a tip frame at tip_offset; gravity zero. At random states fbrms's H,
C, task Jacobian, Jdot qd, tip, tip velocity and forward-dynamics accelerations must match
crba, rnea at zero acceleration, the tip frame's Jacobian and classical acceleration in
LOCAL_WORLD_ALIGNED, and aba with tau and the springs' generalised force, to 1e-10
relative. Systems: spatial7, and two arms with general axes and rotated joint frames.

Run on its own (it needs only numpy and pin):
    python -m pytest --noconftest -s tests/python/test_spatial_pinocchio.py
"""

import json
import os
import pathlib
import shutil
import subprocess

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

ROOT = pathlib.Path(__file__).resolve().parents[2]
TOLERANCE = 1e-10
STATES = 25
TERMS = ["tip", "tip_velocity", "h", "c", "j", "jdot_qd", "qdd"]


def spatial_terms_binary():
    """The example that prints fbrms's terms, built once (release)."""
    given = os.environ.get("FBRMS_SPATIAL_TERMS")
    if given:
        return pathlib.Path(given)
    cargo = shutil.which("cargo") or "cargo"
    subprocess.run([cargo, "build", "--release", "--quiet", "--example", "spatial_terms"], cwd=ROOT, check=True)
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    if not target.is_absolute():
        target = ROOT / target
    return target / "release" / "examples" / "spatial_terms"


@pytest.fixture(scope="module")
def binary():
    return spatial_terms_binary()


def fbrms_terms(binary, system, states):
    """fbrms's terms at each state, as dicts of numpy arrays (tip, tip_velocity, h, c, j,
    jdot_qd, qdd). The one place that asks fbrms; it may call the C library instead."""
    text = json.dumps({"system": system, "states": [{k: list(map(float, v)) for k, v in s.items()} for s in states]})
    run = subprocess.run([str(binary)], input=text, capture_output=True, text=True, check=True)
    return [{k: np.asarray(v) for k, v in t.items()} for t in json.loads(run.stdout)["terms"]]


def scenario_system(binary, name):
    run = subprocess.run([str(binary), "--print", name], capture_output=True, text=True, check=True)
    return json.loads(run.stdout)


def inertia_matrix(six):
    xx, xy, xz, yy, yz, zz = six
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]], dtype=float)


def pin_inertia(body):
    return pin.Inertia(float(body["mass"]), np.asarray(body["com"], dtype=float), inertia_matrix(body["inertia"]))


def task_rows(task):
    return ["xyz".index(c) for c in task]


def matrix6(system, diagonal, full):
    if system[full] is not None:
        return np.asarray(system[full], dtype=float)
    return np.diag(np.asarray(system[diagonal], dtype=float))


def pinocchio_model(system):
    """The system in Pinocchio: (model, tip frame id)."""
    model = pin.Model()
    parent = 0
    base = [("PX", pin.JointModelPX()), ("PY", pin.JointModelPY()), ("PZ", pin.JointModelPZ()), ("RX", pin.JointModelRX()), ("RY", pin.JointModelRY()), ("RZ", pin.JointModelRZ())]
    for name, joint in base:
        parent = model.addJoint(parent, joint, pin.SE3.Identity(), name)
    model.appendBodyToJoint(parent, pin_inertia(system["base"]), pin.SE3.Identity())
    for i, j in enumerate(system["joints"]):
        axis = np.asarray(j["axis"], dtype=float)
        axis = axis / np.linalg.norm(axis)
        placement = pin.SE3(pin.rpy.rpyToMatrix(np.asarray(j["rpy"], dtype=float)), np.asarray(j["xyz"], dtype=float))
        parent = model.addJoint(parent, pin.JointModelRevoluteUnaligned(axis), placement, f"joint{i + 1}")
        if j["body"] is not None:
            model.appendBodyToJoint(parent, pin_inertia(j["body"]), pin.SE3.Identity())
    tip = pin.SE3(np.eye(3), np.asarray(system["tip_offset"], dtype=float))
    frame = model.addFrame(pin.Frame("tip", parent, 0, tip, pin.FrameType.OP_FRAME))
    model.gravity = pin.Motion.Zero()
    return model, frame


def pinocchio_terms(system, model, frame, state):
    data = model.createData()
    q, v = np.asarray(state["q"]), np.asarray(state["qd"])
    rows = task_rows(system["task"])
    zero = np.zeros(model.nv)
    world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    h = pin.crba(model, data, q)
    h = np.triu(h) + np.triu(h, 1).T
    c = pin.rnea(model, data, q, v, zero).copy()
    j = pin.computeFrameJacobian(model, data, q, frame, world)[:3][rows]
    pin.forwardKinematics(model, data, q, v, zero)
    pin.updateFramePlacements(model, data)
    tip = data.oMf[frame].translation[rows]
    tip_velocity = pin.getFrameVelocity(model, data, frame, world).linear[rows]
    jdot_qd = pin.getFrameClassicalAcceleration(model, data, frame, world).linear[rows]
    k, d = matrix6(system, "base_stiffness", "base_stiffness_matrix"), matrix6(system, "base_damping", "base_damping_matrix")
    springs = -k @ q[:6] - d @ v[:6]
    tau = np.concatenate([np.asarray(state["f_base"]) + springs, np.asarray(state["tau"])])
    qdd = pin.aba(model, data, q, v, tau).copy()
    return {"tip": tip, "tip_velocity": tip_velocity, "h": h, "c": c, "j": j, "jdot_qd": jdot_qd, "qdd": qdd}


def random_inertia(rng):
    a, b = rng.uniform(0.5, 5.0, 2)
    c = rng.uniform(abs(a - b) + 0.1, a + b)
    axis = rng.normal(size=3)
    r = pin.exp3(axis / np.linalg.norm(axis) * rng.uniform(-3, 3))
    i = r @ np.diag([a, b, c]) @ r.T
    return [i[0, 0], i[0, 1], i[0, 2], i[1, 1], i[1, 2], i[2, 2]]


def random_body(rng, mass=None):
    return {"mass": float(mass if mass is not None else rng.uniform(5, 80)), "com": list(rng.uniform(-0.4, 0.4, 3)), "inertia": random_inertia(rng)}


def random_psd(rng, scale):
    m = rng.uniform(-1, 1, (6, 6))
    s = (m @ m.T + np.eye(6)) * scale
    s = (s + s.T) / 2  # exactly symmetric
    return s.tolist()


def general_system(joints, task, seed):
    """An arm with general (not axis-aligned) axes, rotated joint frames, massless joints,
    off-axis centres of mass, full inertias, and full base stiffness and damping."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(joints):
        xyz = rng.uniform(-0.5, 0.5, 3) + [0.8, 0, 0]
        out.append({"xyz": list(xyz), "rpy": list(rng.uniform(-1.5, 1.5, 3)), "axis": list(rng.uniform(-1, 1, 3)), "body": None if i in (1, joints - 3) else random_body(rng)})
    return {
        "base": random_body(rng, mass=300.0),
        "joints": out,
        "tip_offset": list(rng.uniform(-0.6, 0.6, 3)),
        "task": task,
        "base_stiffness": [1000.0] * 6,
        "base_damping": [10.0] * 6,
        "base_stiffness_matrix": random_psd(rng, 2000.0),
        "base_damping_matrix": random_psd(rng, 20.0),
    }


def random_states(n_m, seed):
    rng = np.random.default_rng(seed)
    states = []
    for _ in range(STATES):
        q = np.concatenate([rng.uniform(-0.5, 0.5, 3), rng.uniform(-0.8, 0.8, 3), rng.uniform(-np.pi, np.pi, n_m)])
        states.append({"q": q, "qd": rng.uniform(-1.5, 1.5, 6 + n_m), "tau": rng.uniform(-100, 100, n_m), "f_base": rng.uniform(-100, 100, 6)})
    return states


def relative(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def compare(binary, system, seed):
    model, frame = pinocchio_model(system)
    states = random_states(len(system["joints"]), seed)
    ours = fbrms_terms(binary, system, states)
    worst = dict.fromkeys(TERMS, 0.0)
    for state, mine in zip(states, ours):
        theirs = pinocchio_terms(system, model, frame, state)
        for term in TERMS:
            assert mine[term].shape == theirs[term].shape, term
            worst[term] = max(worst[term], relative(mine[term], theirs[term]))
    return worst


CASES = {
    "spatial7": lambda binary: scenario_system(binary, "spatial7"),
    "general5_xyz": lambda binary: general_system(5, "xyz", 21),
    "general7_xy": lambda binary: general_system(7, "xy", 22),
}


@pytest.mark.parametrize("case", list(CASES))
def test_terms_match_pinocchio(binary, case):
    system = CASES[case](binary)
    worst = compare(binary, system, seed=100 + list(CASES).index(case))
    print(f"\n{case}: largest relative errors against Pinocchio " + ", ".join(f"{k} {v:.1e}" for k, v in worst.items()))
    for term, error in worst.items():
        assert error < TOLERANCE, f"{case}: {term} differs from Pinocchio by {error:.2e} relative"


def test_start_configuration_of_spatial7(binary):
    """Pinocchio puts spatial7's tip at SCENARIO-3D's p0 and finds its J_m singular values."""
    system = scenario_system(binary, "spatial7")
    model, frame = pinocchio_model(system)
    q = np.concatenate([np.zeros(6), np.radians([-10, -10, 60, 15, -25, -90, -15])])
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    assert np.allclose(data.oMf[frame].translation, [4.995258808, 0.126214047, 0.479126548], atol=1e-9)
    j_m = pin.computeFrameJacobian(model, data, q, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3, 6:]
    assert np.allclose(np.linalg.svd(j_m, compute_uv=False), [4.662, 4.340, 0.933], atol=5e-4)
