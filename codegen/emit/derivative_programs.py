"""The derivative functions of a robot, as :class:`~codegen.emit.program.Program` objects.

=============================  ==================  ======================================
function                       inputs              outputs
=============================  ==================  ======================================
inverse_dynamics_derivatives   q, qd, qdd, p       ∂τ/∂q, ∂τ/∂q̇ (n × n each; ∂τ/∂q̈ = M)
forward_dynamics_derivatives   q, qd, tau, p       ∂q̈/∂q, ∂q̈/∂q̇, ∂q̈/∂τ = M⁻¹ (n × n each)
=============================  ==================  ======================================

with x = (q, q̇), u = τ, ẋ = f(x, u) = (q̇, q̈(q, q̇, τ)); matrices are row-major, row i
the derivative of output i. The model is the generated one, M q̈ + C q̇ + G + τ_f = τ
with the joints' armature and friction: a smooth friction (tanh) differentiates, a sgn
friction contributes 0 (its derivative away from q̇ = 0; at q̇ = 0 it has none).

Method (chosen by operation count, see docs/guide/derivatives.md, "Method"): ∂τ/∂q by the analytic
recursion of :mod:`codegen.derivative_recursion` (Carpentier & Mansard's structure in
joint frames, on the model's own frames, forces, composite inertias and Christoffel
blocks) and ∂τ/∂q̇ = 2C + diag(τ_f′); for robots of at most ``REVERSE_UP_TO`` joints
also the reverse mode (:func:`codegen.derivatives.reverse_adjoints`, one adjoint per
joint torque) of the recursive Newton-Euler program, and the one with fewer operations
is kept. Either way one CSE with τ itself. ∂q̈ uses ID(q, q̇, FD(q, q̇, τ)) = τ:
∂q̈/∂x = −M⁻¹ ∂τ/∂x at q̈ = FD(q, q̇, τ), ∂q̈/∂τ = M⁻¹: the straight line computes q̈
(its bias h = C q̇ + G + τ_f from the C that ∂τ/∂q̇ = 2C needs anyway; up to
``REVERSE_UP_TO`` joints also from a Newton-Euler pass at q̈ = 0, the lower count kept),
forward dynamics' LDLᵀ factors and B = [∂τ/∂q | ∂τ/∂q̇ | −I], and one
:class:`~codegen.emit.program.Solve` epilogue gives all three, −(L D Lᵀ)⁻¹ B, swept on
SIMD lanes in C (``kg_solve.h``: panda's 3n right-hand sides are 3 vectors of 8 per row;
2026-12-15 about 10 % faster than 2n scalar solves and a scalar M⁻¹, see
docs/derivatives.md). On a branching tree the epilogue has the LTDL factors and the
parent array (``kg_ltdl_solve``: each sweep along the tree's paths, Σ depth
multiply-adds a vector of columns instead of n(n − 1)/2; solo12's function 0.59× the
time of the same solves in the straight line, 2026-12-25); a shallow tree
(:data:`EPILOGUE_DEPTH`) solves the columns in the straight line. Not generated, to
keep the package small (they are compositions of these): the linearization
A = [[0, I], [∂q̈/∂q, ∂q̈/∂q̇]], B = [[0], ∂q̈/∂τ] (the same operations as
forward_dynamics_derivatives), an RK4 step and its Jacobian (60767 operations for panda
as one straight line); they are composed at run time (``kg_rk4.h`` in C, :mod:`sim.rk4`
in numpy and CasADi).

The two functions are declared by their specs below (the opt-in family
:data:`DERIVATIVES`); the LDLᵀ factors are :mod:`codegen.ldlt`'s, the same ones
``forward_dynamics`` solves with.
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

from codegen.derivative_recursion import recursion_rows
from codegen.derivatives import reverse_adjoints
from codegen.emit.function_spec import (
    JOINT_TERMS,
    Family,
    FunctionSpec,
    Output,
    Pinocchio,
    standard_inputs,
)
from codegen.emit.program import Program, Solve, build_outputs
from codegen.floating_derivatives import inverse_dynamics_rows as floating_rows
from codegen.ldlt import TreeFactors, factorize, solve
from codegen.model import Definitions, DynamicsModel, split_dependent

Defs = list[tuple[sp.Symbol, sp.Expr]]
_SQUARE = ("n", "n")

# Pinocchio's counterparts compute every block; the bench compares their first (value).
INVERSE_DYNAMICS_DERIVATIVES = FunctionSpec(
    "inverse_dynamics_derivatives", "dtau/dq, dtau/dqd of inverse_dynamics (dtau/dqdd = M).",
    ("q", "qd", "qdd"), (Output("dtau_dq", _SQUARE, "dtau_i/dq_j"),
                         Output("dtau_dqd", _SQUARE, "dtau_i/dqd_j")),
    pinocchio=Pinocchio("computeRNEADerivatives", "pinocchio::computeRNEADerivatives(model, "
                        "data, s.q[k], s.qd[k], s.qdd[k])", "data.dtau_dq"),
    terms=JOINT_TERMS, differentiates=("inverse_dynamics", ("q", "qd")))
FORWARD_DYNAMICS_DERIVATIVES = FunctionSpec(
    "forward_dynamics_derivatives", "dqdd/dq, dqdd/dqd, dqdd/dtau = M^-1 of forward_dynamics.",
    ("q", "qd", "tau"), (Output("dqdd_dq", _SQUARE, "dqdd_i/dq_j"),
                         Output("dqdd_dqd", _SQUARE, "dqdd_i/dqd_j"),
                         Output("dqdd_dtau", _SQUARE, "dqdd_i/dtau_j = (M^-1)_ij")),
    pinocchio=Pinocchio("computeABADerivatives", "pinocchio::computeABADerivatives(model, "
                        "data, s.q[k], s.qd[k], s.tau[k])", "data.ddq_dq"),
    terms=JOINT_TERMS, differentiates=("forward_dynamics", ("q", "qd", "tau")))

#: A tree whose rows have at least this many ancestors on average gets ∂q̈'s solve as the
#: vector epilogue; a shallower one in the straight line, where the zeros of the columns
#: (a finger's joint touches its finger only) leave less work than the epilogue's vectors.
#: 2026-12-25, AMD EPYC (Zen 5), the epilogue / the straight line: allegro_hand (1.5
#: ancestors a row) 1.06, baxter (2.8) 0.94, solo12 (5.5, a floating base) 0.59.
EPILOGUE_DEPTH = 2.5

#: Up to this many joints both routes for ∂τ are built and the one with fewer
#: operations kept (beyond it the recursion is 35-45 % lower: puma560, panda, general7).
REVERSE_UP_TO = 4


def _square(rows: Sequence[Sequence[sp.Expr]], cols: slice) -> list[sp.Expr]:
    return [e for row in rows for e in list(row)[cols]]


class ForwardDerivatives:
    """q̈ = FD(q, q̇, τ) and its derivatives as one definition list (pre-CSE), from the
    rows of ∂τ/∂(q, q̇) (n lists of 2n), the ``adjoints`` definitions they use and the
    bias h(q, q̇) of q̈ = M⁻¹(τ − h).

    Attributes
    ----------
    definitions
        In dependency order, in the model's input symbols and ``tau``.
    qdd
        q̈ (n).
    rhs_q, rhs_qd, minus_identity
        B = [∂τ/∂q | ∂τ/∂q̇ | −I] at q̈ = FD(q, q̇, τ) (n lists of n each), and
    lower, inv_d, parents
        M's factors (L below the diagonal row by row, D⁻¹), shared with q̈'s solve, and
        the tree's parent array (None on a chain: LDLᵀ; on a branching tree LTDL):
        [∂q̈/∂q | ∂q̈/∂q̇ | ∂q̈/∂τ] = −M⁻¹ B is the program's :class:`Solve` epilogue (the
        3n right-hand sides swept on SIMD lanes in C along the tree's paths; no scalar
        M⁻¹).
    solved
        On a tree of fewer than :data:`EPILOGUE_DEPTH` ancestors a row on average: −M⁻¹ B
        (n lists of 3n) solved in the straight line instead, where the columns' zeros
        make it cheaper; else None.
    """

    def __init__(self, model: DynamicsModel, tau: Sequence[sp.Symbol], rows, adjoints: Defs,
                 bias: Sequence[sp.Expr], prefix: str = "fd"):
        n = model.robot.nv
        fd = Definitions(prefix=prefix)
        factors = factorize(model.M, model.robot.velocity_parents, fd)   # shared with q̈'s
        qdd = solve(factors, [t - h for t, h in zip(tau, bias, strict=True)], fd)
        before, after = split_dependent(model.definitions, model.qdd)
        self.definitions: Defs = [*before, *fd.definitions,
                                  *zip(model.qdd, qdd, strict=True), *after, *adjoints]
        self.qdd = list(model.qdd)
        self.rhs_q = [list(rows[i][:n]) for i in range(n)]
        self.rhs_qd = [list(rows[i][n:2 * n]) for i in range(n)]
        self.minus_identity = [[-sp.S.One if i == j else sp.S.Zero for j in range(n)]
                               for i in range(n)]
        self.lower, self.inv_d = factors.below_diagonal, factors.inv_d
        self.parents = self.solved = None
        if not isinstance(factors, TreeFactors):
            return
        depth = sum(len(factors.ancestors(i)) for i in range(n)) / n
        if depth >= EPILOGUE_DEPTH:
            self.parents = factors.parents
            return
        sweeps = Definitions(prefix=f"{prefix}s")   # a shallow tree: in the straight line
        blocks = (self.rhs_q, self.rhs_qd, self.minus_identity)
        columns = [solve(factors, [-block[i][c] for i in range(n)], sweeps)
                   for block in blocks for c in range(n)]
        self.definitions += sweeps.definitions
        self.solved = [[columns[c][i] for c in range(3 * n)] for i in range(n)]


def derivative_programs(model: DynamicsModel) -> list[Program]:
    """The two derivative functions of ``model`` (see the module docstring)."""
    n = model.robot.nv
    inputs = standard_inputs(model.q, model.qd, model.qdd, model.params)
    tau = inputs.arguments["tau"][1]
    terms = _terms(model)
    programs = []
    spec = INVERSE_DYNAMICS_DERIVATIVES

    def inverse(rows, extra: Defs) -> Program:
        return build_outputs(
            spec.name,
            f"dtau/dq, dtau/dqd of tau = M(q) qdd + C(q, qd) qd + G(q){terms} (dtau/dqdd = M).",
            inputs.of(spec), [*model.definitions, *extra],
            [(spec.output(0, n=n), _square(rows, slice(0, n))),
             (spec.output(1, n=n), _square(rows, slice(n, 2 * n)))])

    # The route with fewer operations (docs/guide/derivatives.md, "Method"): the analytic
    # recursion from 5 joints on (panda 3878 against 7071), reverse mode where it is lower
    # (qianjiang3 500 against 572, planar2 95 against 94: both built and counted up to 4
    # joints).
    # A floating base: forward mode along the tangent (codegen.floating_derivatives).
    rows, extra = (floating_rows(model) if model.robot.floating else recursion_rows(model))
    program = inverse(rows, extra)
    if n <= REVERSE_UP_TO and not model.robot.floating:
        adj = Definitions(prefix="id")
        reverse_rows = reverse_adjoints(model.definitions, list(model.tau),
                                        [*model.q, *model.qd], adj)
        reverse = inverse(reverse_rows, adj.definitions)
        if reverse.operations < program.operations:
            rows, extra, program = reverse_rows, adj.definitions, reverse
    programs.append(program)

    forward_spec = FORWARD_DYNAMICS_DERIVATIVES

    def forward(bias) -> Program:
        fd = ForwardDerivatives(model, tau, rows, extra, bias)
        doc = (f"dqdd/dq, dqdd/dqd, dqdd/dtau = M^-1 of qdd = M(q)^-1 (tau - h(q, qd)){terms}: "
               "-M^-1 dtau/dx at qdd, ")
        if fd.solved is not None:
            return build_outputs(
                forward_spec.name, doc + "L^T D L (the tree's).", inputs.of(forward_spec),
                fd.definitions,
                [(forward_spec.output(k, n=n), _square(fd.solved, slice(k * n, (k + 1) * n)))
                 for k in range(3)])
        form = "L^T D L (the tree's)." if fd.parents is not None else "LDL^T."
        return build_outputs(
            forward_spec.name, doc + form,
            inputs.of(forward_spec), fd.definitions,
            [(forward_spec.output(k, n=n), _square(part, slice(None)))
             for k, part in enumerate((fd.rhs_q, fd.rhs_qd, fd.minus_identity))],
            solves=(Solve((0, 1, 2), tuple(fd.lower), tuple(fd.inv_d), -1, fd.parents),))

    # q̈'s bias h = C q̇ + G + τ_f from the C that ∂τ/∂q̇ = 2C has in the straight line,
    # rather than a Newton-Euler pass at q̈ = 0 (panda 6997 → 6681 operations, 0.78× the
    # time); up to 4 joints the pass too, the lower count kept (qianjiang3, whose ∂τ/∂q̇
    # is reverse mode's: 830 against 1000).
    program = forward(model.C * sp.Matrix(model.qd) + model.G + model.output("F"))
    if n <= REVERSE_UP_TO and not model.robot.floating:
        newton_euler = forward(model.h)
        if newton_euler.operations < program.operations:
            program = newton_euler
    programs.append(program)
    return programs


def _terms(model: DynamicsModel) -> str:
    robot = model.robot
    text = ""
    if robot.has_friction:
        text += " + tau_f(qd) (a tanh friction differentiates, a sgn one gives 0)"
    if robot.has_armature:
        text += ", armature in M"
    return text


DERIVATIVES = Family("derivatives", (INVERSE_DYNAMICS_DERIVATIVES, FORWARD_DYNAMICS_DERIVATIVES),
                     derivative_programs, opt_in="derivatives", floating=True)
