"""The pieces of a large C function (codegen/emit/backends/c/chunks.py) compute what the
whole function computes.

planar2_friction has every statement form the chunker must keep whole: the staged tanh
of its friction, the ``kg_sincos_n`` batch, the solve epilogue of ``forward_dynamics`` and
the derivatives' several outputs. Generated with every function (scalar and SIMD) cut
into pieces of a few operations, each function equals the checked-in package's (whole
functions) on random inputs, called through ctypes.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess

import numpy as np
import pytest
from generation import GENERATED, generate_into

from codegen.emit.backends.c import chunks
from sim.loader import read_manifest

ROBOT = "planar2_friction"
LANES = 4   # the SIMD variants built with KG_SIMD_W = 4 (AVX2 and AVX-512 hosts have it)


def _library(folder, out, simd: bool):
    cc = shutil.which("cc") or shutil.which("gcc")
    man = read_manifest(folder)
    sources = [folder / s for s in man.c_sources]
    if simd:
        sources += [folder / f"{ROBOT}_simd_{k}.c" for k in range(3)]
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-O1",
                    "-march=native", f"-DKG_SIMD_W={LANES}", "-shared", "-fPIC",
                    *map(str, sources), "-o", str(out), "-lm"], check=True)
    return ctypes.CDLL(str(out)), man


def _aligned(shape, rng=None) -> np.ndarray:
    """A C-contiguous float64 array on a 64-byte boundary (kg_vd loads are aligned), NaN
    or uniform in [-1.5, 1.5)."""
    size = int(np.prod(shape))
    raw = np.empty(size + 8)
    start = (-raw.ctypes.data % 64) // 8
    out = raw[start:start + size].reshape(shape)
    out[...] = np.nan if rng is None else rng.uniform(-1.5, 1.5, shape)
    return out


def _call(lib, symbol, arrays):
    pointers = [a.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for a in arrays]
    getattr(lib, symbol)(*pointers)


@pytest.mark.skipif(not (shutil.which("cc") or shutil.which("gcc")), reason="no C compiler")
def test_every_function_in_tiny_pieces_equals_the_whole_function(tmp_path, monkeypatch):
    monkeypatch.setattr(chunks, "SPLIT_OPERATIONS", 0)
    monkeypatch.setattr(chunks, "CHUNK_OPERATIONS", 4)
    generate_into(tmp_path, ROBOT, backends=())
    folder = tmp_path / ROBOT
    text = "".join((folder / s).read_text() for s in read_manifest(folder).c_sources)
    simd_text = (folder / f"{ROBOT}_simd.h").read_text()
    pieces, whole = _library(folder, tmp_path / "pieces.so", simd=True)
    reference, _ = _library(GENERATED / ROBOT, tmp_path / "whole.so", simd=True)
    rng = np.random.default_rng(7)
    checked = 0
    for f in whole.functions:
        assert f"{f.c_name} in " in text, f"{f.name} was not cut"
        inputs = [rng.uniform(-1.5, 1.5, a.size) for a in f.inputs]
        outputs = [[np.full(o.size, np.nan) for o in f.outputs] for _ in range(2)]
        _call(pieces, f.c_name, [*inputs, *outputs[0]])
        _call(reference, f.c_name, [*inputs, *outputs[1]])
        for got, want in zip(*outputs, strict=True):
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12, err_msg=f.name)
        checked += 1
        if f.more_outputs or f"{f.c_name}_simd in " not in simd_text:
            continue
        lanes = [_aligned((a.size, LANES), rng) for a in f.inputs]
        vectors = [_aligned((f.output.size, LANES)) for _ in range(2)]
        _call(pieces, f"{f.c_name}_simd", [*lanes, vectors[0]])
        _call(reference, f"{f.c_name}_simd", [*lanes, vectors[1]])
        np.testing.assert_allclose(*vectors, rtol=1e-12, atol=1e-12, err_msg=f"{f.name} SIMD")
    assert checked == len(whole.functions) > 10
    assert "kg_planar2_friction_mass_matrix_simd_1" in simd_text
