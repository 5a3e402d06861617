"""Symbolic SE(3) operations on twists ξ = [ω; v] and wrenches F = [m; f].

Murray, Li & Sastry ch. 2 and the paper's eqs. (1)-(4); all functions take and
return SymPy matrices (a joint's exponential, eq. (5), is its kind's:
:meth:`codegen.joints.base.JointKind.exponential`). Poses are kept as a rotation R and
a position p rather than 4×4 matrices, so no work is spent on the constant last row.
"""

from __future__ import annotations

import sympy as sp

Matrix = sp.ImmutableMatrix


def hat(w: Matrix) -> Matrix:
    """ω̂, the skew-symmetric matrix with ω̂ x = ω × x."""
    return Matrix([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def compose(a: tuple[Matrix, Matrix], b: tuple[Matrix, Matrix]) -> tuple[Matrix, Matrix]:
    """(R_a, p_a)(R_b, p_b) = (R_a R_b, R_a p_b + p_a)."""
    (ra, pa), (rb, pb) = a, b
    return Matrix(ra * rb), Matrix(ra * pb + pa)


def adjoint(pose: tuple[Matrix, Matrix], xi: Matrix) -> Matrix:
    """Ad_g ξ = [R ω; p × (R ω) + R v]."""
    rot, pos = pose
    w = rot * xi[:3, 0]
    return Matrix.vstack(w, pos.cross(w) + rot * xi[3:, 0])


def adjoint_inv(pose: tuple[Matrix, Matrix], xi: Matrix) -> Matrix:
    """Ad_g⁻¹ ξ = [Rᵀ ω; Rᵀ (v − p × ω)]."""
    rot, pos = pose
    w, v = xi[:3, 0], xi[3:, 0]
    return Matrix.vstack(rot.T * w, rot.T * (v - pos.cross(w)))


def bracket(a: Matrix, b: Matrix) -> Matrix:
    """Lie bracket [a, b] = ad_a b = [ω_a × ω_b; ω_a × v_b + v_a × ω_b]."""
    wa, va, wb, vb = a[:3, 0], a[3:, 0], b[:3, 0], b[3:, 0]
    return Matrix.vstack(wa.cross(wb), wa.cross(vb) + va.cross(wb))


def coadjoint(xi: Matrix, wrench: Matrix) -> Matrix:
    """ad_ξᵀ F = −[ω × m + v × f; ω × f] for F = [m; f]."""
    w, v, m, f = xi[:3, 0], xi[3:, 0], wrench[:3, 0], wrench[3:, 0]
    return Matrix.vstack(-(w.cross(m) + v.cross(f)), -w.cross(f))
