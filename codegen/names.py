"""Names the generated code reserves, and the one place that says why a name clashes.

Every name of a robot description that reaches generated code (the robot's name, which
prefixes every C function and names the Python package; the parameters, which become
local variables of the C functions and keyword arguments of the Python ones; joint and
link names, which appear in comments and the manifest) is checked at load time with
:func:`clash`. A clash is one of:

- a keyword of C99/C11/C23, of C++ (the generated header is also compiled as C++), or of
  Python (hard and soft keywords);
- a Python builtin (the numpy module calls some; shadowing any of them is a trap);
- a name of the C library the generated C includes (``math.h`` functions, their ``f``
  and ``l`` variants, its macros such as ``NAN`` and ``INFINITY``; ``stdlib.h``,
  ``stdio.h``, ``string.h``, ``stddef.h``, ``stdint.h`` names);
- a name the generator uses (modules ``numpy``, ``np``, ``math``, ``casadi``, ``jax``,
  ``torch``; the prefixes ``kg_``, ``casadi_``, ``Py``, ``npy_``; the numpy module's
  globals);
- an argument of a generated function (``q``, ``qd``, ``qdd``, ``tau``, ``q_ref``, ...,
  ``gains``, ``p``, ``out``) or one of the per-joint symbols built from them
  (``q1``, ``qd2``, ``s_q3``, ``c_q3``, ``gain_k1``, ...; see :func:`joint_symbol_name`).

Names beginning with an underscore are never accepted (the generated code's temporaries
``_r12``, ``_t3`` live there), see :data:`IDENTIFIER`.
"""

from __future__ import annotations

import builtins
import keyword
import re
import sys

#: An identifier of every generated language: ASCII, a letter first, at most 64 characters.
IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,63}\Z")

C_KEYWORDS = frozenset("""
auto break case char const continue default do double else enum extern float for goto if
inline int long register restrict return short signed sizeof static struct switch typedef
union unsigned void volatile while
alignas alignof bool constexpr false nullptr static_assert thread_local true typeof
typeof_unqual complex imaginary noreturn
""".split())

CPP_KEYWORDS = frozenset("""
alignas alignof and and_eq asm auto bitand bitor bool break case catch char char8_t char16_t
char32_t class compl concept const consteval constexpr constinit const_cast continue co_await
co_return co_yield decltype default delete do double dynamic_cast else enum explicit export
extern false final float for friend goto if import inline int long module mutable namespace
new noexcept not not_eq nullptr operator or or_eq override private protected public register
reinterpret_cast requires return short signed sizeof static static_assert static_cast struct
switch template this thread_local throw true try typedef typeid typename union unsigned using
virtual void volatile wchar_t while xor xor_eq std
""".split())

PYTHON_KEYWORDS = frozenset(keyword.kwlist) | frozenset(keyword.softkwlist)

PYTHON_BUILTINS = frozenset(n for n in dir(builtins) if not n.startswith("_"))

_MATH_FUNCTIONS = """
acos asin atan atan2 cos sin tan acosh asinh atanh cosh sinh tanh exp exp2 expm1 frexp
ilogb ldexp log log10 log1p log2 logb modf scalbn scalbln cbrt fabs hypot pow sqrt erf erfc
lgamma tgamma ceil floor nearbyint rint lrint llrint round lround llround trunc fmod
remainder remquo copysign nan nextafter nexttoward fdim fmax fmin fma
""".split()
_C_LIBRARY_OTHERS = """
    HUGE_VAL HUGE_VALF HUGE_VALL INFINITY NAN FP_INFINITE FP_NAN FP_NORMAL FP_SUBNORMAL
    FP_ZERO FP_FAST_FMA FP_ILOGB0 FP_ILOGBNAN MATH_ERRNO MATH_ERREXCEPT math_errhandling
    fpclassify isfinite isinf isnan isnormal signbit isgreater isgreaterequal isless
    islessequal islessgreater isunordered float_t double_t
    M_E M_LOG2E M_LOG10E M_LN2 M_LN10 M_PI M_PI_2 M_PI_4 M_1_PI M_2_PI M_2_SQRTPI M_SQRT2
    M_SQRT1_2 sincos exp10 pow10
    abs labs llabs div ldiv lldiv atof atoi atol atoll strtod strtof strtold strtol strtoul
    strtoll strtoull rand srand malloc calloc realloc free abort exit atexit quick_exit
    getenv system bsearch qsort EXIT_SUCCESS EXIT_FAILURE RAND_MAX MB_CUR_MAX
    printf fprintf sprintf snprintf scanf fscanf sscanf puts fputs fgets putchar getchar
    fopen fclose fread fwrite fflush fseek ftell rewind remove rename perror tmpfile
    FILE EOF BUFSIZ stdin stdout stderr SEEK_SET SEEK_CUR SEEK_END
    memcpy memmove memset memcmp strlen strcmp strncmp strcpy strncpy strcat strchr strstr
    NULL size_t ptrdiff_t offsetof wchar_t max_align_t errno assert
    int8_t int16_t int32_t int64_t uint8_t uint16_t uint32_t uint64_t intptr_t uintptr_t
    """.split()
