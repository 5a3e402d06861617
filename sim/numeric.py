"""The numeric path: the POE/Kane equations evaluated with numpy at call time.

No SymPy is involved at evaluation time: a :class:`codegen.robot.NumericRobot`
(``Robot.numeric()``) holds the screws, home frames and spatial inertias as arrays.
The functions follow Pinocchio's verbs and the conventions of :mod:`codegen.kane`:
twists [ω; v], wrenches [m; f], M(q) q̈ + C(q, q̇) q̇ + G(q) = τ with C the
Christoffel matrix. :func:`rnea` is an independent recursive Newton-Euler in twist
form (Lynch & Park, Modern Robotics §8.4) and :func:`crba` an independent
composite-rigid-body M, for cross-checks.

Trees: the robot's parent array λ (``NumericRobot.parent_array``, λ(i) < i, −1 for the
base) decides everything. Link i moves with the joints κ(i) that support it
(:func:`support`), so column j of its body Jacobian is 0 unless j ∈ κ(i), and M's
entries between joints on different branches are exactly 0. A serial chain
(λ(i) = i − 1) evaluates the same operations in the same order as the chain-only path.
All functions take one state (1-D arrays); they are the reference of the tests
and the baseline of the benchmark, not fast code.
"""

from __future__ import annotations

import numpy as np

from codegen.robot import NumericRobot


def hat(w: np.ndarray) -> np.ndarray:
    """ω̂ with ω̂ x = ω × x."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def exp_twist(screw: np.ndarray, theta: float) -> np.ndarray:
    """e^{ξ̂θ} as a 4×4 matrix, eq. (5); ω = 0 gives a pure translation."""
    w, v = screw[:3], screw[3:]
    g = np.eye(4)
    if not w.any():
        g[:3, 3] = v * theta
        return g
    wh = hat(w)
    rot = np.eye(3) + wh * np.sin(theta) + wh @ wh * (1.0 - np.cos(theta))
    g[:3, :3] = rot
    g[:3, 3] = (np.eye(3) - rot) @ np.cross(w, v) + w * (w @ v) * theta
    return g


def adjoint(g: np.ndarray) -> np.ndarray:
    """6×6 Ad_g = [[R, 0], [p̂R, R]] in [ω; v] order."""
    rot, pos = g[:3, :3], g[:3, 3]
    ad = np.zeros((6, 6))
    ad[:3, :3] = ad[3:, 3:] = rot
    ad[3:, :3] = hat(pos) @ rot
    return ad


def ad(xi: np.ndarray) -> np.ndarray:
    """6×6 ad_ξ = [[ω̂, 0], [v̂, ω̂]], so ad_a b = [a, b]."""
    out = np.zeros((6, 6))
    out[:3, :3] = out[3:, 3:] = hat(xi[:3])
    out[3:, :3] = hat(xi[3:])
    return out


def inverse(g: np.ndarray) -> np.ndarray:
    """g⁻¹ = (Rᵀ, −Rᵀp) of a 4×4 rigid transform."""
    out = np.eye(4)
    out[:3, :3] = g[:3, :3].T
    out[:3, 3] = -g[:3, :3].T @ g[:3, 3]
    return out


def support(robot: NumericRobot, i: int) -> list[int]:
    """κ(i): the joints from the base to joint i (included), base first."""
    parents, path = robot.parent_array, []
    while i >= 0:
        path.append(i)
        i = int(parents[i])
    return path[::-1]


def joint_prefixes(robot: NumericRobot, q: np.ndarray) -> np.ndarray:
    """(n + 1, 4, 4): entry 0 the identity, entry i + 1 the motion Π_{j ∈ κ(i)} e^{ξ̂ⱼqⱼ}
    of link i (base first), so that entry λ(i) + 1 is the motion of joint i's parent."""
    prefixes = np.empty((robot.dof + 1, 4, 4))
    prefixes[0] = np.eye(4)
    for i, (screw, parent) in enumerate(zip(robot.screws, robot.parent_array, strict=True)):
        prefixes[i + 1] = prefixes[parent + 1] @ exp_twist(screw, q[i])
    return prefixes


def link_poses(robot: NumericRobot, q: np.ndarray) -> np.ndarray:
    """(n, 4, 4) COM-frame poses g_sl_i(q) = Π_{j ∈ κ(i)} e^{ξ̂ⱼqⱼ} g_sl_i(0), eq. (7)."""
    prefixes = joint_prefixes(robot, q)
    poses = np.empty_like(robot.homes)
    for i, home in enumerate(robot.homes):
        poses[i] = prefixes[i + 1] @ home
    return poses


