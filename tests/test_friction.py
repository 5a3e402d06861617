"""Joint friction and motor armature (issue 13, items 1-3): the descriptions, the model
M q̈ + C q̇ + G + τ_f(q̇) = τ with the armature on M's diagonal, every generated function
and backend, against Pinocchio (``model.armature``) and the closed form of τ_f."""

from __future__ import annotations

import functools
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp
from conftest import SHIPPED, model_of
from descriptions import INERTIAL, base_document
from generation import import_generated
from hypothesis import given, settings
from hypothesis import strategies as st
from pinocchio_reference import dynamics, pinocchio_model
from random_robots import random_robot
from test_hostile_descriptions import expect, write, write_toml
from tolerances import assert_close

from codegen.emit import generate
from codegen.gains import PAPER_GAINS
from codegen.joint_terms import with_joint_terms
from codegen.kane import derive
from codegen.loaders import load_robot, shipped_path
from codegen.robot import JointFriction

ROBOTS = Path(__file__).resolve().parents[1] / "codegen" / "robots"


# --------------------------------------------------------------------------- closed form
def closed_form(robot, qd, p_values=None) -> np.ndarray:
    """τ_f from the numbers of the description, written out independently of SymPy."""
    values = robot.values(p_values)
    subs = {s.symbol: values[s.name] for s in robot.parameters}
    out = np.zeros(robot.dof)
    for i, joint in enumerate(robot.joints):
        f = joint.friction
        if f is None:
            continue
        fv, fc, off = (float(sp.sympify(x).xreplace(subs))
                       for x in (f.viscous, f.coulomb, f.offset))
        if f.smooth is None:
            switch = 0.0 if qd[i] == 0 else np.copysign(1.0, qd[i])
        else:
            switch = np.tanh(qd[i] / float(sp.sympify(f.smooth).xreplace(subs)))
        out[i] = fv * qd[i] + fc * switch + off
    return out


def armature_of(robot, p_values=None) -> np.ndarray:
    values = robot.values(p_values)
    subs = {s.symbol: values[s.name] for s in robot.parameters}
    return np.array([float(sp.sympify(j.armature).xreplace(subs)) for j in robot.joints])


def with_terms(robot, rng, smooth: bool = True):
    """``robot`` with random armature and friction on every joint (half of them tanh)."""
    joints = []
    for i, joint in enumerate(robot.joints):
        fv, fc, off, eps = rng.uniform(0.0, 2.0), rng.uniform(0.0, 3.0), rng.uniform(-1, 1), \
            rng.uniform(0.01, 0.5)
        friction = JointFriction(fv, fc, eps if smooth and i % 2 else None, off)
        joints.append(replace(joint, friction=friction, armature=rng.uniform(0.0, 2.0)))
    return replace(robot, joints=tuple(joints))


def terms_model(name: str, rng):
    """The shipped robot's (cached) rigid model with random friction and armature added:
    the rigid derivation does not depend on them, so only the model terms are new."""
    rigid = model_of(name.removesuffix("_friction"))   # the same links, no joint terms
    assert not (rigid.robot.has_friction or rigid.robot.has_armature)
    robot = with_terms(load_robot(name).resolved(), rng)
    params = tuple(p.symbol for p in robot.runtime_parameters)   # planar2_friction: + Fv, Fc
    return with_joint_terms(replace(rigid, robot=robot, params=params)), robot


