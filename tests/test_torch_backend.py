"""The PyTorch backend (issue 31): ``<robot>_torch.py``, pure torch functions.

- Every function of planar2 and panda equals the C backend's in float64 (relative
  1e-12 of the output's largest entry), on one state and on a batch of shape (3, 4),
  with an unbatched input broadcast against batched ones; float32 tensors in give
  float32 out within :data:`FLOAT32`; numpy arrays (no tensor among the inputs) become
  tensors of the default dtype, and take the dtype of a tensor given beside them.
- ``PACKAGE.torch`` is the lazy view of a package generated with ``backends=("torch",)``.
- Autograd goes through every function (a scalar of every output, backward to every
  input); ``torch.autograd.gradcheck`` on a small function.
- Panda's inverse and forward dynamics are ``torch.autograd.Function`` subclasses whose
  backward is the vector-Jacobian product with the generated derivatives (and whose jvp
  the Jacobian-vector product): ``torch.autograd.functional.jacobian`` (vectorized too),
  ``torch.func.jacrev`` and ``torch.func.jacfwd`` under ``torch.func.vmap`` of τ and q̈
  equal the C's derivatives and central differences; the gradient in a runtime
  parameter (panda's g, planar2's m2) runs the plain straight line and equals a central
  difference.
"""

from __future__ import annotations

import importlib
import importlib.util

import numpy as np
import pytest
from generation import generate_into, import_generated

torch = pytest.importorskip("torch")

#: float32 against the C's float64: relative to the output's largest entry (float32's
#: epsilon is 1.2e-7; the straight lines of panda are a few thousand operations deep).
FLOAT32 = 2e-4
#: float64 against the C (which fuses multiply-adds): relative to the largest entry.
FLOAT64 = 1e-12
#: Central differences of step H: truncation ~H², rounding ~eps/H.
H = 1e-5
BATCH = (3, 4)


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    root = tmp_path_factory.mktemp("torch")
    generate_into(root, "planar2", backends=("torch",))   # the C of the checked-in planar2
    generate_into(root, "panda", backends=("torch",))     # with its derivatives
    return root


