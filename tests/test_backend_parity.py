"""The compiled C and the generated numpy module accept and reject the same inputs.

Every bad input below goes through both backends of planar2: the same exception type,
and the same message (argument errors of the call itself, which Python and the C
dispatcher word differently, must at least both name the argument). Every accepted
input gives the same numbers on both.
"""

from __future__ import annotations

import importlib

import numpy as np
import pytest

Q = np.array([0.3, -0.4])


class ArrayFails:
    """An array-like whose conversion fails with ``error``."""

    def __init__(self, error: BaseException):
        self.error = error

    def __array__(self, dtype=None, copy=None):
        raise self.error


def overlapping():
    buffer = np.zeros(6)
    return buffer[2:4], buffer[:4].reshape(2, 2)


def read_only():
    out = np.zeros((2, 2))
    out.flags.writeable = False
    return out


#: (id, function, args, kwargs); every call must raise, identically on both backends.
BAD = [
    ("complex-array", "mass_matrix", (np.zeros(2, complex),), {}),
    ("complex-list", "mass_matrix", ([1 + 0j, 2.0],), {}),
    ("complex-scalar-numpy", "mass_matrix", (np.complex128(1),), {}),
    ("object-array", "mass_matrix", (np.array([1.0, 2.0], dtype=object),), {}),
    ("string-array", "mass_matrix", (np.array(["1", "2"]),), {}),
    ("string-list", "mass_matrix", (["1", "2"],), {}),
    ("mixed-list", "mass_matrix", ([1.0, "2"],), {}),
    ("string", "mass_matrix", ("ab",), {}),
    ("none", "mass_matrix", (None,), {}),
    ("longdouble", "mass_matrix", (np.zeros(2, np.longdouble),), {}),
    ("ragged", "mass_matrix", ([[1.0, 2.0], [3.0]],), {}),
    ("wrong-size", "mass_matrix", (np.zeros(3),), {}),
    ("scalar", "mass_matrix", (np.zeros(()),), {}),
    ("array-raises", "mass_matrix", (ArrayFails(RuntimeError("no array")),), {}),
    ("out-of-memory", "mass_matrix", (ArrayFails(MemoryError("cannot allocate")),), {}),
    ("param-complex", "mass_matrix", (Q,), {"m1": 1 + 2j}),
    ("param-complex-numpy", "mass_matrix", (Q,), {"m1": np.complex128(1)}),
    ("param-string", "mass_matrix", (Q,), {"m1": "1.0"}),
    ("param-none", "mass_matrix", (Q,), {"m1": None}),
    ("param-list", "mass_matrix", (Q,), {"m1": [1.0]}),
    ("param-array-1d", "mass_matrix", (Q,), {"m1": np.array([1.0])}),
    ("param-object", "mass_matrix", (Q,), {"m1": object()}),
    ("param-longdouble", "mass_matrix", (Q,), {"m1": np.longdouble(1)}),
    ("param-huge-int", "mass_matrix", (Q,), {"m1": 10**400}),
    ("p-complex", "mass_matrix", (Q,), {"p": np.zeros(9, complex)}),
    ("p-wrong-size", "mass_matrix", (Q,), {"p": np.zeros(8)}),
    ("p-and-named", "mass_matrix", (Q,), {"p": np.ones(9), "m1": 1.0}),
    ("p-and-named-default", "mass_matrix", (Q,), {"p": np.ones(9), "m1": 60.0}),
    ("batch-mismatch", "coriolis_matrix", (np.zeros((3, 2)), np.zeros((4, 2))), {}),
    ("no-broadcast-1", "coriolis_matrix", (np.zeros((1, 2)), np.zeros((4, 2))), {}),
    ("no-broadcast-rank", "coriolis_matrix", (np.zeros((3, 1, 2)), np.zeros((3, 2))), {}),
    ("batch-p", "mass_matrix", (np.zeros((3, 2)),), {"p": np.ones((4, 9))}),
    ("out-list", "mass_matrix", (Q,), {"out": [[0.0, 0.0], [0.0, 0.0]]}),
    ("out-float32", "mass_matrix", (Q,), {"out": np.zeros((2, 2), np.float32)}),
    ("out-shape", "mass_matrix", (Q,), {"out": np.zeros((3, 3))}),
    ("out-batch-shape", "mass_matrix", (np.zeros((4, 2)),), {"out": np.zeros((2, 2))}),
    ("out-fortran", "mass_matrix", (np.zeros((2, 2)),), {"out": np.zeros((2, 2, 2), order="F")}),
    ("out-read-only", "mass_matrix", (Q,), {"out": read_only()}),
    ("threads-zero", "mass_matrix", (Q,), {"threads": 0}),
    ("threads-negative", "gravity", (Q,), {"threads": -3}),
    ("threads-float", "mass_matrix", (Q,), {"threads": 2.0}),
    ("threads-bool", "mass_matrix", (Q,), {"threads": True}),
    ("threads-numpy-int", "mass_matrix", (Q,), {"threads": np.int64(2)}),
    ("threads-string", "coriolis_matrix", (Q, Q), {"threads": "2"}),
]

