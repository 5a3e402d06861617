"""Kane's equations from POE twists (Chen et al. 2015, sections 1-2), in SymPy.

Equation form::

    M(q) q̈ + C(q, q̇) q̇ + G(q) = τ                                   (eq. 30, F = 0)

Derivation, for links i = 1..n with COM frames g_sl_i(q) = e^{ξ̂₁q₁}⋯e^{ξ̂ᵢqᵢ} g_sl_i(0):

- partial-velocity twists (body-Jacobian columns, eqs. 11-14)
  ξ'_ij = Ad⁻¹_{g_sl_i(q)} ξˢ_j for j ≤ i (0 otherwise), with the spatial columns
  ξˢ_j = Ad_{e^{ξ̂₁q₁}⋯e^{ξ̂_{j-1}q_{j-1}}} ξ_j;
- body twist Vᵢ = Σ_j ξ'_ij q̇_j and acceleration
  V̇ᵢ = Σ_j ξ'_ij q̈_j + Σ_{j<k} [ξ'_ij, ξ'_ik] q̇_j q̇_k,
  since ∂ξ'_ij/∂q_k = [ξ'_ij, ξ'_ik] for j < k ≤ i (Lie bracket), else 0;
- generalized active force (17) F_j = τ_j + Σᵢ ξ'_ijᵀ [0; mᵢ Rᵢᵀ g]
  (the joint torques act as equal and opposite wrench pairs on adjacent links, so
  their net generalized force on coordinate j is τ_j);
- generalized inertia force (18) F*_j = −Σᵢ ξ'_ijᵀ (𝓜ᵢ V̇ᵢ − ad_{Vᵢ}ᵀ 𝓜ᵢ Vᵢ), the body-frame
  Newton-Euler wrench of eqs. (27)-(28), wrench order [moment; force];
- Kane (19): F_j + F*_j = 0, i.e. τ = Σᵢ Jᵢᵀ (𝓜ᵢ V̇ᵢ − ad_{Vᵢ}ᵀ 𝓜ᵢ Vᵢ) + G.

Hence M = Σᵢ Jᵢᵀ 𝓜ᵢ Jᵢ and G_j = −Σᵢ ξ'_ijᵀ [0; mᵢ Rᵢᵀ g]. C is the Christoffel
matrix C_ab = Σ_k Γ_abk q̇_k, Γ_abk = ½(∂_k M_ab + ∂_b M_ak − ∂_a M_bk), with ∂_k M
obtained from the brackets above (no symbolic differentiation), so Ṁ − 2C is
skew-symmetric and C(q, 0) = 0.

On a kinematic tree the products, sums and brackets run over the support κ(i) of each
link (the joints from the base to it, :meth:`codegen.robot.Robot.support`): ξ'_ij = 0
for j ∉ κ(i), so M_ab and C_ab between joints on different branches are zeros.

The result is a straight-line program: intermediate symbols defined in order
(sin/cos of each joint once, poses, partial-velocity twists, ...) and the outputs
written in them. Each intermediate is expanded when defined, so exact zeros of
axes and home frames cancel, and identical subexpressions share one symbol.
"""

from __future__ import annotations

from collections.abc import Sequence
from types import MappingProxyType

import sympy as sp

from codegen import lie
from codegen.model import Definitions, DynamicsModel, Stopwatch
from codegen.robot import Robot
from codegen.symbols import joint_symbols, sincos, trig_definitions

Matrix = sp.ImmutableMatrix
Pose = tuple[Matrix, Matrix]



