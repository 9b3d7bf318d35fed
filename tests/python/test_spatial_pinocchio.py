"""The spatial model (src/multibody/spatial) against Pinocchio, through the C library.

The same systems are built with Pinocchio's API: the base as the joints PX, PY, PZ, RX,
RY, RZ from the world origin with bodies of zero inertia except the last, which carries
the base body; then one JointModelRevoluteUnaligned per arm joint, with the joint's axis
and placement SE3(R(rpy), xyz) (URDF's convention, R = Rz Ry Rx), its body in the frame
after the turn, and a tip frame at tip_offset; gravity zero. fbrms's numbers come from
libfbrms.so's model functions (ctypes): at random states its H, C, task Jacobian,
Jdot qd, tip, tip velocity (J qd) and forward-dynamics accelerations must match crba,
rnea at zero acceleration, the tip frame's Jacobian and classical acceleration in
LOCAL_WORLD_ALIGNED, and aba with tau and the springs' generalised force, to 1e-10
relative. Systems: spatial7, and two arms with general axes and rotated joint frames.

Run on its own (it needs numpy, pin and cargo, which builds the library):
    python -m pytest --noconftest -s tests/python/test_spatial_pinocchio.py
FBRMS_LIB=path/to/libfbrms.so uses a library already built instead.
"""

import ctypes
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

DOUBLES = ctypes.POINTER(ctypes.c_double)
SIZE = ctypes.c_size_t


def library_path():
    """libfbrms.so, freshly built (release) in the target directory, as tests/python/run.sh
    builds it before the other tests; or the library FBRMS_LIB names."""
    given = os.environ.get("FBRMS_LIB")
    if given:
        return pathlib.Path(given)
    cargo = shutil.which("cargo") or "cargo"
    # `cargo run` does not rebuild the cdylib: build the library explicitly.
    subprocess.run([cargo, "build", "--release", "--lib", "--quiet"], cwd=ROOT, check=True)
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    if not target.is_absolute():
        target = ROOT / target
    return target / "release" / "libfbrms.so"


@pytest.fixture(scope="module")
def lib():
    lib = ctypes.CDLL(str(library_path()))
    lib.fbrms_last_error_message.restype = ctypes.c_char_p
    lib.fbrms_model_new_from_json.argtypes = [ctypes.c_char_p, ctypes.POINTER(ctypes.c_void_p)]
    lib.fbrms_model_free.argtypes = [ctypes.c_void_p]
    lib.fbrms_model_free.restype = None
    lib.fbrms_model_dims.argtypes = [ctypes.c_void_p, ctypes.POINTER(SIZE), ctypes.POINTER(SIZE), ctypes.POINTER(SIZE)]
    for name, inputs in [("mass_matrix", 1), ("end_effector", 1), ("jacobian", 1), ("bias_forces", 2), ("jacobian_dot_qd", 2)]:
        getattr(lib, f"fbrms_model_{name}").argtypes = [ctypes.c_void_p] + [DOUBLES] * (inputs + 1)
    lib.fbrms_model_forward_dynamics.argtypes = [ctypes.c_void_p] + [DOUBLES] * 5
    return lib


class Model:
    """One fbrms model handle, built from a system's JSON text."""

    def __init__(self, lib, system):
        self.lib = lib
        self.ptr = ctypes.c_void_p()
        self.check(lib.fbrms_model_new_from_json(json.dumps(system).encode(), ctypes.byref(self.ptr)), "fbrms_model_new_from_json")
        nb, nm, nt = SIZE(), SIZE(), SIZE()
        self.check(lib.fbrms_model_dims(self.ptr, ctypes.byref(nb), ctypes.byref(nm), ctypes.byref(nt)), "fbrms_model_dims")
        self.nb, self.nm, self.nt = nb.value, nm.value, nt.value
        self.n = self.nb + self.nm

    def check(self, status, call):
        if status != 0:
            raise RuntimeError(f"{call}: status {status}: {self.lib.fbrms_last_error_message().decode()}")

    def call(self, name, inputs, shape):
        """fbrms_model_<name>(model, inputs..., out), `out` column-major of `shape`."""
        out = np.zeros(shape, order="F")
        arrays = [np.ascontiguousarray(v, dtype=float) for v in inputs]
        pointers = [a.ctypes.data_as(DOUBLES) for a in arrays] + [out.ctypes.data_as(DOUBLES)]
        self.check(getattr(self.lib, f"fbrms_model_{name}")(self.ptr, *pointers), f"fbrms_model_{name}")
        return out

    def terms(self, state):
        q, qd = np.asarray(state["q"], dtype=float), np.asarray(state["qd"], dtype=float)
        assert q.shape == qd.shape == (self.n,)
        j = self.call("jacobian", [q], (self.nt, self.n))
        return {
            "tip": self.call("end_effector", [q], self.nt),
            "tip_velocity": j @ qd,
            "h": self.call("mass_matrix", [q], (self.n, self.n)),
            "c": self.call("bias_forces", [q, qd], self.n),
            "j": j,
            "jdot_qd": self.call("jacobian_dot_qd", [q, qd], self.nt),
            "qdd": self.call("forward_dynamics", [q, qd, state["tau"], state["f_base"]], self.n),
        }

    def close(self):
        self.lib.fbrms_model_free(self.ptr)


