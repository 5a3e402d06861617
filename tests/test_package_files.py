"""A generated package is self-contained and usable without Python.

- Every generated header compiles as C99 and as C++11, 14, 17 and 20 (strict warnings).
- A C and a C++ program built with CMake (``add_subdirectory`` of the package) give
  M and tau equal to the package's Python functions, for planar2 and panda.
- A copy of the package, moved away from the project, imports in a fresh process with
  the compiled C backend while Jinja and the template module cannot be imported.
- The plain ``kg_extension.h`` builds an extension on its own (no template).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from conftest import SHIPPED
from generation import GENERATED, REPO

from sim import toolchain

STANDARDS = [("gcc", "-std=c99"), *(("g++", f"-std=c++{v}") for v in (11, 14, 17, 20))]
STRICT = ["-Wall", "-Wextra", "-pedantic", "-Werror"]


def tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:
        pytest.skip(f"{name} not installed")
    return path


def headers(name: str) -> list[str]:
    return [f"{name}.h", f"{name}_casadi.h", f"{name}_casadi_adapter.h"]


@pytest.mark.parametrize("compiler, std", STANDARDS, ids=[s for _, s in STANDARDS])
@pytest.mark.parametrize("name", SHIPPED)
def test_headers_compile_as_c_and_cpp(name, compiler, std, tmp_path):
    suffix = ".c" if compiler == "gcc" else ".cpp"
    unit = tmp_path / f"unit{suffix}"
    unit.write_text("".join(f'#include "{h}"\n' for h in headers(name)) +
                    f"int main(void) {{ return {name.upper()}_DOF > 0 ? 0 : 1; }}\n")
    result = subprocess.run([tool(compiler), std, *STRICT, f"-I{GENERATED / name}", "-c",
                             str(unit), "-o", str(tmp_path / "unit.o")],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


PROGRAM = """\
#include <stdio.h>
#include "{name}.h"

int main(void)
{{
    const double q[{n}] = {{ {q} }};
    const double qd[{n}] = {{ {qd} }};
    const double qdd[{n}] = {{ {qdd} }};
    const double p[{np_}] = {{ {p} }};
    double M[{n} * {n}], tau[{n}];
    int i;
    {name}_mass_matrix(q, {pa}M);
    {name}_inverse_dynamics(q, qd, qdd, {pa}tau);
    for (i = 0; i < {n} * {n}; ++i) printf("%.17g\\n", M[i]);
    for (i = 0; i < {n}; ++i) printf("%.17g\\n", tau[i]);
    return 0;
}}
"""


def literal(values) -> str:
    return ", ".join(repr(float(v)) for v in values) or "0.0"


@pytest.mark.parametrize("name", ["planar2", "panda"])
def test_cmake_c_and_cpp_programs_match_python(name, tmp_path):
    cmake = tool("cmake")
    tool("gcc"), tool("g++")
    package = __import__(f"generated.{name}", fromlist=["DOF"])
    n = package.DOF
    manifest = package.PACKAGE.manifest
    rng = np.random.default_rng(11)
    q, qd, qdd = (rng.uniform(-1.5, 1.5, n) for _ in range(3))
    p = np.array(manifest.param_defaults)
    source = PROGRAM.format(name=name, n=n, np_=max(len(p), 1), q=literal(q), qd=literal(qd),
                            qdd=literal(qdd), p=literal(p), pa="p, " if len(p) else "")
    project = tmp_path / "project"
    project.mkdir()
    (project / "main.c").write_text(source)
    (project / "main.cpp").write_text(source.replace("<stdio.h>", "<cstdio>"))
    (project / "CMakeLists.txt").write_text(textwrap.dedent(f"""\
        cmake_minimum_required(VERSION 3.10)
        project(uses_{name} LANGUAGES C CXX)
        set(CMAKE_CXX_STANDARD 17)
        add_subdirectory("{GENERATED / name}" {name})
        add_executable(from_c main.c)
        target_link_libraries(from_c PRIVATE {name})
        add_executable(from_cpp main.cpp)
        target_link_libraries(from_cpp PRIVATE {name})
        """))
    work = tmp_path / "build"
    for cmd in ([cmake, "-S", str(project), "-B", str(work), "-DCMAKE_BUILD_TYPE=Release"],
                [cmake, "--build", str(work)]):
        result = subprocess.run(cmd, capture_output=True, text=True)
        assert result.returncode == 0, result.stdout + result.stderr
    expected_m = package.mass_matrix(q)
    expected_tau = package.inverse_dynamics(q, qd, qdd)
    for program in ("from_c", "from_cpp"):
        out = subprocess.run([str(work / program)], capture_output=True, text=True, check=True)
        values = np.array([float(v) for v in out.stdout.split()])
        np.testing.assert_allclose(values[:n * n].reshape(n, n), expected_m, rtol=1e-12,
                                   atol=1e-12, err_msg=f"{program} M")
        np.testing.assert_allclose(values[n * n:], expected_tau, rtol=1e-12, atol=1e-12,
                                   err_msg=f"{program} tau")


BLOCKED_IMPORT = """
import sys
sys.modules["jinja2"] = None            # importing it raises ImportError
sys.modules["codegen.templating"] = None
sys.path.insert(0, sys.argv[1])
import warnings
warnings.simplefilter("error")
import numpy as np
import planar2
assert planar2.BACKEND == "c", planar2.BACKEND
np.testing.assert_allclose(planar2.mass_matrix(np.array([0.3, -0.2])), np.array(eval(sys.argv[2])))
assert "sympy" not in sys.modules and "jinja2" not in [m for m in sys.modules if sys.modules[m]]
print("ok")
"""


def test_moved_package_imports_without_jinja_or_templates(tmp_path):
    from generated import planar2

    copy = tmp_path / "elsewhere" / "planar2"
    shutil.copytree(GENERATED / "planar2", copy, ignore=shutil.ignore_patterns("__pycache__"))
    expected = planar2.mass_matrix(np.array([0.3, -0.2])).tolist()
    result = subprocess.run([sys.executable, "-c", BLOCKED_IMPORT, str(copy.parent),
                             repr(expected)], capture_output=True, text=True, cwd=tmp_path,
                            env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin",
                                 toolchain.CACHE_ENV: str(tmp_path / "cache")})
    assert result.returncode == 0 and result.stdout.strip() == "ok", result.stderr


HANDWRITTEN = """
#define KG_MAX_IN 1
#define KG_N_PARAMS 1
#include "kg_extension.h"

