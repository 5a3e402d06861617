"""Tests of codegen/control.py: the NTSM/FNTSM laws, their Programs and the Gains."""

from __future__ import annotations

import ctypes
import dataclasses
import functools
import shutil
import subprocess

import numpy as np
import pytest
import sympy as sp
from conftest import default_params, model_of
from tolerances import assert_close

from codegen.control import GainSymbols, control_law
from codegen.emit.backends.c.printer import c_function
from codegen.emit.backends.casadi.sx import to_casadi
from codegen.emit.context import c_signature
from codegen.emit.functions import control_programs
from codegen.emit.pipeline import function_signature, programs_of
from codegen.emit.program import Program
from codegen.gains import PAPER_GAINS, PROGRAMS, Gains, gains_size
from codegen.loaders import load_robot
from codegen.templating import runtime_text
from sim import numeric

ROBOT = "planar2"
N = 2
LAWS = tuple(PROGRAMS)
SWITCHING = ("sign", "sat", "mass-scaled")
UNITS = ("rad", "deg")
REL = 1e-12


def _symbols(name: str, n: int = N) -> tuple[sp.Symbol, ...]:
    return tuple(sp.Symbol(f"{name}{i + 1}", real=True) for i in range(n))


# ---------------------------------------------------------------------------
# Symbolic: the closed loop gives the designed ṡ
# ---------------------------------------------------------------------------


def _law_without_switch(law: str):
    """The law with generic symbols; sw(s) kept as opaque symbols W_i."""
    refs = [_symbols(k) for k in ("q", "qd", "q_ref", "qd_ref", "qdd_ref")]
    gains = GainSymbols.make(N)
    result = control_law(law, *refs, gains)
    opaque = set(result.switching)
    kept = [(s, e) for s, e in result.definitions if s not in opaque]

    def expand(expr: sp.Expr) -> sp.Expr:
        for symbol, definition in reversed(kept):
            expr = expr.xreplace({symbol: definition})
        return expr

    return refs, gains, result, expand


@pytest.mark.parametrize("mass_scaled", [0, 1])
@pytest.mark.parametrize("law", LAWS)
def test_closed_loop_sliding_rate_is_the_designed_one(law, mass_scaled):
    """With F = 0: ṡ = −(p/q) c |E2|^{p/q−1} κ M⁻¹ K sw(s) (mass-scaled: without M⁻¹).

    Generic symmetric M and h = C q̇ + G, symbolic p, q, r, κ, c, β, K; each sign
    region of e1, e2 per joint, where s is differentiable (e = ±a, a > 0).
    """
    (q, qd, q_ref, qd_ref, qdd_ref), g, result, expand = _law_without_switch(law)
    a = sp.symbols("a1:3", positive=True)
    b = sp.symbols("b1:3", positive=True)
    c, beta, k = (sp.symbols(f"{x}1:3", positive=True) for x in ("c", "beta", "k"))
    p, qq, r, kappa = sp.symbols("P Q R kappa", positive=True)
    m11, m12, m22, h1, h2 = sp.symbols("M11 M12 M22 h1 h2", real=True)
    mass = sp.Matrix([[m11, m12], [m12, m22]])
    h = sp.Matrix([h1, h2])
    switch = sp.Matrix(result.switching)
    fast = law == "fntsm"
    for signs in (((1, -1), (-1, 1)), ((1, 1), (-1, -1))):   # (σ(e1), σ(e2)) per joint
        subs = {g.p: p, g.q: qq, g.r: r, g.error_scale: kappa, g.mass_scaled: mass_scaled}
        for i, (s1, s2) in enumerate(signs):
            subs.update({g.c[i]: c[i], g.beta[i]: beta[i], g.k[i]: k[i],
                         q_ref[i]: q[i] + s1 * a[i], qd_ref[i]: qd[i] + s2 * b[i]})
        tau = sp.Matrix([expand(t) for t in result.torque(mass, list(h))]).xreplace(subs)
        qdd = mass.inv() * (tau - h)                                 # closed loop, F = 0
        ksw = sp.Matrix([k[i] * switch[i] for i in range(N)])
        drive = ksw if mass_scaled else mass.inv() * ksw
        for i, (s1, s2) in enumerate(signs):
            big1, big2 = kappa * s1 * a[i], kappa * s2 * b[i]
            s = big1 + c[i] * sp.sign(big2) * sp.Abs(big2) ** (p / qq)
            if fast:
                s += beta[i] * sp.sign(big1) * sp.Abs(big1) ** r
            # ṡ = ∂s/∂a ȧ + ∂s/∂b ḃ, ȧ = σ1 ė1 = σ1 e2, ḃ = σ2 ė2 = σ2 (q̈_ref − q̈)
            s_dot = (sp.diff(s, a[i]) * s1 * (s2 * b[i])
                     + sp.diff(s, b[i]) * s2 * (qdd_ref[i] - qdd[i]))
            expected = -(p / qq) * c[i] * sp.Abs(big2) ** (p / qq - 1) * kappa * drive[i]
            assert sp.simplify(s_dot - expected) == 0, (law, signs, i)
            surface = expand(result.surface[i]).xreplace(subs)
            assert sp.simplify(surface - s) == 0, (law, signs, i)