def check_against_pinocchio(model, robot, rng, states: int = 5) -> None:
    """M, τ and q̈ with armature vs Pinocchio (``model.armature``); τ_f from the closed form."""
    f = model.lambdify(["M", "C", "G", "h", "tau", "F"], ["q", "qd", "qdd", "p"])
    pin_model = pinocchio_model(robot)
    assert_close(pin_model.armature, armature_of(robot), 1e-15, "armature")
    p = np.array([x.value for x in robot.runtime_parameters])
    for _ in range(states):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, size=(3, robot.dof))
        mass, coriolis, gravity, h, tau, friction = (np.asarray(v, dtype=float)
                                                     for v in f(q, qd, qdd, p))
        h, tau, friction = h.ravel(), tau.ravel(), friction.ravel()
        ref = dynamics(pin_model, q, qd, qdd)
        tau_f = closed_form(robot, qd)
        assert_close(friction, tau_f, 1e-12, f"{robot.name} friction")
        assert_close(mass, ref["M"], 1e-9, f"{robot.name} M with armature")
        assert_close(coriolis, ref["C"], 1e-9, f"{robot.name} C")
        assert_close(gravity.ravel(), ref["G"], 1e-9, f"{robot.name} G")
        assert_close(h, ref["h"] + tau_f, 1e-9, f"{robot.name} h")
        assert_close(tau, ref["tau"] + tau_f, 1e-9, f"{robot.name} tau")
        data = pin_model.createData()
        qdd_pin = pin.aba(pin_model, data, q, qd, tau - tau_f)
        assert_close(np.linalg.solve(mass, tau - h), qdd_pin, 1e-9, f"{robot.name} qdd")
        assert_close(qdd_pin, qdd, 1e-8, f"{robot.name} qdd round trip")


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_robots_with_armature_and_friction_agree_with_pinocchio(name):
    rng = np.random.default_rng(13)
    model, robot = terms_model(name, rng)
    check_against_pinocchio(model, robot, rng)


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), dof=st.integers(1, 4))
def test_random_chains_with_armature_and_friction_agree_with_pinocchio(seed, dof):
    rng = np.random.default_rng(seed)
    robot = with_terms(random_robot(seed, dof), rng)
    check_against_pinocchio(with_joint_terms(derive(robot)), robot, rng, states=3)


def test_without_friction_or_armature_the_model_is_unchanged():
    model = model_of("planar2")
    assert with_joint_terms(model) is model
    assert not load_robot("panda").has_friction and not load_robot("ur5").has_friction


@settings(max_examples=50, deadline=None)
@given(qd=st.floats(-50, 50), fv=st.floats(0, 10), fc=st.floats(0, 10),
       eps=st.floats(1e-3, 1.0), smooth=st.booleans())
def test_friction_dissipates_without_the_offset(qd, fv, fc, eps, smooth):
    """q̇ τ_f ≥ 0 when the offset is 0, for both the sgn and the tanh form."""
    friction = JointFriction(fv, fc, eps if smooth else None, 0)
    value = float(friction.torque(sp.Float(qd)))
    assert qd * value >= 0.0
    switch = np.tanh(qd / eps) if smooth else np.sign(qd)
    assert value == pytest.approx(fv * qd + fc * switch, rel=1e-12, abs=1e-12)


# --------------------------------------------------------------------------- descriptions
FRICTION_TOML = """
[parameters]
fv = { value = 0.7, runtime = true }
Jm = { value = 0.002, runtime = true }
"""


def planar2_terms_document() -> str:
    """planar2 with friction (sgn, with offset; tanh) and both armature forms."""
    text = (ROBOTS / "planar2.toml").read_text()
    text = text.replace('name = "planar2"', 'name = "planar2f"')
    text = text.replace('g = { value = 9.8,', 'fv = { value = 0.7, runtime = true }\n'
                        'Jm = { value = 0.002, runtime = true }\ng = { value = 9.8,')
    text = text.replace('point = [0, 0, 0]\n', 'point = [0, 0, 0]\nfriction = { viscous = "fv", '
                        'coulomb = 1.5, offset = 0.2 }\nrotor_inertia = "Jm"\ngear_ratio = 50\n')
    text = text.replace('point = [0, 0, "-l1"]\n', 'point = [0, 0, "-l1"]\nfriction = { viscous '
                        '= 0.3, coulomb = 0.8, smooth = 0.05 }\narmature = 1.5\n')
    return text


def test_toml_keys_give_the_friction_and_armature(tmp_path):
    path = tmp_path / "planar2f.toml"
    path.write_text(planar2_terms_document())
    robot = load_robot(path)
    first, second = robot.joints
    assert str(first.friction.viscous) == "fv" and first.friction.smooth is None
    assert float(first.friction.coulomb) == 1.5 and float(first.friction.offset) == 0.2
    assert armature_of(robot) == pytest.approx([0.002 * 50**2, 1.5])
    assert armature_of(robot, {"Jm": 0.01}) == pytest.approx([0.01 * 2500, 1.5])
    assert float(second.friction.smooth) == 0.05


def test_dh_joints_take_friction_and_armature(tmp_path):
    data = tomllib.loads((ROBOTS / "puma560_dh.toml").read_text())
    data["joints"][0]["friction"] = {"viscous": 1.0, "coulomb": "2.0"}
    data["joints"][1]["armature"] = 0.5
    from codegen.loaders.dh import robot_from_dh_dict

    robot = robot_from_dh_dict(data, "puma.toml")
    assert float(robot.joints[0].friction.coulomb) == 2.0
    assert armature_of(robot)[1] == 0.5 and robot.has_armature and robot.has_friction


