"""templates/runtime/kg_solve.h (the Solve epilogue's C kernel) against numpy.linalg.solve.

X_t = scale · (L D Lᵀ)⁻¹ B_t for several n (1, 3, 7, 8, 9, 17), column counts m below,
at and above a vector (1, 5, 7, 9) and one or three targets, compiled strict C99 with the
vector lanes of the build machine, 4 and 2 lanes, and the scalar fallback (KG_SIMD=0);
the header also compiles as C++11. Padding lanes are filled with 1000: the
targets must not see them and nothing outside the targets may be written.

The tree's kernel ``kg_ltdl_solve``, X_t = scale · (Lᵀ D L)⁻¹ B_t with L's entries at
the ancestors only (the others NaN: not read) and the targets side by side in B, on a
depth-first tree (solo12's parent array, its subtrees' ends given: the left-looking
sweep), a small one, and one whose subtrees are not contiguous (no ends: the
right-looking sweep), in every variant.

The row program's kernel ``kg_rows_solve`` (a KKT system's): random operations on the
rows of B, runs of one row among them, with outputs below the targets (rows from
``split`` on), against the same operations in numpy, in every variant.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess

import numpy as np
import pytest

from codegen.emit.backends.c.printer import subtree_ends
from codegen.templating import RUNTIME_FOLDER

CASES = [(1, 1, 1), (3, 3, 3), (7, 7, 3), (7, 5, 1), (8, 8, 2), (9, 9, 3), (9, 1, 2),
         (17, 17, 1)]
VARIANTS = {"native": [], "w4": ["-DKG_SIMD_W=4"], "w2": ["-DKG_SIMD_W=2"],
            "scalar": ["-DKG_SIMD=0"]}
#: The narrower widths on the smaller cases only (their full unrolling compiles slowly).
NARROW = {(1, 1, 1), (3, 3, 3), (7, 7, 3), (7, 5, 1), (9, 1, 2)}
PAD = 8
#: (name, parent array, subtree ends or None, m, targets)
TREES = [("solo12", [-1, 0, 1, 2, 3, 4, 5, 6, 7, 5, 9, 10, 5, 12, 13, 5, 15, 16],
          [18, 18, 18, 18, 18, 18, 9, 9, 9, 12, 12, 12, 15, 15, 15, 18, 18, 18], 18, 3),
         ("fork", [-1, 0, 0, 2], [4, 2, 4, 4], 5, 1),
         ("scattered", [-1, -1, 0, 1, 2, 0], None, 9, 2)]
#: (name, rows, split, m, targets, operations)
PROGRAMS = [("kkt", 30, 18, 18, 3, 400), ("small", 5, 3, 3, 2, 17), ("one", 4, 4, 9, 1, 9)]


def _program(rows: int, count: int, seed: int) -> tuple[list[int], list[int], list[float]]:
    """Random operations, in runs of one row (the kernel's registers), a scaling among
    them."""
    rng = np.random.default_rng(seed)
    dst, src, f = [], [], []
    while len(dst) < count:
        row = int(rng.integers(rows))
        for _ in range(int(rng.integers(1, 6))):
            scale = rng.uniform() < 0.2
            other = int(rng.integers(rows - 1))
            dst.append(row)
            src.append(-1 if scale else other + (other >= row))
            f.append(float(rng.uniform(0.5, 1.5) if scale else rng.uniform(-0.3, 0.3)))
    return dst[:count], src[:count], f[:count]


def _ld(m: int, targets: int) -> int:
    return -(-m // PAD) * PAD * targets


def _packed(m: int, targets: int) -> int:
    """A tree's row stride: the targets side by side, then the padding."""
    return -(-m * targets // PAD) * PAD


def _cases(variant: str) -> list[tuple[int, int, int]]:
    return [c for c in CASES if variant in ("native", "scalar") or c in NARROW]


def _source(cases=CASES) -> str:
    size = max([n * _ld(m, t) for n, m, t in cases]
               + [len(p) * _packed(m, t) for _, p, _, m, t in TREES]
               + [r * _packed(m, t) for _, r, _, m, t, _ in PROGRAMS])
    lines = [f"#define KG_SOLVE_MAX {size}", '#include "kg_solve.h"']
    for n, m, t in cases:
        outs = ", ".join(f"o[{k}]" for k in range(t))
        lines.append(
            f"void solve_{n}_{m}_{t}(const double *l, const double *d, double *b, "
            f"double *const *o) {{ double *const out[{t}] = {{{outs}}}; "
            f"kg_ldlt_solve({n}, {m}, {_ld(m, t)}, -1.0, l, d, b, out); }}")
    for name, parents, ends, m, t in TREES:
        n = len(parents)
        outs = ", ".join(f"o[{k}]" for k in range(t))
        arrays = f"static const int parent[{n}] = {{{', '.join(map(str, parents))}}};"
        if ends is not None:
            arrays += f" static const int end[{n}] = {{{', '.join(map(str, ends))}}};"
        lines.append(
            f"void tree_{name}(const double *l, const double *d, double *b, "
            f"double *const *o) {{ double *const out[{t}] = {{{outs}}}; {arrays} "
            f"kg_ltdl_solve({n}, {m}, {_packed(m, t)}, -1.0, {t}, parent, "
            f"{'end' if ends is not None else 'NULL'}, l, d, b, out); }}")
    for name, rows, split, m, t, count in PROGRAMS:
        dst, src, _ = _program(rows, count, rows)
        outs = ", ".join(f"o[{k}]" for k in range(2 * t))
        arrays = (f"static const int dst[{count}] = {{{', '.join(map(str, dst))}}}; "
                  f"static const int src[{count}] = {{{', '.join(map(str, src))}}};")
        lines.append(
            f"void rows_{name}(const double *f, double *b, double *const *o) {{ "
            f"double *const out[{2 * t}] = {{{outs}}}; {arrays} "
            f"kg_rows_solve({rows}, {split}, {m}, {_packed(m, t)}, -1.0, {t}, {count}, dst, "
            f"src, f, b, out); }}")
    lines.append("void row8(double *p, const double *a) { KG_SOLVE_ROW8(p, a[0], a[1], a[2], "
                 "a[3], a[4], a[5], a[6], a[7]); }")
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def compiler():
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    return cc


@pytest.fixture(scope="module", params=list(VARIANTS))
def library(request, compiler, tmp_path_factory):
    folder = tmp_path_factory.mktemp(f"kg_solve_{request.param}")
    (folder / "solve.c").write_text(_source(_cases(request.param)), encoding="utf-8")
    lib = folder / "solve.so"
    subprocess.run([compiler, "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-O2",
                    "-march=native", "-fPIC", "-shared", *VARIANTS[request.param],
                    f"-I{RUNTIME_FOLDER}", str(folder / "solve.c"), "-o", str(lib)],
                   check=True, capture_output=True)
    return request.param, ctypes.CDLL(str(lib))


def _pointer(a: np.ndarray):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


@pytest.mark.parametrize(("n", "m", "t"), CASES)
def test_solve_matches_numpy(library, n, m, t):
    variant, library = library
    if (n, m, t) not in _cases(variant):
        pytest.skip(f"{variant}: not compiled")
    rng = np.random.default_rng(n * 100 + m * 10 + t)
    lower = np.tril(rng.uniform(-1, 1, (n, n)), -1)
    l_arg = lower.copy()
    l_arg[np.triu_indices(n)] = np.nan   # not read
    d = rng.uniform(0.5, 2.0, n)
    rhs = [rng.uniform(-1, 1, (n, m)) for _ in range(t)]
    span = _ld(m, 1)
    b = np.full((n, span * t), 1e3)   # the padding: finite, not zero
    for k, r in enumerate(rhs):
        b[:, k * span:k * span + m] = r
    outs = [np.full(n * m + 4, 7.0) for _ in range(t)]   # 4 guard values after each
    pointers = (ctypes.POINTER(ctypes.c_double) * t)(*(_pointer(o) for o in outs))
    getattr(library, f"solve_{n}_{m}_{t}")(_pointer(l_arg), _pointer(1 / d), _pointer(b),
                                           pointers)
    unit = lower + np.eye(n)
    mass = unit @ np.diag(d) @ unit.T
    for r, o in zip(rhs, outs, strict=True):
        np.testing.assert_allclose(o[:n * m].reshape(n, m), -np.linalg.solve(mass, r),
                                   rtol=1e-11, atol=1e-11 * np.abs(r).max())
        assert (o[n * m:] == 7.0).all(), "written past a target"


def _ancestors(parents: list[int], i: int) -> list[int]:
    out, j = [], parents[i]
    while j >= 0:
        out.append(j)
        j = parents[j]
    return out


@pytest.mark.parametrize("tree", TREES, ids=[t[0] for t in TREES])
def test_tree_solve_matches_numpy(library, tree):
    _, library = library
    name, parents, ends, m, t = tree
    n = len(parents)
    assert subtree_ends(parents) == ends
    rng = np.random.default_rng(n + m)
    unit = np.eye(n)
    l_arg = np.full((n, n), np.nan)   # read at the ancestors only
    for i in range(n):
        for j in _ancestors(parents, i):
            unit[i, j] = l_arg[i, j] = rng.uniform(-1, 1)
    d = rng.uniform(0.5, 2.0, n)
    rhs = [rng.uniform(-1, 1, (n, m)) for _ in range(t)]
    b = np.full((n, _packed(m, t)), 1e3)
    for k, r in enumerate(rhs):
        b[:, k * m:(k + 1) * m] = r
    outs = [np.full(n * m + 4, 7.0) for _ in range(t)]
    pointers = (ctypes.POINTER(ctypes.c_double) * t)(*(_pointer(o) for o in outs))
    getattr(library, f"tree_{name}")(_pointer(l_arg), _pointer(1 / d), _pointer(b), pointers)
    mass = unit.T @ np.diag(d) @ unit
    for r, o in zip(rhs, outs, strict=True):
        np.testing.assert_allclose(o[:n * m].reshape(n, m), -np.linalg.solve(mass, r),
                                   rtol=1e-11, atol=1e-11 * np.abs(r).max())
        assert (o[n * m:] == 7.0).all(), "written past a target"


@pytest.mark.parametrize("case", PROGRAMS, ids=[p[0] for p in PROGRAMS])
def test_row_program_matches_numpy(library, case):
    _, library = library
    name, rows, split, m, t, count = case
    dst, src, f = _program(rows, count, rows)
    rng = np.random.default_rng(count)
    rhs = rng.uniform(-1, 1, (rows, m * t))
    b = np.full((rows, _packed(m, t)), 1e3)
    b[:, :m * t] = rhs
    expected = rhs.copy()
    for i, k, factor in zip(dst, src, f, strict=True):
        expected[i] = expected[i] * factor if k < 0 else expected[i] - factor * expected[k]
    heights = [split] * t + [rows - split] * t
    outs = [np.full(h * m + 4, 7.0) for h in heights]
    pointers = (ctypes.POINTER(ctypes.c_double) * (2 * t))(*(_pointer(o) for o in outs))
    getattr(library, f"rows_{name}")(_pointer(np.array(f)), _pointer(b), pointers)
    for k, (o, h) in enumerate(zip(outs, heights, strict=True)):
        top = k < t
        part = expected[:split] if top else expected[split:]
        want = -part[:, (k % t) * m:(k % t + 1) * m]
        np.testing.assert_allclose(o[:h * m].reshape(h, m), want, rtol=1e-12, atol=1e-12)
        assert (o[h * m:] == 7.0).all(), "written past an output"


def test_row8_writes_eight_entries(library):
    _, library = library
    values = np.arange(1.0, 9.0)
    p = np.zeros(10)
    library.row8(_pointer(p[1:]), _pointer(values))
    assert p.tolist() == [0.0, *values, 0.0]


def test_header_compiles_as_cpp(tmp_path):
    cxx = shutil.which("c++") or shutil.which("g++")
    if cxx is None:
        pytest.skip("no C++ compiler")
    (tmp_path / "solve.cpp").write_text(_source(), encoding="utf-8")
    for flags in ([], ["-DKG_SIMD=0"]):
        subprocess.run([cxx, "-std=c++11", "-Wall", "-Wextra", "-Werror", "-march=native",
                        "-fsyntax-only", *flags, f"-I{RUNTIME_FOLDER}",
                        str(tmp_path / "solve.cpp")], check=True, capture_output=True)
