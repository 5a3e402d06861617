"""`kanegen bench` on a floating base (solo12): states of size nq / nv, every backend
checked against Pinocchio's Python call (no numeric path), the ratios to Pinocchio; the
contact functions' counterparts (RigidConstraintModels, :mod:`sim.bench.contacts`), in
Python and in the C++ loop, against the generated functions (solo12's point feet in C,
talos_reduced's 6d soles in numpy).

No timed assertions: the rows, their checks and that the ratios are numbers.
"""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
from click.testing import CliRunner
from generation import GENERATED

from codegen.cli import main
from codegen.emit.contact_counterparts import BAUMGARTE_KD
from codegen.loaders import load_robot
from codegen.manifest import Manifest
from sim.bench import cpp, runner
from sim.bench.cases import CHECK, RTOL, load_case, max_error
from sim.pinocchio_model import (
    BASE_FIELDS,
    CONTACT_FIELDS,
    JOINT_FIELDS,
    contact_numbers,
    model_numbers,
)

pytest.importorskip("pinocchio")

#: Our dynamics functions with a Pinocchio counterpart (crba, computeCoriolisMatrix,
#: computeGeneralizedGravity, nonLinearEffects, rnea, aba).
DYNAMICS = ("mass_matrix", "coriolis_matrix", "gravity", "nonlinear_effects",
            "inverse_dynamics", "forward_dynamics")
#: The centre of mass and centroidal momentum (centerOfMass, ..., dhg at a = 0).
CENTROIDAL = ("center_of_mass", "center_of_mass_jacobian", "center_of_mass_drift",
              "centroidal_momentum_matrix", "centroidal_momentum", "centroidal_momentum_bias")
#: The contact functions (getFrameJacobian, getFrame(Classical)Acceleration,
#: constraintDynamics on RigidConstraintModels).
CONTACTS = ("contact_jacobian", "contact_drift", "contact_dynamics",
            "contact_dynamics_corrected", "impulse_dynamics")


def test_floating_states_and_pinocchio_references():
    case = load_case("solo12", None, 300)
    assert tuple(case.functions) == (*DYNAMICS, *CENTROIDAL, *CONTACTS, "regressor",
                                     "contact_dynamics_derivatives")
    assert case.references["contact_dynamics"].shape == (CHECK, 18 + 12)   # qdd, then lam
    assert case.references["regressor"].shape == (CHECK, 18, 130)   # through pinocchio_map
    q = case.states["q"]
    assert q.shape == (300, 19) and case.states["qd"].shape == (300, 18)
    np.testing.assert_allclose(np.linalg.norm(q[:, 3:7], axis=1), 1.0, rtol=1e-15)
    assert case.references["mass_matrix"].shape == (CHECK, 18, 18)
    mass = case.references["mass_matrix"][0]
    np.testing.assert_array_equal(mass, mass.T)          # crba's upper triangle mirrored
    numbers = model_numbers(case.robot)                  # the C++ loop's: flagged floating
    assert numbers[0] == -13 and numbers.size == 4 + BASE_FIELDS + 12 * JOINT_FIELDS


def test_quick_bench_of_solo12_checks_against_pinocchio(tmp_path):
    out = tmp_path / "bench.json"
    result = CliRunner().invoke(main, [
        "bench", "--quick", "--robot", "solo12", "--backend", "jinja-c", "--backend",
        "pinocchio", "--backend", "pinocchio-cpp", "--backend", "numeric", "--json", str(out)])
    assert result.exit_code == 0, result.output
    assert "numeric left out" in result.output
    records = json.loads(out.read_text())["records"]
    assert {r["robot"] for r in records} == {"solo12"}
    assert "numeric" not in {r["backend"] for r in records}
    assert not [r for r in records if r["status"] == "mismatch"]
    rows = {(r["function"], r["backend"], r["mode"], r["batch"]): r for r in records}
    for fname in (*DYNAMICS, *CONTACTS):
        for key in ((fname, "jinja-c", "c-loop", 1), (fname, "jinja-c", "python-call", 1),
                    (fname, "pinocchio", "python-call", 1)):
            rec = rows[key]
            assert rec["status"] == "ok" and rec["checked"], rec
            assert rec["max_error"] <= RTOL and rec["repeats"] == 3
        ratio = rows[(fname, "jinja-c", "python-call", 1)]["pinocchio_ratio"]
        for clock in ("cpu", "wall"):
            assert math.isfinite(ratio[clock]["median"]) and ratio[clock]["median"] > 0
        cpp = rows[(fname, "pinocchio-cpp", "c-loop", 1)]
        assert cpp["status"] in ("ok", "unavailable")    # --quick: only a cached binary
        if cpp["status"] == "ok":
            assert cpp["max_error"] <= RTOL
            loop = rows[(fname, "jinja-c", "c-loop", 1)]["pinocchio_ratio"]["cpu"]
            assert math.isfinite(loop["median"]) and loop["median"] > 0
    assert set(runner.PLAN["jinja-c"]) == {m for (_, b, m, _) in rows if b == "jinja-c"}