def derive(robot: Robot) -> DynamicsModel:
    """Derive Kane's equations of ``robot`` (non-runtime parameters substituted first)."""
    watch = Stopwatch()
    lap = watch.lap
    robot = robot.resolved()
    n = robot.dof
    q, qd, qdd = joint_symbols(n)
    program = Definitions()
    program.definitions.extend(trig_definitions(robot, q))

    # Kinematics (eq. 7): prefix products P_i, link poses g_i, spatial columns ξˢ_j.
    base: Pose = (Matrix(sp.eye(3)), Matrix(sp.zeros(3, 1)))
    parents = robot.parent_array
    support = [set(robot.support(i)) for i in range(n)]
    spatial, poses, prefixes = [], [], []
    for i, joint in enumerate(robot.joints):
        prefix = prefixes[parents[i]] if parents[i] >= 0 else base
        spatial.append(program.vector(lie.adjoint(prefix, joint.screw)))
        trig = sincos(i) if joint.kind.trigonometric else None
        step = joint.kind.exponential(joint.screw, (q[i],), trig)
        prefix = program.pose(lie.compose(prefix, step))
        prefixes.append(prefix)
        home = joint.link.home
        poses.append(program.pose(lie.compose(prefix, (home[:3, :3], home[:3, 3]))))
    lap("kinematics")

    # Partial-velocity twists ξ'_ij (eqs. 11-14) and their brackets [ξ'_ij, ξ'_ik].
    xi = [{j: program.vector(lie.adjoint_inv(poses[i], spatial[j])) for j in range(i + 1)
           if j in support[i]} for i in range(n)]
    brackets = {
        (i, j, k): program.vector(lie.bracket(xi[i][j], xi[i][k]))
        for i in range(n) for j in xi[i] for k in xi[i] if k > j
    }
    inertia = [Matrix(j.link.spatial_inertia) for j in robot.joints]
    m_xi = [{j: program.vector(inertia[i] * xi[i][j]) for j in xi[i]} for i in range(n)]
    lap("partial velocities")

    def dot(a: Matrix, b: Matrix) -> sp.Expr:
        return (a.T * b)[0]

    mass = [[sp.S.Zero] * n for _ in range(n)]
    for a in range(n):
        for b in range(a, n):
            mass[a][b] = mass[b][a] = program.let(
                sum((dot(xi[i][a], m_xi[i][b]) for i in range(b, n)
                     if a in xi[i] and b in xi[i]), sp.S.Zero))
    lap("mass matrix")

    def d_xi(i: int, j: int, k: int) -> Matrix | None:
        """∂ξ'_ij/∂q_k."""
        return brackets.get((i, j, k))

    def d_mass(k: int, a: int, b: int) -> sp.Expr:
        """∂M_ab/∂q_k = Σᵢ (𝓜ᵢξ'_ia)·∂_kξ'_ib + (𝓜ᵢξ'_ib)·∂_kξ'_ia."""
        total = sp.S.Zero
        for i in range(max(a, b, k), n):
            if (d := d_xi(i, b, k)) is not None and a in xi[i]:
                total += dot(m_xi[i][a], d)
            if (d := d_xi(i, a, k)) is not None and b in xi[i]:
                total += dot(m_xi[i][b], d)
        return total

    dm = {}
    for k in range(n):
        for a in range(n):
            for b in range(a, n):
                dm[k, a, b] = dm[k, b, a] = program.let(d_mass(k, a, b))
    coriolis = [[program.let(sum(
        (sp.Rational(1, 2) * (dm[k, a, b] + dm[b, a, k] - dm[a, b, k]) * qd[k]
         for k in range(n)), sp.S.Zero)) for b in range(n)] for a in range(n)]
    lap("christoffel")

    gravity_wrench = [
        Matrix.vstack(sp.zeros(3, 1), program.vector(poses[i][0].T * robot.gravity
                                                     * robot.joints[i].link.mass))
        for i in range(n)
    ]
    gravity = [program.let(-sum((dot(xi[i][a], gravity_wrench[i]) for i in range(a, n)
                                 if a in xi[i]), sp.S.Zero)) for a in range(n)]
    lap("gravity")

    def generalized_forces(accelerations: Sequence[sp.Expr]) -> list[sp.Expr]:
        """τ_a = Σᵢ ξ'_iaᵀ (𝓜ᵢ V̇ᵢ − ad_{Vᵢ}ᵀ 𝓜ᵢ Vᵢ − F_g,i), Kane's equations (19)."""
        wrenches = []
        for i in range(n):
            twist = program.vector(sum((xi[i][j] * qd[j] for j in xi[i]), sp.zeros(6, 1)))
            m_twist = program.vector(sum((m_xi[i][j] * qd[j] for j in xi[i]), sp.zeros(6, 1)))
            velocity_product = sum(
                (brackets[(i, j, k)] * (qd[j] * qd[k]) for j in xi[i] for k in xi[i] if k > j),
                sp.zeros(6, 1))
            m_accel = inertia[i] * program.vector(velocity_product) + sum(
                (m_xi[i][j] * accelerations[j] for j in xi[i]), sp.zeros(6, 1))
            wrenches.append(program.vector(
                m_accel - lie.coadjoint(twist, m_twist) - gravity_wrench[i]))
        return [program.let(sum((dot(xi[i][a], wrenches[i]) for i in range(a, n)
                                 if a in xi[i]), sp.S.Zero)) for a in range(n)]

    h = generalized_forces([sp.S.Zero] * n)
    lap("nonlinear effects")
    tau = generalized_forces(qdd)
    lap("inverse dynamics")

    return DynamicsModel(
        robot=robot,
        q=q,
        qd=qd,
        qdd=qdd,
        params=tuple(p.symbol for p in robot.runtime_parameters),
        definitions=tuple(program.definitions),
        M=Matrix(mass),
        C=Matrix(coriolis),
        G=Matrix(gravity),
        h=Matrix(h),
        tau=Matrix(tau),
        timings=MappingProxyType(watch.seconds),
    )