static void twice(const double *x, double *out) { out[0] = 2.0 * x[0]; out[1] = 2.0 * x[1]; }

static const char *const names[] = {"x", NULL};
static const npy_intp sizes[] = {2, 0};
static const npy_intp oshape[] = {2, 0};
static const kg_func kg_desc_twice = {"twice", 1, 1, names, sizes, 1, oshape, 2, -1, NULL, 0,
                                      NULL, "x, out"};
KG_FUNCTION(twice, twice, 1, x[0], o)

static PyMethodDef methods[] = {
    {"twice", (PyCFunction)(void (*)(void))kg_py_twice, METH_FASTCALL | METH_KEYWORDS, NULL},
    {NULL, NULL, 0, NULL}};
static int exec_module(PyObject *m) { return kg_exec_module(m, 0, NULL, NULL); }
static PyModuleDef_Slot slots[] = {{Py_mod_exec, (void *)exec_module}, {0, NULL}};
static struct PyModuleDef def = {PyModuleDef_HEAD_INIT, "_handwritten", NULL, 0, methods, slots,
                                 NULL, NULL, NULL};
PyMODINIT_FUNC PyInit__handwritten(void) { return PyModuleDef_Init(&def); }
"""


def test_plain_extension_runtime_builds_on_its_own(tmp_path):
    try:
        toolchain.compiler_command()
    except toolchain.CompilerUnavailable as exc:
        pytest.skip(str(exc))
    shutil.copy(REPO / "templates" / "runtime" / "kg_extension.h", tmp_path)
    (tmp_path / "handwritten.c").write_text(HANDWRITTEN)
    module = toolchain.build_extension(tmp_path, "_handwritten", ["handwritten.c"],
                                   cache_dir=tmp_path / "cache",
                                   cflags=[*toolchain.OPT_FLAGS, *toolchain.STD_FLAGS, "-Werror"])
    np.testing.assert_array_equal(module.twice([[1.0, 2.0], [3.0, 4.0]]), [[2, 4], [6, 8]])
    with pytest.raises(TypeError, match=r"twice: x could not be converted.*'safe'"):
        module.twice(np.array([1j, 2]))
    with pytest.raises(ValueError, match=r"twice: x must have shape \(2,\)"):
        module.twice([1.0, 2.0, 3.0])
    assert module.PARAM_NAMES == () and module.GIL_RELEASE_THRESHOLD > 0