def test_urdf_dynamics_are_viscous_and_coulomb(tmp_path):
    text = f"""<robot name="r"><link name="a">{INERTIAL}</link><link name="b">{INERTIAL}</link>
      <joint name="j" type="continuous"><parent link="a"/><child link="b"/>
      <axis xyz="0 0 1"/><dynamics damping="0.25" friction="1.5"/></joint></robot>"""
    robot = load_robot(write(tmp_path, text))
    friction = robot.joints[0].friction
    assert (float(friction.viscous), float(friction.coulomb)) == (0.25, 1.5)
    assert friction.smooth is None and float(friction.offset) == 0


def _joint_doc(**keys) -> dict:
    doc = base_document()
    doc["joints"][0].update(keys)
    return doc


BAD_JOINT = [
    ("viscous", {"friction": {"viscous": -0.1}}, "joints[0].friction.viscous", "negative"),
    ("coulomb", {"friction": {"coulomb": "-m1"}}, "joints[0].friction.coulomb", "negative"),
    ("smooth-zero", {"friction": {"coulomb": 1, "smooth": 0}}, "joints[0].friction.smooth",
     "eps > 0"),
    ("smooth-negative", {"friction": {"smooth": -0.1}}, "joints[0].friction.smooth",
     "not positive"),
    ("friction-key", {"friction": {"static": 1}}, "joints[0].friction.static", "allowed keys"),
    ("friction-type", {"friction": 0.3}, "joints[0].friction", "expected a table"),
    ("armature", {"armature": -1}, "joints[0].armature", "must be >= 0"),
    ("rotor", {"rotor_inertia": -1e-4, "gear_ratio": 100}, "joints[0].rotor_inertia",
     "negative"),
    ("both-forms", {"armature": 0.1, "rotor_inertia": 1e-4, "gear_ratio": 100},
     "joints[0].rotor_inertia", "not both"),
    ("ratio-alone", {"gear_ratio": 100}, "joints[0].gear_ratio", "needs rotor_inertia"),
    ("rotor-alone", {"rotor_inertia": 1e-4}, "joints[0].rotor_inertia", "needs gear_ratio"),
    ("not-finite", {"friction": {"viscous": "1e400"}}, "joints[0].friction.viscous", ""),
]


@pytest.mark.parametrize("case", BAD_JOINT, ids=[c[0] for c in BAD_JOINT])
def test_bad_friction_or_armature_is_a_one_line_error(tmp_path, case):
    _, keys, key, fragment = case
    expect(write_toml(tmp_path, _joint_doc(**keys)), key, fragment)


def test_bad_urdf_dynamics_is_an_error(tmp_path):
    text = f"""<robot name="r"><link name="a">{INERTIAL}</link><link name="b">{INERTIAL}</link>
      <joint name="j" type="continuous"><parent link="a"/><child link="b"/>
      <dynamics damping="-1"/></joint></robot>"""
    expect(write(tmp_path, text), "joint 'j' <dynamics> damping", "negative")


# --------------------------------------------------------------------------- URDF-based TOML
PANDA = shipped_path("panda")
LOCK = '["panda_finger_joint1", "panda_finger_joint2"]'


def urdf_toml(tmp_path: Path, body: str, name: str = "payload.toml") -> Path:
    path = tmp_path / name
    path.write_text(f'name = "panda_payload"\nurdf = "{PANDA}"\ntip = "panda_hand_tcp"\n'
                    f'lock = {LOCK}\njoint_dynamics = false\n{body}')
    return path


BAD_URDF_TOML = [
    ("joint", '[joints.elbow]\narmature = 0.1\n', "joints.elbow", "no moving joint"),
    ("link", '[links.panda_hand]\nmass = 1\n', "links.panda_hand", "no moving link"),
    ("g", '[parameters]\ng = 9.8\n', "parameters.g", "rename"),
    ("mass", '[links.panda_link7]\nmass = -1\n', "links.panda_link7.mass", "positive"),
    ("key", '[links.panda_link7]\nvolume = 1\n', "links.panda_link7.volume", "allowed keys"),
    ("friction", '[joints.panda_joint2]\nfriction = { coulomb = -1 }\n',
     "joints.panda_joint2.friction.coulomb", "negative"),
    ("both", '[joints.panda_joint2]\narmature = 1\nrotor_inertia = 1\ngear_ratio = 2\n',
     "joints.panda_joint2.rotor_inertia", "not both"),
]