def fbrms_terms(lib, system, states):
    """fbrms's terms at each state, as dicts of numpy arrays (tip, tip_velocity, h, c, j,
    jdot_qd, qdd): the one place that asks fbrms, through the C library."""
    model = Model(lib, system)
    try:
        return [model.terms(s) for s in states]
    finally:
        model.close()


def body(mass, com, ixx, iyy_izz):
    """An axisymmetric body about its own x axis, centre of mass on it (spatial7's bodies)."""
    return {"mass": mass, "com": [com, 0.0, 0.0], "inertia": [ixx, 0.0, 0.0, iyy_izz, 0.0, iyy_izz]}


def joint(d, axis, carried=None):
    return {"xyz": [d, 0.0, 0.0], "rpy": [0.0, 0.0, 0.0], "axis": axis, "body": carried}


Y, Z = [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]

# SCENARIO-3D's spatial7, written out here (test_spatial7_is_the_librarys checks it is the
# library's, whose missing fields take exactly these values).
SPATIAL7 = {
    "base": body(490.35, 0.700, 92.41, 87.56),
    "joints": [
        joint(1.006, Z),
        joint(0.0, Y, body(55.67, 1.040, 1.1134, 49.52)),
        joint(2.080, Z),
        joint(0.0, Y, body(68.9475, 0.520, 1.37895, 42.199947)),
        joint(1.040, Z, body(22.9825, 0.520, 0.45965, 14.066649)),
        joint(1.040, Z),
        joint(0.0, Y, body(456.53, 0.475, 36.5224, 80.11)),
    ],
    "tip_offset": [0.862, 0.0, 0.0],
    "task": "xyz",
    "base_stiffness": [1748.0, 751.0, 1000.0, 60000.0, 39321.0, 39321.0],
    "base_damping": [0.0] * 6,
    "base_stiffness_matrix": None,
    "base_damping_matrix": None,
}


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


def compare(lib, system, seed):
    model, frame = pinocchio_model(system)
    states = random_states(len(system["joints"]), seed)
    ours = fbrms_terms(lib, system, states)
    worst = dict.fromkeys(TERMS, 0.0)
    for state, mine in zip(states, ours):
        theirs = pinocchio_terms(system, model, frame, state)
        for term in TERMS:
            assert mine[term].shape == theirs[term].shape, term
            worst[term] = max(worst[term], relative(mine[term], theirs[term]))
    return worst


CASES = {
    "spatial7": lambda: SPATIAL7,
    "general5_xyz": lambda: general_system(5, "xyz", 21),
    "general7_xy": lambda: general_system(7, "xy", 22),
}


@pytest.mark.parametrize("case", list(CASES))
def test_terms_match_pinocchio(lib, case):
    system = CASES[case]()
    worst = compare(lib, system, seed=100 + list(CASES).index(case))
    print(f"\n{case}: largest relative errors against Pinocchio " + ", ".join(f"{k} {v:.1e}" for k, v in worst.items()))
    for term, error in worst.items():
        assert error < TOLERANCE, f"{case}: {term} differs from Pinocchio by {error:.2e} relative"


def test_spatial7_is_the_librarys(lib):
    """The table above is the library's spatial7: a model with every field left out (which
    then takes spatial7's values) gives the same terms, bit for bit, and the sizes (6, 7, 3)."""
    states = random_states(7, 7)
    written = fbrms_terms(lib, SPATIAL7, states)
    defaults = fbrms_terms(lib, {"model": "spatial"}, states)
    for mine, theirs in zip(written, defaults):
        for term in TERMS:
            assert np.array_equal(mine[term], theirs[term]), term
    model = Model(lib, SPATIAL7)
    assert (model.nb, model.nm, model.nt) == (6, 7, 3)
    model.close()


