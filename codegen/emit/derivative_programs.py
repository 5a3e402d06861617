"""The derivative functions of a robot, as :class:`~codegen.emit.program.Program` objects.

=============================  ==================  ======================================
function                       inputs              outputs
=============================  ==================  ======================================
inverse_dynamics_derivatives   q, qd, qdd, p       ∂τ/∂q, ∂τ/∂q̇ (n × n each; ∂τ/∂q̈ = M)
forward_dynamics_derivatives   q, qd, tau, p       ∂q̈/∂q, ∂q̈/∂q̇, ∂q̈/∂τ = M⁻¹ (n × n each)
linearize                      q, qd, tau, p       A (2n × 2n), B (2n × n) of ẋ = f(x, u)
rk4_step                       x, u, dt, p         x⁺ (2n): one classical Runge-Kutta step
rk4_step_jacobian              x, u, dt, p         x⁺, ∂x⁺/∂x (2n × 2n), ∂x⁺/∂u (2n × n)
=============================  ==================  ======================================

with x = (q, q̇), u = τ, ẋ = f(x, u) = (q̇, q̈(q, q̇, τ)); matrices are row-major, row i
the derivative of output i. The model is the generated one, M q̈ + C q̇ + G + τ_f = τ
with the joints' armature and friction: a smooth friction (tanh) differentiates, a sgn
friction contributes 0 (its derivative away from q̇ = 0; at q̇ = 0 it has none).

Method (chosen by operation count, see README "Derivatives"): ∂τ is the reverse mode
(:func:`codegen.derivatives.reverse_adjoints`, one adjoint per joint torque, all n at
once) of the recursive Newton-Euler straight-line program, symbolically with its exact
zeros, then one CSE with τ itself. ∂q̈ uses ID(q, q̇, FD(q, q̇, τ)) = τ:
∂q̈/∂x = −M⁻¹ ∂τ/∂x at q̈ = FD(q, q̇, τ), ∂q̈/∂τ = M⁻¹, reusing forward_dynamics' LDLᵀ
factors for the 3n right-hand sides. The RK4 Jacobian is the chain rule through the
four stages: J_z1 = [I 0], J_z(i+1) = [I 0] + cᵢ dt ∂kᵢ, ∂kᵢ = Aᵢ J_zi + Bᵢ [0 I].
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

from codegen.derivatives import reverse_adjoints
from codegen.emit.functions import ldlt_solve
from codegen.emit.program import Argument, Program, build_outputs
from codegen.model import Definitions, DynamicsModel
from codegen.symbols import vector

Defs = list[tuple[sp.Symbol, sp.Expr]]

FUNCTION_NAMES = ("inverse_dynamics_derivatives", "forward_dynamics_derivatives", "linearize",
                  "rk4_step", "rk4_step_jacobian")


def _split(definitions: Sequence[tuple[sp.Symbol, sp.Expr]], symbols) -> tuple[Defs, Defs]:
    """The definitions independent of ``symbols`` and those depending on them (in order)."""
    dependent = set(symbols)
    before, after = [], []
    for symbol, expr in definitions:
        if expr.free_symbols & dependent:
            dependent.add(symbol)
            after.append((symbol, expr))
        else:
            before.append((symbol, expr))
    return before, after


def _square(rows: Sequence[Sequence[sp.Expr]], cols: slice) -> list[sp.Expr]:
    return [e for row in rows for e in list(row)[cols]]


class ForwardDerivatives:
    """q̈ = FD(q, q̇, τ) and its derivatives as one definition list (pre-CSE), from the
    rows of ∂τ/∂(q, q̇) (n lists of 2n) and the ``adjoints`` definitions they use.

    Attributes
    ----------
    definitions
        In dependency order, in the model's input symbols and ``tau``.
    qdd
        q̈ (n).
    dq, dqd, dtau
        ∂q̈/∂q, ∂q̈/∂q̇, ∂q̈/∂τ as n lists of n (row i: ∂q̈ᵢ).
    """

    def __init__(self, model: DynamicsModel, tau: Sequence[sp.Symbol], rows, adjoints: Defs,
                 prefix: str = "fd"):
        n = model.robot.dof
        fd = Definitions(prefix=prefix)
        qdd = ldlt_solve(model.M, [t - h for t, h in zip(tau, model.h, strict=True)], fd)
        solved = len(fd.definitions)
        columns = []  # −M⁻¹ ∂τ/∂x_j, then M⁻¹ e_j: the LDLᵀ factors are shared (Definitions)
        for j in range(2 * n):
            columns.append(ldlt_solve(model.M, [-rows[i][j] for i in range(n)], fd))
        for j in range(n):
            columns.append(ldlt_solve(model.M, [sp.S.One if i == j else sp.S.Zero
                                                for i in range(n)], fd))
        before, after = _split(model.definitions, model.qdd)
        self.definitions: Defs = [*before, *fd.definitions[:solved],
                                  *zip(model.qdd, qdd, strict=True), *after,
                                  *adjoints, *fd.definitions[solved:]]
        self.qdd = list(model.qdd)
        self.dq = [[columns[j][i] for j in range(n)] for i in range(n)]
        self.dqd = [[columns[n + j][i] for j in range(n)] for i in range(n)]
        self.dtau = [[columns[2 * n + j][i] for j in range(n)] for i in range(n)]

    def renamed(self, suffix: str, inputs: dict[sp.Symbol, sp.Expr]) -> ForwardDerivatives:
        """A copy whose intermediates end in ``suffix`` and whose inputs are replaced."""
        mapping = dict(inputs)
        for symbol, _ in self.definitions:
            mapping[symbol] = sp.Symbol(f"{symbol.name}{suffix}", real=True)
        other = object.__new__(ForwardDerivatives)
        other.definitions = [(mapping[s], e.xreplace(mapping)) for s, e in self.definitions]
        for name in ("dq", "dqd", "dtau"):
            setattr(other, name, [[sp.sympify(e).xreplace(mapping) for e in row]
                                  for row in getattr(self, name)])
        other.qdd = [mapping[s] for s in self.qdd]
        return other


def derivative_programs(model: DynamicsModel) -> list[Program]:
    """The five derivative functions of ``model`` (see the module docstring)."""
    n = model.robot.dof
    vec, sq = (n,), (n, n)
    tau = vector("tau", n)
    params = []
    if model.params:
        names = ", ".join(str(p) for p in model.params)
        params = [(Argument("p", (len(model.params),), f"runtime parameters ({names})"),
                   model.params)]
    q_arg = (Argument("q", vec, "joint positions [rad or m]"), model.q)
    qd_arg = (Argument("qd", vec, "joint velocities"), model.qd)
    terms = _terms(model)
    programs = []

    adj = Definitions(prefix="id")
    rows = reverse_adjoints(model.definitions, list(model.tau), [*model.q, *model.qd], adj)
    programs.append(build_outputs(
        "inverse_dynamics_derivatives",
        f"dtau/dq, dtau/dqd of tau = M(q) qdd + C(q, qd) qd + G(q){terms} (dtau/dqdd = M).",
        [q_arg, qd_arg, (Argument("qdd", vec, "joint accelerations"), model.qdd), *params],
        [*model.definitions, *adj.definitions],
        [(Argument("dtau_dq", sq, "dtau_i/dq_j"), _square(rows, slice(0, n))),
         (Argument("dtau_dqd", sq, "dtau_i/dqd_j"), _square(rows, slice(n, 2 * n)))]))

    fd = ForwardDerivatives(model, tau, rows, adj.definitions)
    tau_arg = (Argument("tau", vec, "joint torques/forces [N m or N]"), tau)
    programs.append(build_outputs(
        "forward_dynamics_derivatives",
        f"dqdd/dq, dqdd/dqd, dqdd/dtau = M^-1 of qdd = M(q)^-1 (tau - h(q, qd)){terms}: "
        "-M^-1 dtau/dx at qdd, LDL^T.",
        [q_arg, qd_arg, tau_arg, *params], fd.definitions,
        [(Argument("dqdd_dq", sq, "dqdd_i/dq_j"), _square(fd.dq, slice(None))),
         (Argument("dqdd_dqd", sq, "dqdd_i/dqd_j"), _square(fd.dqd, slice(None))),
         (Argument("dqdd_dtau", sq, "dqdd_i/dtau_j = (M^-1)_ij"),
          _square(fd.dtau, slice(None)))]))

    a, b = _state_jacobians(fd)
    programs.append(build_outputs(
        "linearize",
        f"A = df/dx, B = df/du of xdot = f(x, u) = (qd, qdd(q, qd, tau)), x = (q, qd), "
        f"u = tau{terms}.",
        [q_arg, qd_arg, tau_arg, *params], fd.definitions,
        [(Argument("A", (2 * n, 2 * n), "df_i/dx_j"), [e for row in a for e in row]),
         (Argument("B", (2 * n, n), "df_i/du_j"), [e for row in b for e in row])]))

    programs.extend(_rk4_programs(model, fd, params, terms))
    return programs


def _terms(model: DynamicsModel) -> str:
    robot = model.robot
    text = ""
    if robot.has_friction:
        text += " + tau_f(qd) (a tanh friction differentiates, a sgn one gives 0)"
    if robot.has_armature:
        text += ", armature in M"
    return text


def _state_jacobians(fd: ForwardDerivatives) -> tuple[list[list], list[list]]:
    """A = [[0, I], [∂q̈/∂q, ∂q̈/∂q̇]], B = [[0], [∂q̈/∂τ]] (rows of expressions)."""
    n = len(fd.qdd)
    a = [[sp.S.One if j == n + i else sp.S.Zero for j in range(2 * n)] for i in range(n)]
    a += [list(fd.dq[i]) + list(fd.dqd[i]) for i in range(n)]
    b = [[sp.S.Zero] * n for _ in range(n)] + [list(fd.dtau[i]) for i in range(n)]
    return a, b


def _rk4_programs(model: DynamicsModel, fd: ForwardDerivatives, params, terms: str):
    """``rk4_step`` and ``rk4_step_jacobian``: x⁺ = x + dt/6 (k₁ + 2k₂ + 2k₃ + k₄)."""
    n = model.robot.dof
    x, u, dt = vector("x", 2 * n), vector("u", n), sp.Symbol("dt_step", real=True)
    inputs = [(Argument("x", (2 * n,), "state (q, qd)"), x),
              (Argument("u", (n,), "joint torques/forces tau, held over the step"), u),
              (Argument("dt", (1,), "step [s]"), (dt,)), *params]
    steps = Definitions(prefix="rk")
    definitions: Defs = []
    done = 0  # steps.definitions already in definitions
    stage_state = list(x)
    jac_state = [[sp.S.One if j == i else sp.S.Zero for j in range(3 * n)]
                 for i in range(2 * n)]
    slopes, slope_jacs = [], []
    factors = (sp.S.Half, sp.S.Half, sp.S.One)
    for s in range(4):
        mapping = {**dict(zip([*model.q, *model.qd], stage_state, strict=True)),
                   **dict(zip(vector("tau", n), u, strict=True))}
        stage = fd.renamed(f"_s{s}", mapping)
        definitions += stage.definitions
        k = [*stage_state[n:], *stage.qdd]
        a, b = _state_jacobians(stage)
        dk = [[sp.S.Zero] * (3 * n) for _ in range(2 * n)]
        for i in range(2 * n):
            for j in range(3 * n):
                total = sum((a[i][m] * jac_state[m][j] for m in range(2 * n)
                             if a[i][m] != 0 and jac_state[m][j] != 0), sp.S.Zero)
                if j >= 2 * n:
                    total += b[i][j - 2 * n]
                dk[i][j] = steps.let(total)
        definitions += steps.definitions[done:]
        done = len(steps.definitions)
        slopes.append(k)
        slope_jacs.append(dk)
        if s < 3:
            c = factors[s] * dt
            stage_state = [steps.let(x[i] + c * k[i]) for i in range(2 * n)]
            jac_state = [[steps.let((sp.S.One if i == j else sp.S.Zero) + c * dk[i][j])
                          for j in range(3 * n)] for i in range(2 * n)]
            definitions += steps.definitions[done:]
            done = len(steps.definitions)
    weights = (1, 2, 2, 1)
    x_next = [x[i] + dt / 6 * sum(w * k[i] for w, k in zip(weights, slopes, strict=True))
              for i in range(2 * n)]
    jac = [[(sp.S.One if i == j else sp.S.Zero)
            + dt / 6 * sum(w * d[i][j] for w, d in zip(weights, slope_jacs, strict=True))
            for j in range(3 * n)] for i in range(2 * n)]
    step_doc = (f"x+ of one classical RK4 step of xdot = (qd, qdd(q, qd, u)), x = (q, qd), "
                f"u = tau held over dt{terms}.")
    x_out = Argument("x_next", (2 * n,), "state after the step")
    rk4 = build_outputs("rk4_step", step_doc, inputs, definitions, [(x_out, x_next)],
                        cse=False)
    jacobian = build_outputs(
        "rk4_step_jacobian", step_doc.replace("x+ of", "x+, dx+/dx, dx+/du of"), inputs,
        definitions,
        [(x_out, x_next),
         (Argument("dx_next_dx", (2 * n, 2 * n), "dx+_i/dx_j"),
          [row[j] for row in jac for j in range(2 * n)]),
         (Argument("dx_next_du", (2 * n, n), "dx+_i/du_j"),
          [row[j] for row in jac for j in range(2 * n, 3 * n)])], cse=False)
    return [rk4, jacobian]