@pytest.mark.parametrize("case", BAD_URDF_TOML, ids=[c[0] for c in BAD_URDF_TOML])
def test_bad_urdf_toml_override_is_a_one_line_error(tmp_path, case):
    _, body, key, fragment = case
    expect(urdf_toml(tmp_path, body), key, fragment)


def test_urdf_toml_path_is_relative_to_the_toml(tmp_path):
    (tmp_path / "sub").mkdir()
    path = tmp_path / "sub" / "arm.toml"
    path.write_text('name = "arm"\nurdf = "arm.urdf"\n')
    expect(path, "urdf", "arm.urdf", "relative to this file")
    text = f"""<robot name="r"><link name="a">{INERTIAL}</link><link name="b">{INERTIAL}</link>
      <joint name="j" type="continuous"><parent link="a"/><child link="b"/>
      <dynamics damping="0.5"/></joint></robot>"""
    (tmp_path / "sub" / "arm.urdf").write_text(text)
    robot = load_robot(path)
    assert robot.name == "arm" and float(robot.joints[0].friction.viscous) == 0.5


def payload_document(tmp_path: Path) -> Path:
    """panda with a runtime payload (mass m_p at c_p in panda_link7's frame) added to the
    link-7 body: mass, COM and inertia written as expressions of m_p."""
    plain = load_robot("panda")
    pin_model = pinocchio_urdf()
    body = pin_model.inertias[pin_model.getJointId("panda_joint7")]
    m, c, inertia = float(body.mass), [float(x) for x in body.lever], np.array(body.inertia)
    cp = [0.01, -0.02, 0.15]
    com = [f"({m!r}*{c[i]!r} + m_p*{cp[i]!r})/({m!r} + m_p)" for i in range(3)]
    # I about the new COM: I_body + m m_p/(m + m_p) (|d|² 1 − d dᵀ), d = c_p − c_body
    d = np.array(cp) - np.array(c)

    def entry(i, j):
        shift = float((i == j) * d @ d - d[i] * d[j])
        return f"{float(inertia[i, j])!r} + {m!r}*m_p/({m!r} + m_p)*{shift!r}"

    tensor = [[entry(i, j) for j in range(3)] for i in range(3)]
    rows = ", ".join("[" + ", ".join(f'"{x}"' for x in row) + "]" for row in tensor)
    assert plain.links[-1].name == "panda_link7"
    return urdf_toml(tmp_path, f"""
[parameters]
m_p = {{ value = 0.5, runtime = true, unit = "kg", doc = "payload mass" }}

[joints.panda_joint1]
friction = {{ viscous = 0.2, coulomb = 0.5, smooth = 0.1 }}
armature = 0.3

[joints.panda_joint4]
rotor_inertia = 1e-4
gear_ratio = 100

[links.panda_link7]
mass = "{m!r} + m_p"
com = [{", ".join(f'"{x}"' for x in com)}]
inertia = [{rows}]
"""), cp


@functools.cache
def pinocchio_urdf() -> pin.Model:
    """Pinocchio's own URDF parser on the shipped panda.urdf, fingers locked."""
    model = pin.buildModelFromUrdf(str(PANDA))
    locked = [model.getJointId(j) for j in ("panda_finger_joint1", "panda_finger_joint2")]
    model = pin.buildReducedModel(model, locked, pin.neutral(model))
    model.gravity.linear = np.array([0.0, 0.0, -9.81])
    return model


def test_urdf_toml_payload_is_pinocchio_with_that_payload(tmp_path):
    """One model for every payload: at m_p = 0.5 and 2.0 kg, M, τ and q̈ equal Pinocchio's
    URDF model with the payload's inertia added to joint 7's body and the armature set."""
    path, cp = payload_document(tmp_path)
    robot = load_robot(path)
    assert [p.name for p in robot.runtime_parameters] == ["g", "m_p"]
    model = with_joint_terms(derive(robot))
    f = model.lambdify(["M", "h", "tau"], ["q", "qd", "qdd", "p"])
    rng = np.random.default_rng(5)
    for payload in (0.5, 2.0):
        ref_model = pinocchio_urdf().copy()
        joint7 = ref_model.getJointId("panda_joint7")
        ref_model.inertias[joint7] = ref_model.inertias[joint7] + pin.Inertia(
            payload, np.array(cp), np.zeros((3, 3)))
        armature = np.zeros(7)
        armature[0], armature[3] = 0.3, 1e-4 * 100**2
        ref_model.armature = armature
        for _ in range(3):
            q, qd, qdd = rng.uniform(-np.pi, np.pi, size=(3, 7))
            mass, h, tau = (np.asarray(v, dtype=float) for v in f(q, qd, qdd, [9.81, payload]))
            ref = dynamics(ref_model, q, qd, qdd)
            tau_f = np.zeros(7)
            tau_f[0] = 0.2 * qd[0] + 0.5 * np.tanh(qd[0] / 0.1)
            assert_close(mass, ref["M"], 1e-9, f"M at m_p = {payload}")
            assert_close(tau.ravel(), ref["tau"] + tau_f, 1e-9, f"tau at m_p = {payload}")
            qdd_pin = pin.aba(ref_model, ref_model.createData(), q, qd, tau.ravel() - tau_f)
            assert_close(np.linalg.solve(mass, tau.ravel() - h.ravel()), qdd_pin, 1e-9,
                         f"qdd at m_p = {payload}")


