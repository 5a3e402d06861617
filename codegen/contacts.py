"""Rigid contacts on a floating base: the contact Jacobian, its drift and the constrained
dynamics, as straight-line SymPy (no Program; :mod:`codegen.emit.contact_programs` makes
the functions).

Conventions
-----------
- The contacts are :attr:`codegen.robot.Robot.contacts`, (frame name, type) in
  declaration order, each a frame on request (:attr:`Robot.frames`). Their rows are
  stacked in that order: m = Σ 3 (``"point"``) or 6 (``"6d"``).
- Every contact's rows are in its own frame (Pinocchio's ``RigidConstraintModel`` with
  ``ReferenceFrame.LOCAL``, its default):

  ``point``
      3 rows: the linear velocity of the frame origin, in the frame's axes: rows 3-5 of
      ``jacobian_local_<frame>``, Pinocchio ``CONTACT_3D``.
  ``6d``
      6 rows in kanegen's twist order [ω; v] (the body twist: ``jacobian_local_<frame>``
      whole). Pinocchio's ``CONTACT_6D`` rows are [v; ω]: ours are its rows 3-5, then
      0-2, and λ's halves are swapped the same way ([n; f] here, [f; n] there).

- J̇v (``drift``, γ) is the constraint's acceleration at q̈ = 0, what
  ``pin.constraintDynamics`` uses (checked numerically in ``tests/test_contacts.py``):

  ``point``
      the **classical** acceleration of the frame origin in the frame's axes,
      γ = Rᵀ p̈ (for a point held still it is the one whose zero keeps it still);
  ``6d``
      the **spatial** acceleration in LOCAL, γ = [α; Rᵀ p̈ − ω × v] (ω, v the body twist,
      α the body angular acceleration, all in the frame's axes).

  Both come from the forward pass of the frame's kinematics
  (:attr:`codegen.kinematics.FrameKinematics.local`), not from differentiating J.
- Dynamics with the contacts held: M q̈ + h = τ + Jᵀ λ, J q̈ + γ = 0, i.e. Pinocchio's
  [M Jᵀ; J 0] [q̈; −λ] = [τ − h; −γ]. λ is the contact force (wrench) **on the robot**,
  in the contact frame: Pinocchio's ``data.lambda_c`` (6d: halves swapped). q̈ does not
  depend on the frame λ is expressed in; λ does.

Elimination (:class:`ContactSolver`; the dynamics' right-hand side is (τ − h, −γ)),
with the model's factors of M on its tree (:func:`codegen.ldlt.factorize` on
``robot.velocity_parents``: M = Lᵀ D L, or L D Lᵀ on a chain) and the sweeps of
:func:`codegen.ldlt.forward_sweep` (W = L⁻ᵀ, or L⁻¹) and :func:`codegen.ldlt.back_sweep`:

    y₀ = W (τ − h),   Z = W Jᵀ  (one sparse sweep per row of J),
    S = Zᵀ D⁻¹ Z = J M⁻¹ Jᵀ   (m × m),   r = Zᵀ D⁻¹ y₀ + γ = J q̈₀ + γ,
    S = L_S D_S L_Sᵀ (dense, :func:`codegen.ldlt.ldlt_factors`),   λ = −S⁻¹ r,
    q̈ = back_sweep(y₀ + Z λ) = M⁻¹ (τ − h + Jᵀ λ) = q̈₀ + Y λ,  Y = M⁻¹ Jᵀ.

A row of J touches the base and the joints of its contact's support only, so its sweep
does too; the back sweep runs once, on y₀ + Z λ, not once per column of Y. S must be
positive definite: the contacts' rows independent (no two 6d contacts on one body).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from codegen.frames import cross
from codegen.kinematics import frame_kinematics
from codegen.ldlt import back_sweep, factorize, forward_sweep, ldlt_factors, ldlt_solve
from codegen.model import Definitions
from codegen.robot import CONTACT_ROWS, Robot


@dataclass(frozen=True)
class ContactKinematics:
    """The stacked contact rows as flat expressions over ``definitions``.

    Attributes
    ----------
    definitions
        (symbol, expression) pairs in dependency order (those of the ``defs`` given).
    jacobian
        m · nv entries of J, row-major, rows in declaration order (see the module).
    drift
        m entries of γ = J̇v at q̈ = 0.
    rows
        m.
    """

    definitions: tuple[tuple[sp.Symbol, sp.Expr], ...]
    jacobian: tuple[sp.Expr, ...]
    drift: tuple[sp.Expr, ...]
    rows: int


def contact_kinematics(robot: Robot, q: Sequence[sp.Symbol], qd: Sequence[sp.Symbol],
                       defs: Definitions | None = None) -> ContactKinematics:
    """J and γ of ``robot``'s contacts at (q, v) (q: nq symbols, qd: nv). ``defs``: the
    definitions to define into (one for all the contacts, so the base rotation and the
    joint frames they share are defined once)."""
    robot = robot.resolved()
    defs = Definitions(prefix="ct") if defs is None else defs
    frames = {f.name: f for f in robot.frames}
    nv = robot.nv
    jacobian: list[sp.Expr] = []
    drift: list[sp.Expr] = []
    for name, kind in robot.contacts:
        frame = frames[name]
        kin = frame_kinematics(robot, q, qd, link=frame.link, home=frame.home, defs=defs,
                               local=True)
        local = kin.jacobians["local"]
        first = 6 - CONTACT_ROWS[kind]   # point: the v rows 3-5 only
        jacobian += local[first * nv:]
        w, v, alpha, acc = (kin.local[k:k + 3] for k in (0, 3, 6, 9))
        if kind == "point":
            drift += acc
        else:
            wv = cross(w, v)
            drift += [*alpha, *(defs.let(acc[k] - wv[k]) for k in range(3))]
    return ContactKinematics(tuple(defs.definitions), tuple(jacobian), tuple(drift),
                             robot.contact_rows)


class ContactSolver:
    """The elimination of the module docstring for any right-hand side: (a, λ) with
    M a = b + Jᵀ λ and J a = c, i.e. [M Jᵀ; J 0] [a; −λ] = [b; c].

    Built once per program (M's factors on its tree, Z = W Jᵀ, D⁻¹ Z and the dense LDLᵀ
    of S = J M⁻¹ Jᵀ, all definitions of ``defs``); :meth:`solve` costs two sparse sweeps,
    two m × nv products and one m × m solve per right-hand side. ``contact_dynamics`` is
    ``solve(τ − h, −γ)``; the derivatives solve the same system for their columns.
    """

    def __init__(self, mass: sp.Matrix, parents: Sequence[int], jacobian: Sequence[sp.Expr],
                 rows: int, defs: Definitions):
        nv = mass.shape[0]
        self.nv, self.rows, self.defs = nv, rows, defs
        self.factors = factorize(mass, parents, defs)
        inv_d = self.factors.inv_d
        z = [forward_sweep(self.factors, jacobian[a * nv:(a + 1) * nv], defs)
             for a in range(rows)]
        self.z = z
        self.scaled = [[defs.let(z[a][i] * inv_d[i]) for i in range(nv)] for a in range(rows)]
        schur = [[sp.S.Zero] * rows for _ in range(rows)]
        for a in range(rows):
            for b in range(a, rows):
                schur[a][b] = schur[b][a] = defs.let(
                    sp.Add(*(self.scaled[a][i] * z[b][i] for i in range(nv))))
        self.schur = ldlt_factors(sp.Matrix(schur), defs)

    def solve(self, b: Sequence[sp.Expr], c: Sequence[sp.Expr],
              defs: Definitions | None = None) -> tuple[list[sp.Expr], list[sp.Expr]]:
        """(a, λ): λ = S⁻¹ (c − J M⁻¹ b), a = M⁻¹ (b + Jᵀ λ) (one back sweep); defined in
        ``defs`` (default the factors')."""
        defs = self.defs if defs is None else defs
        nv, m = self.nv, self.rows
        y0 = forward_sweep(self.factors, b, defs)
        excess = [defs.let(sp.Add(*(self.scaled[a][i] * y0[i] for i in range(nv)))
                           - c[a]) for a in range(m)]   # J M⁻¹ b − c
        lam = ldlt_solve(self.schur, [-e for e in excess], defs)
        a = back_sweep(self.factors, [y0[i] + sp.Add(*(self.z[k][i] * lam[k] for k in range(m)))
                                     for i in range(nv)], defs)
        return a, lam