C_LIBRARY = frozenset((*_MATH_FUNCTIONS, *(f + "f" for f in _MATH_FUNCTIONS),
                       *(f + "l" for f in _MATH_FUNCTIONS), *_C_LIBRARY_OTHERS))

#: The reserved words of each language a backend writes (:attr:`Backend.languages
#: <codegen.emit.backends.protocol.Backend.languages>`); :func:`clash` rejects every one.
RESERVED = {"c": C_KEYWORDS | CPP_KEYWORDS | C_LIBRARY,
            "python": PYTHON_KEYWORDS | PYTHON_BUILTINS}

#: Modules and globals of the generated code and the generator.
GENERATOR_NAMES = frozenset("""
np numpy math casadi jax torch sympy sp ca DOF PARAMETERS DEFAULTS BACKEND PACKAGE FUNCTIONS batch
generated codegen sim
""".split())

#: Name prefixes of the generated code (its helpers, CasADi's, Python's and numpy's C API).
GENERATOR_PREFIXES = ("kg_", "KG_", "casadi_", "CASADI_", "Py", "PY_", "npy_", "NPY_")

#: Arguments of generated functions; each also names a per-joint symbol with an index.
JOINT_SYMBOL_PREFIXES = ("q", "qd", "qdd", "tau", "q_ref", "qd_ref", "qdd_ref", "s_q", "c_q",
                         "qd_r", "qdd_r", "v", "qa", "qb")
ARGUMENTS = frozenset((*JOINT_SYMBOL_PREFIXES, "gains", "p", "out", "x", "u", "dt", "t",
                       "state", "args", "self"))
#: Keywords of the runtime's calls: the C and numpy modules' ``threads`` and ``out``, the
#: parameter vector ``p``, :mod:`sim.rk4`'s ``package`` and ``params``; a runtime
#: parameter so named could not be passed.
CALL_KEYWORDS = frozenset(("threads", "out", "p", "package", "params"))
#: Top-level modules kanegen, its tools or a generated package import: a robot (package)
#: so named would shadow them.
IMPORTED_MODULES = frozenset("""
numpy scipy sympy mpmath symengine casadi jax torch jinja2 click rich pyarrow matplotlib pinocchio
cvxpy clarabel scs ray threadpoolctl hypothesis pytest adam urdf_parser_py codegen sim generated
""".split())
#: The expression language's words (:mod:`codegen.expressions`).
EXPRESSION_WORDS = frozenset(("pi", "sqrt", "sin", "cos"))

_NUMBERED = re.compile(
    rf"(?:{'|'.join(sorted(JOINT_SYMBOL_PREFIXES, key=len, reverse=True))}|gain_\w*)\d+\Z")


def joint_symbol_name(prefix: str, index: int) -> str:
    """The generated code's name of joint ``index``'s (0-based) symbol, e.g. ``q1``, ``s_q3``."""
    return f"{prefix}{index + 1}"


def clash(name: str) -> str | None:
    """Why ``name`` cannot be used in generated code, or None when it can.

    The reason is a phrase such as ``"a C library function and would clash in the
    generated C"``, to follow ``'name' is reserved: it is``.
    """
    if name in EXPRESSION_WORDS:
        return "a word of the expression language (pi, sqrt, sin, cos)"
    if name in C_KEYWORDS:
        return "a C keyword and would not compile"
    if name in CPP_KEYWORDS:
        return "a C++ keyword and the generated header would not compile as C++"
    if name in PYTHON_KEYWORDS:
        return "a Python keyword and the generated Python would not parse"
    if name in C_LIBRARY:
        return "a C library function or macro and would clash in the generated C"
    if name in ARGUMENTS or _NUMBERED.match(name) or name.startswith("gain_"):
        return "an argument or joint symbol of the generated functions and would shadow it"
    if name in CALL_KEYWORDS:
        return f"a keyword of the runtime's calls ({', '.join(sorted(CALL_KEYWORDS))}) " \
               "and could not be passed as a parameter"
    if name in GENERATOR_NAMES or name.startswith(GENERATOR_PREFIXES):
        return "a name the generated code uses (modules, globals, helper prefixes)"
    if name in PYTHON_BUILTINS:
        return "a Python builtin and would shadow it in the generated Python"
    return None


def module_clash(name: str) -> str | None:
    """Why a package named ``name`` (a robot's) would shadow a module on import, or None."""
    if name in sys.stdlib_module_names:
        return "a standard-library module, which the generated package would shadow"
    if name in IMPORTED_MODULES:
        return "a package kanegen imports, which the generated package would shadow"
    return None