def module_of(path):
    spec = importlib.util.spec_from_file_location(f"{path.stem}_test", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def planar2(root):
    """The generated planar2 package (its C compiled, or found in the cache)."""
    return import_generated(root, "planar2").PACKAGE


@pytest.fixture(scope="module")
def panda(root):
    """(torch module of the generated panda, the checked-in panda's package): the torch
    module read from its file (no second build of panda's C)."""
    package = importlib.import_module("generated.panda").PACKAGE
    module = module_of(root / "panda" / "panda_torch.py")
    assert (root / "panda" / "manifest.json").read_bytes() == (
        package.folder / "manifest.json").read_bytes()
    return module, package


def random_input(rng, arg, batch=()):
    """A valid random value of input ``arg``: joint values, or gains (positive, φ > 0;
    the baselines' [kp, kd], 2n, positive)."""
    if arg.name == "gains" and arg.size % 2 == 0:   # PDGains: 2n (the paper's 4n + 5 is odd)
        return rng.uniform(1.0, 5.0, (*batch, arg.size))
    if arg.name == "gains":
        n = (arg.size - 5) // 4
        one = np.concatenate([rng.uniform(1.0, 5.0, 3 * n), rng.uniform(0.5, 1.0, n),
                              [5.0, 3.0, 3.0, 0.0, 1.0]])
        return np.broadcast_to(one, (*batch, arg.size)).copy()
    if arg.name == "pi":
        return rng.uniform(0.5, 2.0, (*batch, arg.size))
    return rng.uniform(-1.5, 1.5, (*batch, arg.size))


def t64(x):
    return torch.as_tensor(x, dtype=torch.float64)


def close(ours, reference, tol, what):
    ours = ours.detach().numpy() if isinstance(ours, torch.Tensor) else np.asarray(ours)
    reference = np.asarray(reference)
    assert ours.shape == reference.shape, what
    scale = max(1.0, float(np.abs(reference).max(initial=0.0)))
    error = float(np.abs(ours - reference).max(initial=0.0))
    assert error <= tol * scale, f"{what}: {error:.3g} > {tol:g} x {scale:.3g}"


def each(result):
    return result if isinstance(result, tuple) else (result,)


def check_every_function(rng, module, package):
    for f in package.manifest.functions:
        c, t = getattr(package.c, f.name), getattr(module, f.name)
        single = [random_input(rng, a) for a in f.positional]
        batched = [random_input(rng, a, BATCH) for a in f.positional]
        # the first input unbatched: broadcast against the others
        mixed = [single[0], *batched[1:]] if len(f.positional) > 1 else batched
        # no tensor input: the default dtype; the parameters as float64 tensors instead
        extra = {} if f.positional else {"p": t64(module.DEFAULTS)}
        for args in (single, batched, mixed):
            reference = each(c(*args))
            for ours, ref in zip(each(t(*map(t64, args), **extra)), reference, strict=True):
                assert isinstance(ours, torch.Tensor) and ours.dtype == torch.float64, f.name
                close(ours, ref, FLOAT64, f.name)
        if batched:
            low = each(t(*(torch.as_tensor(a, dtype=torch.float32) for a in batched)))
        else:   # the parameters alone: p gives the dtype
            low = each(t(p=torch.tensor(module.DEFAULTS, dtype=torch.float32)))
        for ours, ref in zip(low, each(c(*batched)), strict=True):
            assert ours.dtype == torch.float32, f.name
            close(ours, ref, FLOAT32, f"{f.name} (float32)")
        # autograd through the function: every output to every input
        if batched:
            inputs = [t64(a).requires_grad_() for a in batched]
            outputs = each(t(*inputs))
            total = sum((o * torch.as_tensor(rng.normal(size=o.shape))).sum() for o in outputs)
            grads = torch.autograd.grad(total, inputs, allow_unused=True)
            for x, g in zip(inputs, grads, strict=True):
                assert g is None or (g.shape == x.shape and torch.isfinite(g).all()), f.name


def test_every_planar2_function_equals_the_c(rng, planar2):
    assert planar2.torch.__name__ == "planar2.planar2_torch"   # the lazy view
    check_every_function(rng, planar2.torch, planar2)


def test_every_panda_function_equals_the_c(rng, panda):
    check_every_function(rng, *panda)


def test_dtype_and_conversions(rng, planar2):
    t = planar2.torch
    q, qd, qdd = (rng.uniform(-1.5, 1.5, 2) for _ in range(3))
    expected = planar2.c.inverse_dynamics(q, qd, qdd)
    # no tensor among the inputs: the default dtype (float32 unless set)
    default = t.inverse_dynamics(q, qd, qdd)
    assert default.dtype == torch.get_default_dtype()
    close(default, expected, FLOAT32, "numpy in")
    # a tensor beside numpy arrays and lists gives its dtype to them
    ours = t.inverse_dynamics(t64(q), qd, list(qdd))
    assert ours.dtype == torch.float64
    close(ours, expected, FLOAT64, "mixed in")
    low = t.inverse_dynamics(torch.as_tensor(q, dtype=torch.float32), qd, qdd, m2=45.0)
    assert low.dtype == torch.float32   # a Python float does not promote it
    with pytest.raises(TypeError, match="must be real"):
        t.inverse_dynamics(torch.zeros(2, dtype=torch.complex128), qd, qdd)


def test_runtime_parameters_by_name_or_as_p(rng, planar2):
    t = planar2.torch
    q, qd, qdd = (t64(random_input(rng, planar2.manifest.functions[0].inputs[0]))
                  for _ in range(3))
    p = np.array(t.DEFAULTS) * 1.1
    named = dict(zip(t.PARAMETERS, p, strict=True))
    expected = planar2.c.inverse_dynamics(q.numpy(), qd.numpy(), qdd.numpy(), p=p)
    close(t.inverse_dynamics(q, qd, qdd, p=p), expected, FLOAT64, "p")
    close(t.inverse_dynamics(q, qd, qdd, **named), expected, FLOAT64, "by name")
    close(t.inverse_dynamics(q, qd, qdd, m2=45.0), t.inverse_dynamics(q, qd, qdd), FLOAT64,
          "a default given")
    with pytest.raises(TypeError, match="either as p or by name"):
        t.inverse_dynamics(q, qd, qdd, m2=1.0, p=p)
    with pytest.raises(ValueError, match=r"q must have shape \(2,\) or \(\.\.\., 2\)"):
        t.inverse_dynamics(q[:1], qd, qdd)


def test_gradient_in_a_runtime_mass_equals_a_central_difference(rng, planar2):
    t = planar2.torch
    q, qd, qdd = (t64(rng.uniform(-1.5, 1.5, (*BATCH, 2))) for _ in range(3))
    target = t64(rng.normal(size=(*BATCH, 2)))

    def loss(m2):
        return torch.sum((t.inverse_dynamics(q, qd, qdd, m2=m2) - target) ** 2)

    m2 = torch.tensor(45.0, dtype=torch.float64, requires_grad=True)
    (grad,) = torch.autograd.grad(loss(m2), m2)
    difference = (loss(45.0 + H) - loss(45.0 - H)) / (2 * H)
    assert abs(float(grad) - float(difference)) <= 1e-8 * max(1.0, abs(float(difference)))


def test_gradcheck_on_a_small_function(rng, planar2):
    t = planar2.torch
    q, qd, tau = (t64(rng.uniform(-1.5, 1.5, (2, 2))).requires_grad_() for _ in range(3))
    assert torch.autograd.gradcheck(t.forward_dynamics, (q, qd, tau))
    assert torch.autograd.gradgradcheck(t.mass_matrix, (q,))


def central(f, x, h=H):
    """Central-difference Jacobian of ``f`` (to a vector) at the vector ``x``."""
    columns = []
    for k in range(x.size):
        e = np.zeros_like(x)
        e[k] = h
        columns.append((np.asarray(f(x + e)) - np.asarray(f(x - e))) / (2 * h))
    return np.stack(columns, axis=-1)


def test_panda_dynamics_differentiate_by_the_generated_derivatives(rng, panda):
    t, package = panda
    n = package.manifest.dof
    q, qd, qdd, tau = (rng.uniform(-1.5, 1.5, n) for _ in range(4))
    for name in ("inverse_dynamics", "forward_dynamics"):
        assert issubclass(getattr(t, f"_{name}_function"), torch.autograd.Function)
        out = getattr(t, name)(*(t64(x).requires_grad_() for x in (q, qd, qdd)))
        assert type(out.grad_fn).__name__ == f"_{name}_functionBackward"
    dtau = package.c.inverse_dynamics_derivatives(q, qd, qdd)
    jacobians = torch.autograd.functional.jacobian(t.inverse_dynamics, (t64(q), t64(qd),
                                                                        t64(qdd)))
    for ours, ref in zip(jacobians, (*dtau, package.c.mass_matrix(q)), strict=True):
        close(ours, ref, FLOAT64, "dtau")
    dqdd = package.c.forward_dynamics_derivatives(q, qd, tau)
    jacobians = torch.autograd.functional.jacobian(t.forward_dynamics, (t64(q), t64(qd),
                                                                        t64(tau)))
    for ours, ref in zip(jacobians, dqdd, strict=True):
        close(ours, ref, FLOAT64, "dqdd")
    for k, x in enumerate((q, qd, tau)):
        def f(y, k=k):
            args = [q, qd, tau]
            args[k] = y
            return package.c.forward_dynamics(*args)
        close(jacobians[k], central(f, x), 1e-8, f"dqdd d{k} (central)")
    # the generated derivatives against autograd of the plain straight line
    plain = torch.autograd.functional.jacobian(
        lambda *x: t._forward_dynamics_plain(*x, t64(t.DEFAULTS)), (t64(q), t64(qd), t64(tau)))
    for ours, ref in zip(jacobians, plain, strict=True):
        close(ours, ref.numpy(), FLOAT64, "dqdd (plain)")
    # torch.func: forward and reverse mode under vmap (the Function's jvp, vmap rule)
    qb, qdb, qddb = (t64(rng.uniform(-1.5, 1.5, (5, n))) for _ in range(3))
    p = t64(t.DEFAULTS)
    reference = (*package.c.inverse_dynamics_derivatives(*(x.numpy() for x in (qb, qdb, qddb))),
                 package.c.mass_matrix(qb.numpy()))
    for mode in (torch.func.jacfwd, torch.func.jacrev):
        ours = torch.func.vmap(mode(lambda *x: t._inverse_dynamics(*x, p), argnums=(0, 1, 2)))(
            qb, qdb, qddb)
        for a, b in zip(ours, reference, strict=True):
            close(a, b, FLOAT64, f"dtau ({mode.__name__})")
    ours = torch.autograd.functional.jacobian(lambda x: t.forward_dynamics(x, qd, tau), t64(q),
                                              vectorize=True)
    close(ours, dqdd[0], FLOAT64, "dqdd/dq (vectorize)")
    # reverse mode, batched, with an input broadcast against the batch
    qb, qdb, taub = (rng.uniform(-1.5, 1.5, (*BATCH, n)) for _ in range(3))
    tau_t = t64(taub).requires_grad_()
    (grad,) = torch.autograd.grad(torch.sum(t.forward_dynamics(qb, qdb, tau_t) ** 2), tau_t)
    fd = package.c.forward_dynamics_derivatives(qb, qdb, taub)[2]
    qdd_b = package.c.forward_dynamics(qb, qdb, taub)
    close(grad, 2 * np.einsum("...ij,...i->...j", fd, qdd_b), FLOAT64, "grad tau")
    qd1 = t64(qdb[0, 0]).requires_grad_()
    (grad,) = torch.autograd.grad(torch.sum(t.inverse_dynamics(t64(qb), qd1, t64(qb)) ** 2),
                                  qd1)
    dtau_dqd = package.c.inverse_dynamics_derivatives(qb, qdb[0, 0], qb)[1]
    close(grad, 2 * np.einsum("abij,abi->j", dtau_dqd, package.c.inverse_dynamics(
        qb, qdb[0, 0], qb)), FLOAT64, "grad qd (broadcast)")
    # a runtime parameter: the plain straight line, differentiated by autograd
    g0 = package.manifest.param_defaults[0]
    g = torch.tensor(g0, dtype=torch.float64, requires_grad=True)
    out = t.forward_dynamics(t64(q), t64(qd), t64(tau), g=g)
    assert "_forward_dynamics_function" not in type(out.grad_fn).__name__
    dg = torch.stack([torch.autograd.grad(out[i], g, retain_graph=True)[0] for i in range(n)])
    close(dg, central(lambda x: package.c.forward_dynamics(q, qd, tau, g=float(x[0])),
                      np.array([g0]))[..., 0], 1e-8, "dqdd/dg")


def test_gradcheck_through_the_autograd_functions(rng, panda):
    """The Functions' backward (gradcheck) and its own derivative (gradgradcheck: the
    backward's derivatives calls are differentiable)."""
    t, _ = panda
    x = [t64(rng.uniform(-1.5, 1.5, 7)).requires_grad_() for _ in range(3)]
    assert torch.autograd.gradcheck(t.forward_dynamics, x)
    assert torch.autograd.gradgradcheck(t.inverse_dynamics, x)


def test_planar2_differentiates_its_own_program(rng, planar2):
    """Without generated derivatives, autograd of the straight line (no Function)."""
    t = planar2.torch
    assert not hasattr(t, "_forward_dynamics_function")
    q, qd, tau = (rng.uniform(-1.5, 1.5, 2) for _ in range(3))
    ours = torch.autograd.functional.jacobian(lambda x: t.forward_dynamics(x, t64(qd),
                                                                           t64(tau)), t64(q))
    close(ours, central(lambda x: planar2.c.forward_dynamics(x, qd, tau), q), 1e-8, "dqdd/dq")


def test_importing_the_package_does_not_import_torch(root):
    import subprocess
    import sys
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import planar2; "
            "assert 'torch' not in sys.modules; planar2.PACKAGE.torch; "
            "assert 'torch' in sys.modules; "
            "assert planar2.torch is planar2.PACKAGE.torch; "   # the view on the module too
            "assert planar2.numpy is planar2.PACKAGE.numpy")
    subprocess.run([sys.executable, "-c", code, str(root)], check=True)


def test_torch_compile_on_a_small_function(rng, planar2):
    """torch.compile (Inductor; seconds on 2 cores) of planar2's mass matrix equals eager."""
    t = planar2.torch
    q = t64(rng.uniform(-1.5, 1.5, (*BATCH, 2)))
    compiled = torch.compile(t.mass_matrix)
    close(compiled(q), t.mass_matrix(q).numpy(), FLOAT64, "compiled")
    close(compiled(q), planar2.c.mass_matrix(q.numpy()), FLOAT64, "compiled against the C")