def test_panda_friction_is_gaz_2019_in_smooth_form():
    """The shipped panda_friction: the sigmoid of Gaz et al. 2019 at high speed, panda's
    links unchanged, panda itself without friction."""
    robot, panda = load_robot("panda_friction"), load_robot("panda")
    assert robot.links == panda.links and not robot.has_armature
    phi1 = np.array([0.54615, 0.87224, 0.64068, 1.2794, 0.83904, 0.30301, 0.56489])
    phi2 = np.array([5.1181, 9.0657, 10.136, 5.5903, 8.3469, 17.133, 10.336])
    phi3 = np.array([0.039533, 0.025882, -0.04607, 0.036194, 0.026226, -0.021047, 0.0035526])

    def sigmoid(v):
        return phi1 / (1 + np.exp(-phi2 * (v + phi3))) - phi1 / (1 + np.exp(-phi2 * phi3))

    for v in (-2.0, -1.5, 1.5, 2.0):
        assert_close(closed_form(robot, np.full(7, v)), sigmoid(v), 1e-4, f"qd = {v}")
    low = np.linspace(-1, 1, 201)
    worst = max(np.abs(closed_form(robot, np.full(7, v)) - sigmoid(v)).max() for v in low)
    assert worst < 0.08


# --------------------------------------------------------------------------- generated code
@pytest.fixture(scope="module")
def planar2f(tmp_path_factory):
    """planar2 with friction and armature, generated and imported (C, numpy, CasADi)."""
    root = tmp_path_factory.mktemp("friction")
    path = root / "planar2f.toml"
    path.write_text(planar2_terms_document())
    generate(load_robot(path), root / "out")
    return import_generated(root / "out", "planar2f"), load_robot(path)


def backends_of(pkg) -> dict:
    casadi_functions = pkg.PACKAGE.casadi_functions

    def via_casadi(fn, *args, p):
        out = np.array(casadi_functions[fn](*args, p), dtype=float)
        return out.reshape((2, 2)) if fn in ("mass_matrix", "coriolis_matrix") else out.ravel()

    return {
        "c": lambda fn, *args, p: getattr(pkg, fn)(*args, p=p),
        "numpy": lambda fn, *args, p: getattr(pkg.PACKAGE.numpy, fn)(*args, p=p),
        "casadi": via_casadi,
        "casadi-c": lambda fn, *args, p: getattr(pkg.PACKAGE.casadi_c, fn)(*args, p=p),
    }