#: Errors of the call itself: same type, both messages name ``name``.
SIGNATURE = [
    ("too-many-positional", "mass_matrix", (Q, Q), {}, "mass_matrix"),
    ("missing", "coriolis_matrix", (Q,), {}, "qd"),
    ("unknown-keyword", "mass_matrix", (Q,), {"bogus": 1.0}, "bogus"),
    ("twice", "mass_matrix", (Q,), {"q": Q}, "q"),
    ("parameter-on-function-without", "fntsm_torque", (Q,) * 5 + (np.zeros(13),), {"mass": 1.0},
     "mass"),
]

#: Accepted on both, with the same numbers.
GOOD = [
    ("int-list", "mass_matrix", ([0, 1],), {}),
    ("bool-array", "mass_matrix", (np.array([True, False]),), {}),
    ("uint64", "mass_matrix", (np.array([1, 2], np.uint64),), {}),
    ("big-endian", "mass_matrix", (np.array([0.3, -0.4], ">f8"),), {}),
    ("float32", "mass_matrix", (np.array([0.3, -0.4], np.float32),), {}),
    ("strided", "mass_matrix", (np.linspace(0, 1, 8).reshape(4, 2)[::2],), {}),
    ("shared-and-batched", "coriolis_matrix", (Q, np.ones((5, 2))), {}),
    ("batch-2d", "coriolis_matrix", (np.ones((2, 3, 2)), np.ones((2, 3, 2))), {}),
    ("empty-batch", "mass_matrix", (np.zeros((0, 2)),), {}),
    ("param-int", "mass_matrix", (Q,), {"m1": 3}),
    ("param-bool", "mass_matrix", (Q,), {"m1": True}),
    ("param-numpy-float32", "mass_matrix", (Q,), {"m1": np.float32(2.5)}),
    ("param-numpy-int", "mass_matrix", (Q,), {"m2": np.int64(7)}),
    ("param-0d-array", "mass_matrix", (Q,), {"l1": np.array(0.7)}),
    ("p-batched", "mass_matrix", (Q,), {"p": np.ones((3, 9))}),
    ("p-none", "mass_matrix", (Q,), {"p": None}),
    ("out-given", "mass_matrix", (Q,), {"out": np.zeros((2, 2))}),
    ("threads-one", "mass_matrix", (Q,), {"threads": 1}),
    ("threads-batch", "coriolis_matrix", (np.ones((7, 2)), Q), {"threads": 2}),
    ("threads-beyond-cores", "gravity", (np.ones((3, 2)),), {"threads": 10**6}),
    ("threads-none", "mass_matrix", (Q,), {"threads": None}),
]


@pytest.fixture(scope="module")
def backends():
    package = importlib.import_module("generated.planar2")
    if package.BACKEND != "c":
        pytest.skip("no C compiler: only the numpy backend is available")
    return {"c": package, "numpy": package.PACKAGE.numpy}


def outcome(module, function, args, kwargs):
    try:
        return getattr(module, function)(*args, **kwargs), None
    except BaseException as exc:
        return None, exc


@pytest.mark.parametrize("case", BAD, ids=[c[0] for c in BAD])
def test_bad_input_is_rejected_alike(backends, case):
    _, function, args, kwargs = case
    (c_value, c_error), (np_value, np_error) = (outcome(m, function, args, kwargs)
                                                for m in backends.values())
    assert c_error is not None, f"C accepted it: {c_value}"
    assert np_error is not None, f"numpy accepted it: {np_value}"
    assert type(c_error) is type(np_error), (c_error, np_error)
    assert str(c_error) == str(np_error)
    if isinstance(c_error, MemoryError):
        assert "cannot allocate" in str(c_error)
    else:
        assert str(c_error).startswith(f"{function}: ")


@pytest.mark.parametrize("case", SIGNATURE, ids=[c[0] for c in SIGNATURE])
def test_bad_call_is_rejected_alike(backends, case):
    _, function, args, kwargs, name = case
    errors = [outcome(m, function, args, kwargs)[1] for m in backends.values()]
    assert all(isinstance(e, TypeError) for e in errors), errors
    assert all(name in str(e) for e in errors), errors


@pytest.mark.parametrize("case", GOOD, ids=[c[0] for c in GOOD])
def test_good_input_is_accepted_alike(backends, case):
    _, function, args, kwargs = case
    results = []
    for module in backends.values():
        fresh = {k: (np.zeros_like(v) if k == "out" else v) for k, v in kwargs.items()}
        value, error = outcome(module, function, args, fresh)
        assert error is None, f"{module.__name__}: {error!r}"
        if "out" in fresh:
            assert value is fresh["out"]
        results.append(value)
    assert results[0].shape == results[1].shape
    np.testing.assert_allclose(results[0], results[1], rtol=1e-13, atol=1e-13)


def test_out_sharing_memory_with_an_input_is_rejected_alike(backends):
    messages = set()
    for module in backends.values():
        q, out = overlapping()
        with pytest.raises(ValueError, match="out must not share memory with input q") as info:
            module.mass_matrix(q, out=out)
        messages.add(str(info.value))
    assert len(messages) == 1