def test_start_configuration_of_spatial7():
    """Pinocchio puts spatial7's tip at SCENARIO-3D's p0 and finds its J_m singular values."""
    model, frame = pinocchio_model(SPATIAL7)
    q = np.concatenate([np.zeros(6), np.radians([-10, -10, 60, 15, -25, -90, -15])])
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    assert np.allclose(data.oMf[frame].translation, [4.995258808, 0.126214047, 0.479126548], atol=1e-9)
    j_m = pin.computeFrameJacobian(model, data, q, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3, 6:]
    assert np.allclose(np.linalg.svd(j_m, compute_uv=False), [4.662, 4.340, 0.933], atol=5e-4)


# ------------------------------------------------------------------ arms from URDF files

# Public arms of four makers, shipped by PyPI's example-robot-data: (file under its robots/
# folder, tip link). Franka's hand fingers are prismatic joints off the chain (locked), UR's
# and Kinova's tool frames hang on fixed joints (merged), xArm's root sits on a fixed joint.
URDF_ARMS = {
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "kinova": ("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", "link_eef"),
}


def urdf_path(relative):
    """A file of example-robot-data's robots/ folder (the package ships it as data under its
    cmeel prefix; its Python loaders are another package)."""
    from importlib import metadata

    try:
        robots = pathlib.Path(metadata.distribution("example-robot-data").locate_file("cmeel.prefix/share/example-robot-data/robots"))
    except metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed")
    return robots / relative


def pinocchio_urdf_model(path, tip, base):
    """Pinocchio's own URDF parser on the file, the flexible base in front as the root joint
    (PX PY PZ RX RY RZ composed, the base body on it, the root link at its frame), every joint
    off the chain from the root to `tip` locked at zero (buildReducedModel, which merges
    their bodies): (model, tip frame id, nq of each arm joint)."""
    root = pin.JointModelComposite()
    for j in [pin.JointModelPX(), pin.JointModelPY(), pin.JointModelPZ(), pin.JointModelRX(), pin.JointModelRY(), pin.JointModelRZ()]:
        root.addJoint(j)
    model = pin.buildModelFromUrdf(str(path), root)
    model.appendBodyToJoint(1, pin_inertia(base), pin.SE3.Identity())
    chain = set(model.supports[model.frames[model.getFrameId(tip)].parentJoint])
    off_chain = [j for j in range(2, model.njoints) if j not in chain]
    if off_chain:
        model = pin.buildReducedModel(model, off_chain, pin.neutral(model))
    model.gravity = pin.Motion.Zero()
    return model, model.getFrameId(tip), [model.joints[j].nq for j in range(2, model.njoints)]


def pinocchio_q(q, arm_nq):
    """fbrms's angles as Pinocchio's configuration (a continuous joint is (cos, sin))."""
    out = list(q[:6])
    for angle, nq in zip(q[6:], arm_nq):
        out += [np.cos(angle), np.sin(angle)] if nq == 2 else [angle]
    return np.array(out)


@pytest.mark.parametrize("arm", list(URDF_ARMS))
def test_urdf_arms_match_pinocchios_parser(lib, arm):
    file, tip = URDF_ARMS[arm]
    path = urdf_path(file)
    base = SPATIAL7["base"]
    system = {"model": "spatial", "base": base, "arm": {"urdf": str(path), "tip": tip, "mount_on_base": {"xyz": [0.0, 0.0, 0.0]}}, "task": "xyz"}
    model, frame, arm_nq = pinocchio_urdf_model(path, tip, base)
    assert model.nv == 6 + len(arm_nq)
    states = random_states(len(arm_nq), seed=300 + list(URDF_ARMS).index(arm))
    ours = fbrms_terms(lib, system, states)
    plain = dict(SPATIAL7, task="xyz")
    worst = dict.fromkeys(TERMS, 0.0)
    for state, mine in zip(states, ours):
        theirs = pinocchio_terms(plain, model, frame, dict(state, q=pinocchio_q(state["q"], arm_nq)))
        for term in TERMS:
            assert mine[term].shape == theirs[term].shape, term
            worst[term] = max(worst[term], relative(mine[term], theirs[term]))
    print(f"\n{arm} ({len(arm_nq)} joints): largest relative errors against Pinocchio's URDF parser " + ", ".join(f"{k} {v:.1e}" for k, v in worst.items()))
    for term, error in worst.items():
        assert error < TOLERANCE, f"{arm}: {term} differs from Pinocchio by {error:.2e} relative"