def test_switching_function_is_sign_or_saturation():
    """sw(s) = sgn(s) for φ ≤ 0, sat(s/φ) for φ > 0, exactly, run as straight-line code."""
    *_, result, _ = _law_without_switch("fntsm")
    g = GainSymbols.make(N)
    s, phi, sw = result.surface[0], g.phi[0], result.switching[0]
    known, steps = {s, phi}, []
    for symbol, definition in result.definitions:   # the definitions sw needs from s, φ
        if definition.free_symbols <= known and symbol not in known:
            steps.append((symbol, definition))
            known.add(symbol)
    assert sw in known
    expanded = sw
    for symbol, definition in reversed(steps):
        expanded = expanded.xreplace({symbol: definition})
    assert expanded.subs(phi, 0) == sp.sign(s)
    assert expanded.subs(phi, -sp.Rational(1, 3)) == sp.sign(s)
    f = sp.lambdify([s, phi], sw, modules="numpy", cse=lambda e: (steps, e))
    values = np.concatenate([np.linspace(-3, 3, 61), [0.0, -0.0, 1e-300, -1e-12]])
    for w in (0.3, 1.0, 2.5, 1e-6, 0.05):
        z = np.concatenate([values * w, [w, -w, 1e-310]])
        np.testing.assert_allclose(f(z, w), np.clip(z / w, -1, 1), rtol=1e-15, atol=0)
        assert np.array_equal(f(z, 0.0), np.sign(z))
        assert np.array_equal(f(z, -w), np.sign(z))


# ---------------------------------------------------------------------------
# Numeric: the generated Programs against a plain numpy eq. (35)
# ---------------------------------------------------------------------------


@functools.cache
def programs() -> dict[str, Program]:
    return {p.name: p for p in control_programs(model_of(ROBOT))}


@functools.cache
def evaluator(name: str):
    """f(q, qd, q_ref, qd_ref, qdd_ref, gains, p) -> tau, the Program run by lambdify."""
    program = programs()[name]
    groups = [list(symbols) for _, symbols in program.inputs]
    f = sp.lambdify(groups, list(program.output[1]), modules="numpy",
                    cse=lambda e: (list(program.assignments), e))
    return lambda *args: np.array(f(*args), dtype=float)


@functools.cache
def numeric_robot():
    return load_robot(ROBOT).numeric()


def gains_for(switching: str, units: str) -> Gains:
    return dataclasses.replace(PAPER_GAINS, switching=switching, units=units,
                               phi=(0.7, 2.0) if switching != "sign" else 0.0)