def spatial_screws(robot: NumericRobot, q: np.ndarray) -> np.ndarray:
    """(n, 6) ξ'ⱼ = Ad_{g_λ(j)} ξⱼ: joint j's screw moved by its parent's motion (the
    columns of the spatial Jacobian of any link that joint j supports)."""
    prefixes = joint_prefixes(robot, q)
    return np.array([adjoint(prefixes[parent + 1]) @ screw
                     for screw, parent in zip(robot.screws, robot.parent_array, strict=True)])


def partial_velocities(robot: NumericRobot, q: np.ndarray) -> np.ndarray:
    """(n, n, 6) ξ'_ij: column j of link i's body Jacobian (eqs. 11-14), 0 for j ∉ κ(i)."""
    n = robot.dof
    spatial = spatial_screws(robot, q)
    xi = np.zeros((n, n, 6))
    for i, pose in enumerate(link_poses(robot, q)):
        path = support(robot, i)
        xi[i, path] = spatial[path] @ adjoint(inverse(pose)).T
    return xi


def _brackets(robot: NumericRobot, xi: np.ndarray) -> np.ndarray:
    """(n, n, n, 6) ∂ξ'_ij/∂q_k = [ξ'_ij, ξ'_ik] for j, k ∈ κ(i) with j < k, else 0."""
    n = len(xi)
    d = np.zeros((n, n, n, 6))
    for i in range(n):
        path = support(robot, i)
        for a, j in enumerate(path):
            for k in path[a + 1:]:
                d[i, j, k] = ad(xi[i, j]) @ xi[i, k]
    return d


def mass_matrix(robot: NumericRobot, q: np.ndarray) -> np.ndarray:
    """M(q) = Σᵢ Jᵢᵀ 𝓜ᵢ Jᵢ + diag(armature)."""
    xi = partial_velocities(robot, q)
    return np.einsum("iaj,ijk,ibk->ab", xi, robot.inertias, xi) + _armature(robot)


def _armature(robot: NumericRobot) -> np.ndarray:
    return np.diag(robot.armature) if robot.armature is not None else 0.0


def friction_torque(robot: NumericRobot, qd: np.ndarray) -> np.ndarray:
    """τ_f = F_v q̇ + F_c sgn(q̇) + τ₀ (sgn(0) = 0), F_c tanh(q̇/ε) where ε > 0."""
    if robot.friction is None:
        return np.zeros_like(qd)
    fv, fc, eps, offset = robot.friction.T
    switch = np.where(eps > 0, np.tanh(qd / np.where(eps > 0, eps, 1.0)), np.sign(qd))
    return fv * qd + fc * switch + offset


def mass_matrix_derivatives(robot: NumericRobot, q: np.ndarray) -> np.ndarray:
    """(n, n, n) ∂M/∂q_k at index [k, a, b], from the brackets (no differencing)."""
    xi = partial_velocities(robot, q)
    d = _brackets(robot, xi)
    half = np.einsum("iaj,ijl,ibkl->kab", xi, robot.inertias, d)
    return half + half.transpose(0, 2, 1)