def test_contact_numbers_are_the_python_models_frames():
    """The C++ loop's contact frames (contact_numbers) are those of the Python
    counterparts' constraint models: the same joint (free-flyer shift) and placement."""
    import pinocchio as pin

    from sim.bench.contacts import pinocchio_contacts

    for name, rows in (("solo12", 3), ("talos_reduced", 6)):
        robot = load_robot(name)
        numbers = contact_numbers(robot)
        count = len(robot.contacts)
        assert numbers[0] == count and numbers.size == 1 + count * CONTACT_FIELDS
        contacts = pinocchio_contacts(robot)
        for k, constraint in enumerate(contacts.constraint_models):
            row = numbers[1 + k * CONTACT_FIELDS:1 + (k + 1) * CONTACT_FIELDS]
            assert row[0] == rows == constraint.residualSize()
            assert int(row[1]) + 2 == constraint.joint1_id     # link + universe + free-flyer
            placement = pin.SE3(row[2:11].reshape(3, 3), row[11:14])
            assert placement.isApprox(constraint.joint1_placement, 1e-12)
            assert constraint.reference_frame == pin.ReferenceFrame.LOCAL


def _loaded(name: str, functions):
    """The bench case of ``name``'s ``functions`` and the module they are called from:
    solo12's package (C), talos_reduced's numpy module (its C takes a minute or more to
    compile from a cold cache; the case needs only its manifest)."""
    if name == "solo12":
        import generated.solo12

        return load_case(name, list(functions), 300), generated.solo12
    from test_contacts import numpy_only

    package = SimpleNamespace(manifest=Manifest.read(GENERATED / name))
    return load_case(name, list(functions), 300, package=package), numpy_only(name)


def test_cpp_contact_counterparts_compile_and_equal_the_generated_functions():
    """Pinocchio's C++ loop of the contact functions alone (compiled here when not cached:
    a minute or so) against the generated functions at the checked states, every output
    (contact_dynamics: q̈ and λ, a 6d sole's halves swapped to [n; f]; the corrected one
    against Pinocchio's Baumgarte corrector, Kp = 0, Kd = BAUMGARTE_KD, its correction
    input −Kd J v; impulse_dynamics: v⁺ and the impulse)."""
    exe = cpp.pinocchio_executable(True, CONTACTS)
    assert exe.functions == frozenset(CONTACTS)
    for name in ("solo12", "talos_reduced"):
        case, module = _loaded(name, CONTACTS)
        results = cpp.run_pinocchio_loop(case, exe, repeats=1, target_ns=1e4)
        assert set(results) == set(CONTACTS)
        q, qd, tau, correction = (case.states[a][:CHECK]
                                  for a in ("q", "qd", "tau", "correction"))
        jacobian = module.contact_jacobian(q)
        # the correction is the corrector's −Kd J v, and it is not nothing
        expected = -BAUMGARTE_KD * np.einsum("kij,kj->ki", jacobian, qd)
        assert np.abs(correction - expected).max() <= RTOL * np.abs(expected).max()
        assert np.abs(correction).max() > 1.0
        ours = {"contact_jacobian": jacobian,
                "contact_drift": module.contact_drift(q, qd),
                "contact_dynamics": np.hstack(module.contact_dynamics(q, qd, tau)),
                "contact_dynamics_corrected": np.hstack(
                    module.contact_dynamics_corrected(q, qd, tau, correction)),
                "impulse_dynamics": np.hstack(module.impulse_dynamics(q, qd))}
        # the corrector changes the solution; the impulse closes the contacts (J v⁺ = 0)
        assert np.abs(ours["contact_dynamics_corrected"] - ours["contact_dynamics"]).max() > 1e-3
        v_plus = ours["impulse_dynamics"][:, :qd.shape[1]]
        assert np.abs(np.einsum("kij,kj->ki", jacobian, v_plus)).max() <= 1e-9 * np.abs(
            np.einsum("kij,kj->ki", jacobian, qd)).max()
        for fname, value in ours.items():
            loop = results[fname].outputs.reshape(np.shape(value))
            scale = max(1.0, np.abs(value).max())
            assert np.abs(loop - value).max() <= RTOL * scale, (name, fname)
            assert max_error(loop, case.references[fname]) <= RTOL   # Pinocchio's Python
            assert all(t > 0 for t in results[fname].cpu_samples)