@pytest.mark.parametrize("backend", ["c", "numpy", "casadi", "casadi-c"])
def test_every_function_is_consistent_with_m_qdd_plus_h(planar2f, backend):
    """M q̈ + h = τ, h = C q̇ + G + τ_f, forward = inverse⁻¹, friction = closed form,
    NTSM/FNTSM at zero error = inverse dynamics; at default and other parameters."""
    pkg, robot = planar2f
    call = backends_of(pkg)[backend]
    rng = np.random.default_rng(11)
    names = [x.name for x in robot.runtime_parameters]
    for scale in (1.0, 1.3):
        values = {k: v * scale for k, v in robot.values().items()}
        p = np.array([values[k] for k in names])
        for _ in range(4):
            q, qd, qdd = rng.uniform(-2, 2, size=(3, 2))
            if _ == 0:
                qd[0] = 0.0          # sgn(0) = 0
            mass = call("mass_matrix", q, p=p)
            h = call("nonlinear_effects", q, qd, p=p)
            tau = call("inverse_dynamics", q, qd, qdd, p=p)
            tau_f = call("friction_torque", qd, p=p)
            assert_close(tau_f, closed_form(robot, qd, values), 1e-12, "friction")
            assert_close(tau, mass @ qdd + h, 1e-12, "M qdd + h")
            assert_close(h, call("coriolis_matrix", q, qd, p=p) @ qd + call("gravity", q, p=p)
                         + tau_f, 1e-12, "h = C qd + G + tau_f")
            assert_close(call("forward_dynamics", q, qd, tau, p=p), qdd, 1e-9, "forward")
            for law in ("ntsm_torque", "fntsm_torque"):
                law_tau = call(law, q, qd, q, qd, qdd, PAPER_GAINS.vector(2), p=p)
                assert_close(law_tau, tau, 1e-12, law)
    rigid = model_of("planar2").lambdify(["M"], ["q", "qd", "qdd", "p"])
    q = np.array([0.3, -0.7])
    p = np.array([robot.values()[k] for k in names])
    base = np.asarray(rigid(q, q, q, p[[names.index(x.name) for x in
                                  model_of("planar2").robot.runtime_parameters]])[0])
    assert_close(call("mass_matrix", q, p=p) - base, np.diag(armature_of(robot)), 1e-12,
                 "armature on the diagonal only")


def test_rigid_robots_generate_no_friction_function(planar2f):
    pkg, _ = planar2f
    assert "friction_torque" in pkg.PACKAGE.manifest.function_names
    assert "friction_torque" not in import_generated(
        Path(__file__).resolve().parents[1] / "generated", "planar2").PACKAGE.manifest \
        .function_names


def test_puma560_friction_is_corke_referred_to_the_joints():
    """Corke's motor-side Jm, G, B, Tc = [Tc+, Tc-]: at the joint a = Jm G², and at
    q̇ = ±v the torque is B G² q̇ plus |G| times the Tc of the motor's direction (G q̇)."""
    robot, puma = load_robot("puma560_friction"), load_robot("puma560")
    assert robot.links == puma.links
    jm = np.array([200e-6, 200e-6, 200e-6, 33e-6, 33e-6, 33e-6])
    gear = np.array([-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686])
    viscous = np.array([1.48e-3, .817e-3, 1.38e-3, 71.2e-6, 82.6e-6, 36.7e-6])
    tc = np.array([[.395, -.435], [.126, -.071], [.132, -.105], [11.2e-3, -16.9e-3],
                   [9.26e-3, -14.5e-3], [3.96e-3, -10.5e-3]])
    assert_close(armature_of(robot), jm * gear**2, 1e-12, "armature")
    for v in (-0.7, 0.7):
        motor = gear * v
        coulomb = np.where(motor > 0, tc[:, 0], tc[:, 1])       # motor-side, signed
        expected = viscous * gear**2 * v + gear * coulomb
        assert_close(closed_form(robot, np.full(6, v)), expected, 1e-12, f"qd = {v}")


def test_simulation_kernel_plant_has_the_friction_and_armature(planar2f):
    """The kernel's RK4 trajectory equals RK4 of the numeric path's plant (armature and
    friction in numpy, apart from SymPy) under the torques the kernel applied."""
    from sim import numeric, toolchain
    from sim.reference import paper_reference
    from sim.simulate import Simulator

    pkg, robot = planar2f
    try:
        sim = Simulator(pkg.PACKAGE)
    except toolchain.CompilerUnavailable as exc:
        pytest.skip(f"no C compiler: {exc}")
    dt, steps = 1e-3, 200
    q_ref, qd_ref, _ = paper_reference(np.zeros(1))
    q0, qd0 = q_ref[0] + 0.05, qd_ref[0]
    traj = sim.run("fntsm", PAPER_GAINS, paper_reference, q0, qd0, duration=dt * steps,
                   dt=dt)
    plant = robot.numeric()
    assert plant.armature[0] == pytest.approx(0.002 * 2500) and plant.friction[1, 2] == 0.05

    def accel(x, tau):
        return np.concatenate([x[2:], numeric.forward_dynamics(plant, x[:2], x[2:], tau)])

    x = np.concatenate([q0, qd0])
    for k in range(steps):
        tau = traj.tau[k]
        k1 = accel(x, tau)
        k2 = accel(x + dt / 2 * k1, tau)
        k3 = accel(x + dt / 2 * k2, tau)
        k4 = accel(x + dt * k3, tau)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert_close(np.concatenate([traj.q[-1], traj.qd[-1]]), x, 1e-9, "kernel plant")