def coriolis_matrix(robot: NumericRobot, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Christoffel C_ab = Σ_k ½(∂_k M_ab + ∂_b M_ak − ∂_a M_bk) q̇_k."""
    dm = mass_matrix_derivatives(robot, q)
    gamma = 0.5 * (dm.transpose(1, 2, 0) + dm.transpose(1, 0, 2) - dm)
    return gamma @ qd


def gravity(robot: NumericRobot, q: np.ndarray) -> np.ndarray:
    """G_j = −Σᵢ ξ'_ijᵀ [0; mᵢ Rᵢᵀ g]."""
    xi = partial_velocities(robot, q)
    poses = link_poses(robot, q)
    masses = robot.inertias[:, 5, 5]
    forces = np.einsum("iba,b->ia", poses[:, :3, :3], robot.gravity) * masses[:, None]
    return -np.einsum("ija,ia->j", xi[:, :, 3:], forces)


def inverse_dynamics(
    robot: NumericRobot, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
) -> np.ndarray:
    """τ by Kane's equations: Σᵢ Jᵢᵀ (𝓜ᵢ V̇ᵢ − ad_{Vᵢ}ᵀ 𝓜ᵢ Vᵢ) + G, plus the joints'
    armature a q̈ and friction τ_f(q̇)."""
    xi = partial_velocities(robot, q)
    d = _brackets(robot, xi)
    tau = gravity(robot, q)
    for i in range(robot.dof):
        twist = qd @ xi[i]
        accel = qdd @ xi[i] + np.einsum("jka,j,k->a", d[i], qd, qd)
        inertia = robot.inertias[i]
        wrench = inertia @ accel - ad(twist).T @ inertia @ twist
        tau += xi[i] @ wrench
    if robot.armature is not None:
        tau = tau + robot.armature * qdd
    return tau + friction_torque(robot, qd)


def nonlinear_effects(robot: NumericRobot, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """h = C(q, q̇) q̇ + G(q) + τ_f(q̇)."""
    return inverse_dynamics(robot, q, qd, np.zeros_like(qd))


def forward_dynamics(
    robot: NumericRobot, q: np.ndarray, qd: np.ndarray, tau: np.ndarray
) -> np.ndarray:
    """q̈ = M⁻¹ (τ − h)."""
    return np.linalg.solve(mass_matrix(robot, q), tau - nonlinear_effects(robot, q, qd))


def children(robot: NumericRobot) -> list[list[int]]:
    """The joints mounted on each joint's link, in order (λ(c) = i for c in entry i)."""
    out: list[list[int]] = [[] for _ in range(robot.dof)]
    for c, parent in enumerate(robot.parent_array):
        if parent >= 0:
            out[parent].append(c)
    return out


def body_steps(robot: NumericRobot, q: np.ndarray) -> tuple[list, list]:
    """(Aᵢ, Tᵢ) per joint: Aᵢ = Ad_{Mᵢ⁻¹} Sᵢ, joint i's screw in link frame i (Mᵢ its home
    COM frame), and Tᵢ = e^{−[Aᵢ]qᵢ} Mᵢ⁻¹ M_λ(i) (M₋₁ = 1), the pose of the parent's frame
    in link frame i, so that Ad_{Tᵢ} maps the parent's twists to link i's."""
    screws = [adjoint(inverse(h)) @ s for h, s in zip(robot.homes, robot.screws, strict=True)]
    transforms = []
    for i, parent in enumerate(robot.parent_array):
        previous = robot.homes[parent] if parent >= 0 else np.eye(4)
        transforms.append(exp_twist(-screws[i], q[i]) @ inverse(robot.homes[i]) @ previous)
    return screws, transforms


def _base_acceleration(robot: NumericRobot) -> np.ndarray:
    """V̇ of the base, [0; −g]: gravity as an upward acceleration of the base."""
    return np.concatenate([np.zeros(3), -robot.gravity])


def rnea(robot: NumericRobot, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """Recursive Newton-Euler inverse dynamics of the rigid tree (no friction or armature)
    in twist form (Modern Robotics §8.4, on a tree as Featherstone's RBDA §5.3).

    Link frames at the COMs, Aᵢ and Tᵢ as :func:`body_steps`. Forward, from the parent:
    Vᵢ = Ad_{Tᵢ} V_λ(i) + Aᵢq̇ᵢ, V̇ᵢ = Ad_{Tᵢ} V̇_λ(i) + ad_{Vᵢ}Aᵢq̇ᵢ + Aᵢq̈ᵢ with
    V₋₁ = 0, V̇₋₁ = [0; −g]. Backward, into the parent:
    Fᵢ = Σ_{λ(c)=i} Ad_{T_c}ᵀ F_c + 𝓜ᵢV̇ᵢ − ad_{Vᵢ}ᵀ𝓜ᵢVᵢ, τᵢ = Fᵢᵀ Aᵢ.
    """
    n = robot.dof
    screws, transforms = body_steps(robot, q)
    twists, accels = [], []
    for i, parent in enumerate(robot.parent_array):
        twist = twists[parent] if parent >= 0 else np.zeros(6)
        accel = accels[parent] if parent >= 0 else _base_acceleration(robot)
        twist = adjoint(transforms[i]) @ twist + screws[i] * qd[i]
        accel = adjoint(transforms[i]) @ accel + ad(twist) @ screws[i] * qd[i] + screws[i] * qdd[i]
        twists.append(twist)
        accels.append(accel)
    tau = np.empty(n)
    wrenches = [np.zeros(6)] * n
    mounted = children(robot)
    for i in reversed(range(n)):
        inertia = robot.inertias[i]
        child = np.zeros(6)
        for c in mounted[i]:
            child = child + adjoint(transforms[c]).T @ wrenches[c]
        wrenches[i] = child + inertia @ accels[i] - ad(twists[i]).T @ inertia @ twists[i]
        tau[i] = wrenches[i] @ screws[i]
    return tau


def crba(robot: NumericRobot, q: np.ndarray) -> np.ndarray:
    """M(q) by the composite-rigid-body algorithm (Featherstone, RBDA §6.2) in the COM
    frames, plus diag(armature) as :func:`mass_matrix`.

    Composite inertias 𝓘ᵢ = 𝓜ᵢ + Σ_{λ(c)=i} Ad_{T_c}ᵀ 𝓘_c Ad_{T_c}; column i is
    F = 𝓘ᵢAᵢ carried to each ancestor j (F ← Ad_{T}ᵀ F), M_ij = M_ji = Aⱼᵀ F. Entries
    between joints on different branches are never written: exactly 0.
    """
    n = robot.dof
    parents = robot.parent_array
    screws, transforms = body_steps(robot, q)
    composite = robot.inertias.copy()
    for i in reversed(range(n)):
        if parents[i] >= 0:
            x = adjoint(transforms[i])
            composite[parents[i]] += x.T @ composite[i] @ x
    mass = np.zeros((n, n))
    for i in range(n):
        force = composite[i] @ screws[i]
        mass[i, i] = screws[i] @ force
        j = i
        while parents[j] >= 0:
            force = adjoint(transforms[j]).T @ force
            j = parents[j]
            mass[i, j] = mass[j, i] = screws[j] @ force
    return mass + _armature(robot)


def aba(robot: NumericRobot, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """q̈ by the articulated-body algorithm (Featherstone, RBDA §7.3) in twist form, with
    the armature (on Dᵢ) and friction (τ − τ_f) of :func:`forward_dynamics`.

    Velocities as :func:`rnea`, cᵢ = ad_{Vᵢ}Aᵢq̇ᵢ. Backward: Uᵢ = 𝓘ᴬᵢAᵢ,
    Dᵢ = AᵢᵀUᵢ + aᵢ, uᵢ = τᵢ − τ_f,ᵢ − Aᵢᵀpᵢ; the parent gets Ad_{Tᵢ}ᵀ 𝓘ᵃ Ad_{Tᵢ} with
    𝓘ᵃ = 𝓘ᴬᵢ − UᵢUᵢᵀ/Dᵢ and Ad_{Tᵢ}ᵀ (pᵢ + 𝓘ᵃcᵢ + Uᵢuᵢ/Dᵢ), starting from 𝓘ᴬᵢ = 𝓜ᵢ,
    pᵢ = −ad_{Vᵢ}ᵀ𝓜ᵢVᵢ. Forward: a'ᵢ = Ad_{Tᵢ} a_λ(i) + cᵢ (a₋₁ = [0; −g]),
    q̈ᵢ = (uᵢ − Uᵢᵀa'ᵢ)/Dᵢ, aᵢ = a'ᵢ + Aᵢq̈ᵢ.
    """
    n = robot.dof
    parents = robot.parent_array
    screws, transforms = body_steps(robot, q)
    armature = robot.armature if robot.armature is not None else np.zeros(n)
    force = tau - friction_torque(robot, qd)
    twists, bias_accels = [], []
    articulated = robot.inertias.copy()
    bias = np.empty((n, 6))
    for i, parent in enumerate(parents):
        twist = twists[parent] if parent >= 0 else np.zeros(6)
        twist = adjoint(transforms[i]) @ twist + screws[i] * qd[i]
        twists.append(twist)
        bias_accels.append(ad(twist) @ screws[i] * qd[i])
        bias[i] = -ad(twist).T @ robot.inertias[i] @ twist
    u_vec, d, u = np.empty((n, 6)), np.empty(n), np.empty(n)
    for i in reversed(range(n)):
        u_vec[i] = articulated[i] @ screws[i]
        d[i] = screws[i] @ u_vec[i] + armature[i]
        u[i] = force[i] - screws[i] @ bias[i]
        if parents[i] >= 0:
            reduced = articulated[i] - np.outer(u_vec[i], u_vec[i]) / d[i]
            x = adjoint(transforms[i])
            articulated[parents[i]] += x.T @ reduced @ x
            bias[parents[i]] += x.T @ (bias[i] + reduced @ bias_accels[i]
                                       + u_vec[i] * u[i] / d[i])
    qdd, accels = np.empty(n), []
    for i, parent in enumerate(parents):
        accel = accels[parent] if parent >= 0 else _base_acceleration(robot)
        accel = adjoint(transforms[i]) @ accel + bias_accels[i]
        qdd[i] = (u[i] - u_vec[i] @ accel) / d[i]
        accels.append(accel + screws[i] * qdd[i])
    return qdd
