"""What the benchmark evaluates: one robot's functions, its states and their references.

A :class:`Case` holds a robot's generated package, its description, a pool of random
states (every input of every function, ``MAX_BATCH`` rows; the first ``POOL`` rows are
the single-call states, cycled by the timing loops) and the numeric path's outputs at
the first ``CHECK`` states. Every backend is checked against those outputs first
(:func:`max_error`, relative to max(1, |ref|)); a backend off by more than
:data:`RTOL` is a mismatch and gets no time.

A floating robot (:attr:`Robot.floating`) has no numeric path: its q holds nq = n + 7
(the base quaternion a random unit one), its rates nv = n + 6, and its references are
Pinocchio's Python calls on :func:`sim.pinocchio_model.pinocchio_model` (its spec's
``pinocchio.python``); a function without a counterpart there is skipped.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from codegen.emit import function_set
from codegen.emit.function_spec import ARMATURE, FRICTION
from codegen.loaders import load_robot
from codegen.manifest import Manifest
from codegen.robot import Robot
from sim import kinematics, numeric

#: The functions benchmarked (their specs' ``bench``), in output order (``fntsm_torque``
#: only when generated).
FUNCTIONS = tuple(s.name for s in function_set.SPECS if s.bench)
RTOL = 1e-9
POOL = 256      # single-call states, cycled
CHECK = 8       # states every backend is checked on
SEED = 20151212


def max_error(values: Any, reference: np.ndarray) -> float:
    """max |values − ref| / max(1, max |ref|) over the states (values: CHECK × output)."""
    values = np.asarray(values, dtype=float).reshape(reference.shape)
    scale = np.maximum(1.0, np.abs(reference).reshape(len(reference), -1).max(axis=1))
    diff = np.abs(values - reference).reshape(len(reference), -1).max(axis=1)
    err = diff / scale
    return float(np.max(err)) if np.all(np.isfinite(err)) else float("inf")


def bench_gains(dof: int) -> np.ndarray | None:
    """Valid FNTSM gains (the paper's for two joints), or None without codegen.gains."""
    try:
        control = importlib.import_module("codegen.gains")
    except ImportError:
        return None
    if dof == 2 and hasattr(control, "PAPER_GAINS"):
        return control.PAPER_GAINS.vector(dof)
    gains = control.Gains(c=55.0, beta=20.0, k=10.0, p=5, q=3, r=3.0, switching="sign",
                          units="deg")
    return gains.vector(dof)


def fntsm_reference(robot, q, qd, q_ref, qd_ref, qdd_ref, gains) -> np.ndarray:
    """The FNTSM law of :mod:`codegen.control` in numpy on the numeric path's M and h."""
    n = len(q)
    c, beta, k, phi = (gains[i * n:(i + 1) * n] for i in range(4))
    p, qq, r, mass_scaled, kappa = gains[4 * n:]
    ratio = p / qq
    big1, big2 = kappa * (q_ref - q), kappa * (qd_ref - qd)
    fast = np.abs(big1) ** (r - 1)
    s = big1 + beta * big1 * fast + c * big2 * np.abs(big2) ** (ratio - 1)
    sgn = np.sign(s)
    use_sat = (np.sign(phi) + np.sign(phi) ** 2) / 2
    width = use_sat * phi + 1 - use_sat
    z = s / width
    sw = sgn + use_sat * (z / np.maximum(1.0, np.abs(z)) - sgn)
    u = (qq / p) / (c * kappa) * (1 + r * beta * fast) * np.sign(big2) * np.abs(big2) ** (2 - ratio)
    ksw = k * sw
    accel = qdd_ref + u + mass_scaled * ksw
    return (numeric.mass_matrix(robot, q) @ accel + numeric.nonlinear_effects(robot, q, qd)
            + (1 - mass_scaled) * ksw)


# --- passivity torque (issue 13, item 5): no Pinocchio counterpart
def passivity_reference(robot, q, qd, qd_r, qdd_r) -> np.ndarray:
    """M q̈_r + C(q, q̇) q̇_r + G + τ_f(q̇) assembled from the numeric path's M, C, G, τ_f."""
    return (numeric.mass_matrix(robot, q) @ qdd_r + numeric.coriolis_matrix(robot, q, qd) @ qd_r
            + numeric.gravity(robot, q) + numeric.friction_torque(robot, qd))


def numeric_function(name: str, robot: Robot | None = None):
    """The numeric path's ``f(numeric_robot, *inputs)`` (no p) for a generated function
    name: its spec's ``reference``; those that need the description ``robot`` too (the
    regressors: π's link frames) get it bound first."""
    spec = function_set.spec(name)
    if spec.reference is None:
        raise ValueError(f"{name} has no numeric reference")
    module, attr = spec.reference.split(":")
    f = getattr(importlib.import_module(module), attr)
    return functools.partial(f, robot) if spec.reference_takes_robot else f


@dataclass
class Function:
    """One generated function of a robot, from the manifest."""

    name: str
    inputs: list[str]            # argument names in order, p included when present
    sizes: dict[str, int]
    output_shape: tuple[int, ...]    # several outputs: (their total size,), concatenated
    operations: int

    @property
    def state_inputs(self) -> list[str]:
        return [a for a in self.inputs if a != "p"]

    @property
    def output_size(self) -> int:
        return int(np.prod(self.output_shape))


@dataclass
class Case:
    """A robot under benchmark: package, description, states, references."""

    name: str
    package: Any                 # sim.loader.GeneratedPackage
    robot: Robot
    functions: dict[str, Function]
    states: dict[str, np.ndarray]       # input name -> (MAX_BATCH, size)
    references: dict[str, np.ndarray] = field(default_factory=dict)  # CHECK × output
    skipped: dict[str, str] = field(default_factory=dict)            # function -> why

    @property
    def dof(self) -> int:
        return self.robot.dof

    @functools.cached_property
    def numeric_robot(self):
        return self.robot.numeric()

    def pinocchio_lacks(self, function: str, *, armature_known: bool) -> str | None:
        """Why Pinocchio cannot evaluate ``function`` as ours includes it, or None.

        Its algorithms model no joint friction (h, τ, q̈ include τ_f here); a model
        without ``armature`` (``armature_known=False``, the C++ loop's) lacks it in M,
        τ and q̈.
        """
        terms = function_set.spec(function).terms
        if self.robot.has_friction and FRICTION in terms:
            return "Pinocchio's algorithms model no joint friction"
        if not armature_known and self.robot.has_armature and ARMATURE in terms:
            return "the C++ loop's model has no armature"
        return None

    @functools.cached_property
    def pinocchio_model(self):
        from sim.pinocchio_model import pinocchio_model

        return pinocchio_model(self.robot)

    @functools.cached_property
    def pinocchio_contacts(self):
        """The robot's contacts as Pinocchio constraint models (:mod:`sim.bench.contacts`)."""
        from sim.bench.contacts import pinocchio_contacts

        return pinocchio_contacts(self.robot)

    @functools.cached_property
    def pinocchio_tool_model(self):
        """(model, tool frame id): the model above with the tool frame (kinematics)."""
        return kinematics.pinocchio_tool_model(self.robot)

    def pinocchio_output(self, function: str, value: np.ndarray) -> np.ndarray:
        """Pinocchio's output in ours (its spec's ``pinocchio.convert``): crba's upper
        triangle mirrored; its regressor Y_pin T in π's convention
        (:mod:`codegen.regressor`). The [v; ω] rows of the Python calls are the caller's
        (the C++ loop's output is reordered already)."""
        convert = function_set.spec(function).pinocchio.convert
        if convert == "mirror_upper":
            return np.triu(value) + np.triu(value, 1).T
        if convert == "regressor_map":
            return value @ pinocchio_map(self.robot)
        return value

    def args(self, function: Function, k: int) -> list[np.ndarray]:
        """The state inputs of ``function`` at state ``k`` (p apart)."""
        return [self.states[a][k] for a in function.state_inputs]

    def batch(self, function: Function, size: int) -> list[np.ndarray]:
        return [self.states[a][:size] for a in function.state_inputs]

    @property
    def p(self) -> np.ndarray | None:
        return self.states["p"][0] if "p" in self.states else None


def load_case(name: str, functions: list[str] | None, max_batch: int,
              robot: Robot | None = None, package: Any = None) -> Case:
    """Import ``generated.<name>`` (or take ``package`` and ``robot``, a user's
    description), draw the states and evaluate the numeric path."""
    if package is None:
        package = importlib.import_module(f"generated.{name}").PACKAGE
    robot = robot if robot is not None else load_robot(name)
    wanted = functions or list(FUNCTIONS)
    table: dict[str, Function] = {}
    for f in package.manifest.functions:
        if f.name in FUNCTIONS and f.name in wanted:
            sizes = {a.name: a.size for a in f.inputs}
            shape = f.output.shape if not f.more_outputs else (sum(a.size for a in f.outputs),)
            table[f.name] = Function(f.name, list(f.input_names), sizes, shape, f.operations)
    ordered = {n: table[n] for n in FUNCTIONS if n in table}
    case = Case(name, package, robot, ordered, draw_states(package.manifest, max_batch))
    if "fntsm_torque" in ordered and "gains" not in case.states:
        case.skipped["fntsm_torque"] = "codegen.gains has no valid gains"
        del ordered["fntsm_torque"]
    if robot.floating:
        pinocchio_references(case)
        return case
    for f in ordered.values():
        ref = numeric_function(f.name, robot)
        case.references[f.name] = np.array([
            np.reshape(ref(case.numeric_robot, *case.args(f, k)), f.output_shape)
            for k in range(CHECK)])
    return case


def pinocchio_references(case: Case) -> None:
    """A floating robot's references: Pinocchio's Python call of each function on the
    model of :func:`sim.pinocchio_model.pinocchio_model` (armature included) at the first
    ``CHECK`` states, in our convention (:meth:`Case.pinocchio_output`); the functions it
    lacks (no counterpart, friction) are moved to ``case.skipped``."""
    model = case.pinocchio_model
    data = model.createData()
    for name, f in list(case.functions.items()):
        counterpart = function_set.spec(name).pinocchio
        why = ("no Pinocchio counterpart" if counterpart is None or counterpart.tool_frame
               else case.pinocchio_lacks(name, armature_known=True))
        if why:
            case.skipped[name] = f"floating base: no reference ({why})"
            del case.functions[name]
            continue
        if counterpart.constraints:   # on the robot's contacts: sim.bench.contacts
            from sim.bench import contacts

            if counterpart.baumgarte_kd and "correction" not in case.states:
                case.states["correction"] = contacts.baumgarte_correction(
                    case.pinocchio_contacts, case.states["q"], case.states["qd"])
            call = contacts.python_call(case.pinocchio_contacts, counterpart)
            kinds = case.pinocchio_contacts.kinds
            case.references[name] = np.array([
                contacts.ours(kinds, counterpart, call(*case.args(f, k))).reshape(
                    f.output_shape) for k in range(CHECK)])
            continue
        call = pinocchio_call(model, data, counterpart)
        swap = counterpart.convert == "linear_first"   # [v; ω] / [l; k] rows as ours

        def ours(value, swap=swap):
            return np.concatenate([value[3:], value[:3]]) if swap else value
        case.references[name] = np.array([
            np.reshape(ours(case.pinocchio_output(name, call(*case.args(f, k)))),
                       f.output_shape)
            for k in range(CHECK)])


def pinocchio_call(model, data, counterpart):
    """``pin.<python>(model, data, *inputs)`` as a function of the inputs returning an
    array (Pinocchio's layout): with a = 0 appended where ``counterpart.zero_acceleration``,
    read from ``data.<counterpart.data>`` where that is given, a ``Force`` or ``Motion``
    as its 6-vector."""
    import pinocchio as pin

    function = getattr(pin, counterpart.python)
    zero = (np.zeros(model.nv),) if counterpart.zero_acceleration else ()
    member = counterpart.data

    def call(*inputs):
        value = function(model, data, *inputs, *zero)
        if member:
            name, _, index = member.partition("[")
            value = getattr(data, name)
            value = value[int(index.rstrip("]"))] if index else value
        return np.array(getattr(value, "vector", value), dtype=float)
    return call


def draw_states(manifest: Manifest, size: int) -> dict[str, np.ndarray]:
    """Random inputs: angles and rates in [−π, π], references near the state, p at defaults
    (a floating base's: :func:`floating_states`)."""
    if manifest.floating:
        return floating_states(manifest, size)
    rng = np.random.default_rng(SEED)
    n = manifest.dof
    size = max(size, POOL)
    states = {name: rng.uniform(-np.pi, np.pi, (size, n)) for name in ("q", "qd", "qdd", "tau")}
    states["q_ref"] = states["q"] + rng.normal(0.0, 0.1, (size, n))
    states["qd_ref"] = states["qd"] + rng.normal(0.0, 0.1, (size, n))
    states["qdd_ref"] = rng.uniform(-1.0, 1.0, (size, n))
    states["qd_r"] = states["qd"] + rng.normal(0.0, 0.1, (size, n))   # passivity_torque
    states["qdd_r"] = rng.uniform(-1.0, 1.0, (size, n))
    gains = bench_gains(n)
    if gains is not None:
        states["gains"] = np.tile(gains, (size, 1))
    defaults = list(manifest.param_defaults)
    if defaults:
        states["p"] = np.tile(np.asarray(defaults, dtype=float), (size, 1))
    return states


def floating_states(manifest: Manifest, size: int) -> dict[str, np.ndarray]:
    """A floating base's random inputs: q = [p; unit quaternion (x, y, z, w); joints] with
    p in [−1, 1], the quaternion normalised normals (uniform on the sphere), the joints
    in [−π, π]; the rates qd, qdd, tau (nv) in [−π, π]; p at its defaults."""
    rng = np.random.default_rng(SEED)
    size, nv = max(size, POOL), manifest.nv
    quaternion = rng.normal(size=(size, 4))
    quaternion /= np.linalg.norm(quaternion, axis=1, keepdims=True)
    states = {"q": np.hstack([rng.uniform(-1.0, 1.0, (size, 3)), quaternion,
                              rng.uniform(-np.pi, np.pi, (size, manifest.dof))])}
    states.update({name: rng.uniform(-np.pi, np.pi, (size, nv))
                   for name in ("qd", "qdd", "tau")})
    defaults = list(manifest.param_defaults)
    if defaults:
        states["p"] = np.tile(np.asarray(defaults, dtype=float), (size, 1))
    return states


# --------------------------------------------------------------------- regressor (issue 15)
@functools.cache
def _base_columns(robot: Robot) -> tuple[int, ...]:
    from codegen.base_parameters import base_parameters

    return base_parameters(robot).independent


def pinocchio_map(robot: Robot) -> np.ndarray:
    """T (10n × 10n) with π_pin = T π, so Y = Y_pin T: each link's ten parameters in
    Pinocchio's joint frame (:mod:`sim.pinocchio_model`: the link frame's origin, z along
    the axis) and Pinocchio's order; on a floating base the base link's ten first (the
    free-flyer's frame is the base frame: Pinocchio's order alone)."""
    from codegen.regressor import PINOCCHIO_ORDER, rotation_map
    from sim.pinocchio_model import joint_numbers

    joints, _ = joint_numbers(robot)
    n, first = robot.dof, 10 if robot.floating else 0
    t, frames = np.zeros((first + 10 * n, first + 10 * n)), []   # joint frames' axes
    if robot.floating:
        t[:10, :10] = rotation_map(np.eye(3))[list(PINOCCHIO_ORDER)]
    for i, joint in enumerate(joints):
        frames.append((frames[joint.parent] if joint.parent >= 0 else np.eye(3)) @ joint.rotation)
        k = first + 10 * i
        t[k:k + 10, k:k + 10] = rotation_map(frames[i])[list(PINOCCHIO_ORDER)]
    return t


def base_regressor_reference(robot: Robot, numeric_robot, q, qd, qdd) -> np.ndarray:
    """Y₁: the columns of :func:`regressor_reference` that the base parameters keep."""
    return regressor_reference(robot, numeric_robot, q, qd, qdd)[:, list(_base_columns(robot))]


def regressor_reference(robot: Robot, numeric_robot, q, qd, qdd) -> np.ndarray:
    """Y (n × P) of :mod:`codegen.regressor`'s convention, independently: column (j, k) is
    the rigid RNEA of the arm whose only inertia is link j's with π_j = e_k (moved from
    the link frame, origin on joint j, base axes at home, to the COM frame, where
    :mod:`sim.numeric` takes it: 𝓘_C = Adᵀ 𝓘 Ad); the joint terms' columns are q̇ᵢ,
    sgn(q̇ᵢ) or tanh(q̇ᵢ/ε), 1 and q̈ᵢ."""
    return _regressor_columns(robot, numeric_robot, qd, qdd,
                              lambda rigid: numeric.rnea(rigid, q, qd, qdd))


def passivity_regressor_reference(robot: Robot, numeric_robot, q, qd, qd_r,
                                  qdd_r) -> np.ndarray:
    """Y_r (n × P) of the passivity torque, π's columns as :func:`regressor_reference`'s:
    column (j, k) is M q̈_r + C(q, q̇) q̇_r + G of the rigid arm whose only inertia is link
    j's π_j = e_k (the numeric path's M and Christoffel C, and G as the RNEA at rest:
    ``numeric.gravity`` takes the COM at the frame's origin, which e_k's 𝓘 does not have);
    the joint terms' columns are q̇ᵢ, sgn(q̇ᵢ) or tanh(q̇ᵢ/ε), 1 and q̈_{r,i}."""
    rest = np.zeros_like(qd)

    def rigid_torque(rigid):
        return (numeric.mass_matrix(rigid, q) @ qdd_r
                + numeric.coriolis_matrix(rigid, q, qd) @ qd_r
                + numeric.rnea(rigid, q, rest, rest))
    return _regressor_columns(robot, numeric_robot, qd, qdd_r, rigid_torque)


def base_passivity_regressor_reference(robot: Robot, numeric_robot, q, qd, qd_r,
                                       qdd_r) -> np.ndarray:
    """Y_r1: the columns of :func:`passivity_regressor_reference` the base parameters keep."""
    return passivity_regressor_reference(robot, numeric_robot, q, qd, qd_r,
                                         qdd_r)[:, list(_base_columns(robot))]


def _regressor_columns(robot: Robot, numeric_robot, qd, qdd, rigid_torque) -> np.ndarray:
    """Columns (j, k): ``rigid_torque`` of the arm whose only inertia is link j's π_j = e_k
    (no friction, no armature), then the joint terms' q̇ᵢ, sgn(q̇ᵢ) or tanh(q̇ᵢ/ε), 1, q̈ᵢ
    (``qdd``: q̈ or q̈_r)."""
    from codegen.regressor import joint_term_columns, link_origins

    n = numeric_robot.dof
    values = robot.values()
    subs = {p.symbol: values[p.name] for p in robot.parameters}
    origins = [np.array(o.xreplace(subs), dtype=float).ravel() for o in link_origins(robot)]
    columns = []
    for j in range(n):
        pose = numeric_robot.homes[j].copy()
        pose[:3, 3] -= origins[j]
        adj = numeric.adjoint(pose)
        for k in range(10):
            pi = np.zeros(10)
            pi[k] = 1.0
            inertias = np.zeros_like(numeric_robot.inertias)
            inertias[j] = adj.T @ _spatial_inertia(pi) @ adj
            rigid = dataclasses.replace(numeric_robot, inertias=inertias, friction=None,
                                        armature=None)
            columns.append(rigid_torque(rigid))
    eps = numeric_robot.friction[:, 2] if numeric_robot.friction is not None else np.zeros(n)
    for i, term in joint_term_columns(robot):
        column = np.zeros(n)
        column[i] = {"Fv": qd[i], "off": 1.0, "Ia": qdd[i],
                     "Fc": np.tanh(qd[i] / eps[i]) if eps[i] > 0 else np.sign(qd[i])}[term]
        columns.append(column)
    return np.column_stack(columns)


def _spatial_inertia(pi: np.ndarray) -> np.ndarray:
    """[[I, ĥ], [−ĥ, m 1]] ([ω; v] order) of ten parameters (m, h, I_xx, I_xy, I_xz, ...)."""
    m, h = pi[0], pi[1:4]
    xx, xy, xz, yy, yz, zz = pi[4:]
    hat = np.array([[0, -h[2], h[1]], [h[2], 0, -h[0]], [-h[1], h[0], 0]])
    out = np.zeros((6, 6))
    out[:3, :3] = [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]
    out[:3, 3:], out[3:, :3], out[3:, 3:] = hat, -hat, m * np.eye(3)
    return out