def reference_torque(law: str, gains: Gains, q, qd, q_ref, qd_ref, qdd_ref) -> np.ndarray:
    """Eq. (35) with the sig()/|·| reading, in numpy, M and h from sim.numeric."""
    robot = numeric_robot()
    mass = numeric.mass_matrix(robot, q)
    h = numeric.nonlinear_effects(robot, q, qd)
    kappa = 180.0 / np.pi if gains.units == "deg" else 1.0
    c, k = np.broadcast_to(gains.c, N), np.broadcast_to(gains.k, N)
    beta = np.broadcast_to(gains.beta, N) if law == "fntsm" else np.zeros(N)
    p, q_, r = gains.p, gains.q, gains.r
    e1, e2 = q_ref - q, qd_ref - qd
    big1, big2 = kappa * e1, kappa * e2

    def sig(x, a):
        return np.sign(x) * np.abs(x) ** a

    s = big1 + beta * sig(big1, r) + c * sig(big2, p / q_)
    if gains.switching == "sign":
        sw = np.sign(s)
    else:
        phi = np.broadcast_to(gains.phi, N)
        sw = np.clip(s / phi, -1.0, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        e2_term = np.where(e2 == 0.0, 0.0, e2 * np.abs(big2) ** (1.0 - p / q_))
    u = (q_ / p) / c * (1.0 + r * beta * np.abs(big1) ** (r - 1.0)) * e2_term
    switch = mass @ (k * sw) if gains.switching == "mass-scaled" else k * sw
    return mass @ qdd_ref + h + mass @ u + switch


def random_states(rng: np.random.Generator, count: int):
    """Random states, then the edge cases: e1 = 0, e2 = 0, both, mixed signs, tiny."""
    for _ in range(count):
        q, qd = rng.uniform(-2, 2, N), rng.uniform(-2, 2, N)
        yield q, qd, q + rng.uniform(-0.5, 0.5, N), qd + rng.uniform(-1, 1, N)
    q, qd = np.array([0.3, -1.1]), np.array([0.7, 0.2])
    for e1, e2 in (([0, 0], [0, 0]), ([0, 0], [0.1, -0.2]), ([0.1, -0.2], [0, 0]),
                   ([0.05, -0.05], [-0.3, 0.3]), ([1e-9, -1e-12], [-1e-10, 1e-300]),
                   ([0, -0.2], [0.1, 0])):
        yield q, qd, q + np.array(e1), qd + np.array(e2)


@pytest.mark.parametrize("units", UNITS)
@pytest.mark.parametrize("switching", SWITCHING)
@pytest.mark.parametrize("law", LAWS)
def test_program_equals_numpy_eq35(law, switching, units, rng):
    gains = gains_for(switching, units)
    vector = gains.vector(N)
    params = default_params(model_of(ROBOT))
    f = evaluator(PROGRAMS[law])
    for q, qd, q_ref, qd_ref in random_states(rng, 6):
        qdd_ref = rng.uniform(-3, 3, N)
        tau = f(q, qd, q_ref, qd_ref, qdd_ref, vector, params)
        assert np.all(np.isfinite(tau))
        expected = reference_torque(law, gains, q, qd, q_ref, qd_ref, qdd_ref)
        assert_close(tau, expected, REL, f"{law} {switching} {units}")


@pytest.mark.parametrize("law", LAWS)
def test_at_zero_error_the_law_is_computed_torque(law, rng):
    """e1 = e2 = 0: s = 0, sgn(0) = 0, u = 0, so τ = M q̈_ref + C q̇ + G exactly."""
    robot = numeric_robot()
    q, qd, qdd_ref = rng.uniform(-2, 2, N), rng.uniform(-2, 2, N), rng.uniform(-2, 2, N)
    tau = evaluator(PROGRAMS[law])(q, qd, q, qd, qdd_ref, PAPER_GAINS.vector(N),
                                   default_params(model_of(ROBOT)))
    expected = numeric.mass_matrix(robot, q) @ qdd_ref + numeric.nonlinear_effects(robot, q, qd)
    assert_close(tau, expected, REL, law)


@pytest.mark.parametrize("switching", SWITCHING)
@pytest.mark.parametrize("law", LAWS)
def test_sliding_rate_by_finite_differences(law, switching, rng):
    """The real planar2 closed loop: central differences of s along the motion."""
    gains = gains_for(switching, "deg")
    vector = gains.vector(N)
    robot = numeric_robot()
    kappa = 180.0 / np.pi
    c, k, beta = np.array(gains.c), np.array(gains.k), np.array(gains.beta)
    beta = beta if law == "fntsm" else 0.0 * beta
    ratio = gains.p / gains.q

    def surface(e1, e2):
        big1, big2 = kappa * e1, kappa * e2
        return (big1 + beta * np.sign(big1) * np.abs(big1) ** gains.r
                + c * np.sign(big2) * np.abs(big2) ** ratio)

    for _ in range(4):
        q, qd, qdd_ref = rng.uniform(-2, 2, N), rng.uniform(-2, 2, N), rng.uniform(-2, 2, N)
        e1 = rng.choice([-1, 1], N) * rng.uniform(0.05, 0.3, N)
        e2 = rng.choice([-1, 1], N) * rng.uniform(0.05, 0.3, N)
        tau = evaluator(PROGRAMS[law])(q, qd, q + e1, qd + e2, qdd_ref, vector,
                                       default_params(model_of(ROBOT)))
        mass = numeric.mass_matrix(robot, q)
        qdd = numeric.forward_dynamics(robot, q, qd, tau)
        e2_dot = qdd_ref - qdd
        dt = 1e-6
        s_plus = surface(e1 + e2 * dt + e2_dot * dt**2 / 2, e2 + e2_dot * dt)
        s_minus = surface(e1 - e2 * dt + e2_dot * dt**2 / 2, e2 - e2_dot * dt)
        s_dot = (s_plus - s_minus) / (2 * dt)
        s = surface(e1, e2)
        sw = np.sign(s) if switching == "sign" else np.clip(s / np.array(gains.phi), -1, 1)
        drive = k * sw if switching == "mass-scaled" else np.linalg.solve(mass, k * sw)
        expected = -ratio * c * np.abs(kappa * e2) ** (ratio - 1) * kappa * drive
        assert_close(s_dot, expected, 1e-6, f"{law} {switching}")


# ---------------------------------------------------------------------------
# Backends: C99 (strict, compiled and called), CasADi; program structure
# ---------------------------------------------------------------------------


def _c_source(programs_: list[Program]) -> str:
    parts = [runtime_text("kg_common.h"), runtime_text("kg_sincos.h")]
    for program in programs_:
        f = c_function(function_signature(ROBOT, program), program)
        body = "\n".join(f"    {line}" for line in (*f.unpack, *f.body, *f.store))
        signature = c_signature(f.sig)
        parts.append(f"{signature};\n{signature}\n{{\n{body}\n}}")
    return "\n\n".join(parts) + "\n"


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not available")
def test_c99_strict_compiles_and_matches(tmp_path, rng):
    source = tmp_path / "control.c"
    source.write_text(_c_source(list(programs().values())))
    library = tmp_path / "libcontrol.so"
    flags = ["-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror"]
    subprocess.run(["gcc", *flags, "-c", str(source), "-o", str(tmp_path / "control.o")],
                   check=True, capture_output=True, text=True)
    subprocess.run(["gcc", *flags, "-O2", "-shared", "-fPIC", str(source), "-o", str(library),
                    "-lm"], check=True, capture_output=True, text=True)
    lib = ctypes.CDLL(str(library))
    params = default_params(model_of(ROBOT))

    def ptr(a: np.ndarray):
        return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    for law in LAWS:
        for switching in SWITCHING:
            vector = np.ascontiguousarray(gains_for(switching, "deg").vector(N))
            for q, qd, q_ref, qd_ref in random_states(rng, 2):
                qdd_ref = rng.uniform(-3, 3, N)
                args = [np.ascontiguousarray(x, dtype=float)
                        for x in (q, qd, q_ref, qd_ref, qdd_ref, vector, params)]
                out = np.zeros(N)
                getattr(lib, f"{ROBOT}_{PROGRAMS[law]}")(*map(ptr, args), ptr(out))
                expected = evaluator(PROGRAMS[law])(*args)
                assert_close(out, expected, REL, f"C {law} {switching}")


def test_casadi_function_matches(rng):
    vector = gains_for("sat", "deg").vector(N)
    params = default_params(model_of(ROBOT))
    for law in LAWS:
        function = to_casadi(programs()[PROGRAMS[law]])
        for q, qd, q_ref, qd_ref in random_states(rng, 2):
            qdd_ref = rng.uniform(-3, 3, N)
            args = (q, qd, q_ref, qd_ref, qdd_ref, vector, params)
            out = np.array(function(*args)).ravel()
            assert_close(out, evaluator(PROGRAMS[law])(*args), REL, f"casadi {law}")


def test_program_interface_and_operations():
    model = model_of(ROBOT)
    names = [p.name for p in programs_of(model)]
    start = names.index("ntsm_torque")   # other function families follow the laws
    assert names[start:start + 2] == ["ntsm_torque", "fntsm_torque"]
    dynamics = {p.name: p.operations for p in programs_of(model)}
    for program in programs().values():
        assert [a.name for a, _ in program.inputs] == [
            "q", "qd", "q_ref", "qd_ref", "qdd_ref", "gains", "p"]
        assert [a.size for a, _ in program.inputs][:6] == [N] * 5 + [gains_size(N)]
        assert program.output[0].name == "tau" and program.output[0].shape == (N,)
        # the law adds a bounded amount of work per joint to the inverse dynamics
        overhead = program.operations - dynamics["inverse_dynamics"]
        assert 0 < overhead < 100 * N, (program.name, overhead)
    assert programs()["ntsm_torque"].operations < programs()["fntsm_torque"].operations
    # no negative powers of anything that can vanish
    for program in programs().values():
        for _, expr in (*program.assignments, *((None, e) for e in program.output[1])):
            for power in expr.atoms(sp.Pow):
                if isinstance(power.base, sp.Abs):
                    assert not power.exp.is_negative, power
    # deterministic
    again = control_programs(model)
    assert [c_function(ROBOT, p).body for p in again] == [
        c_function(ROBOT, p).body for p in programs().values()]


# ---------------------------------------------------------------------------
# Gains
# ---------------------------------------------------------------------------


def test_paper_gains_vector():
    v = PAPER_GAINS.vector(2)
    assert v.shape == (gains_size(2),) == (13,)
    np.testing.assert_array_equal(v[:8], [55, 58, 22, 15, 10, 10, 0, 0])
    np.testing.assert_array_equal(v[8:12], [5, 3, 3, 0])
    assert v[12] == pytest.approx(180 / np.pi, rel=1e-15)
    sat = Gains(c=2.0, beta=1.0, k=(1, 2, 3), phi=0.1, switching="sat").vector(3)
    np.testing.assert_array_equal(sat, [2, 2, 2, 1, 1, 1, 1, 2, 3, 0.1, 0.1, 0.1,
                                        5, 3, 3, 0, 1])
    scaled = dataclasses.replace(PAPER_GAINS, switching="mass-scaled", units="rad")
    assert scaled.vector(2)[-2:].tolist() == [1.0, 1.0]


BAD_GAINS = [
    ("p", dict(p=4)),
    ("p", dict(p=5.0)),
    ("p", dict(p=True, q=1)),
    ("q", dict(q=-3)),
    ("p", dict(p=7, q=3)),
    ("p", dict(p=3, q=5)),
    ("p", dict(p=3, q=3)),
    ("r", dict(r=1.0)),
    ("r", dict(r=0.5)),
    ("r", dict(r=float("nan"))),
    ("c", dict(c=0.0)),
    ("c", dict(c=(55.0, -1.0))),
    ("c", dict(c=(1.0, 2.0, 3.0))),
    ("c", dict(c=(1.0, float("inf")))),
    ("c", dict(c="big")),
    ("beta", dict(beta=(0.0, 1.0))),
    ("k", dict(k=-10.0)),
    ("k", dict(k=((1.0, 2.0),))),
    ("phi", dict(phi=(1.0, 2.0, 3.0))),
    ("phi", dict(switching="sat")),
    ("phi", dict(switching="sat", phi=(0.1, -0.1))),
    ("switching", dict(switching="tanh")),
    ("units", dict(units="grad")),
]


@pytest.mark.parametrize(("field", "change"), BAD_GAINS)
def test_bad_gains_raise_naming_the_field(field, change):
    gains = dataclasses.replace(PAPER_GAINS, **change)
    with pytest.raises(ValueError, match=rf"^Gains\.{field}:"):
        gains.validate(2)
    with pytest.raises(ValueError, match=rf"^Gains\.{field}:"):
        gains.vector(2)


def test_good_gains_validate():
    PAPER_GAINS.validate(2)
    Gains(c=1.0, beta=1.0, k=1.0, p=np.int64(7), q=5, r=1.5, switching="sat", phi=0.05,
          units="deg").validate(6)
    with pytest.raises(ValueError, match=r"Gains\.c:.*3 values"):
        PAPER_GAINS.validate(3)
