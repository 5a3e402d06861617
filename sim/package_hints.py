"""What a generated package adds at import beyond its functions: the RK4 compositions as
attributes, the hint for what it lacks, ``jacobian(q, frame)``, and a line while its
first import compiles.

- :func:`install_attributes` gives the module the backend views as attributes
  (``panda.numpy``, ``panda.casadi_functions``, ``panda.jax``: those of
  ``PACKAGE``), and a package that has the derivative
  functions the attributes ``linearize(q, qd, tau)``, ``rk4_step(x, u, dt)`` and
  ``rk4_step_jacobian(x, u, dt)`` (:mod:`sim.rk4` bound to the package: the compiled
  ones where the extension has them, ``dt`` a float), through the module's
  ``__getattr__`` (PEP 562), so ``from generated.panda import rk4_step`` works; a floating
  base's package also ``rk4_step_manifold(q, v, tau, dt)`` and
  ``rk4_step_manifold_jacobian(q, v, tau, dt)`` (its ``linearize`` is the manifold's). On a
  package without derivatives, asking for them or for ``*_derivatives`` raises an
  AttributeError naming ``kanegen generate ROBOT --derivatives``.
- :func:`build_with_notice` prints one line on stderr when the extension is actually
  compiled (a first import: seconds), nothing when the build cache has it.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from typing import Any

from codegen.manifest import Manifest

#: The derivative functions of ``kanegen generate --derivatives``.
DERIVATIVE_FUNCTIONS = ("inverse_dynamics_derivatives", "forward_dynamics_derivatives")
#: The :mod:`sim.rk4` compositions a package with derivatives has as attributes.
COMPOSITIONS = ("linearize", "rk4_step", "rk4_step_jacobian")
#: Those a floating base's package with derivatives has too (on the manifold).
MANIFOLD_COMPOSITIONS = ("rk4_step_manifold", "rk4_step_manifold_jacobian")


def has_derivatives(manifest: Manifest) -> bool:
    """Whether the package was generated with the derivative functions."""
    return set(DERIVATIVE_FUNCTIONS) <= set(manifest.function_names)


def missing_derivatives(module_name: str, robot: str, name: str) -> str:
    """The message for ``name``, which a package without derivatives lacks."""
    return (f"{module_name} has no {name}: it was generated without the derivative "
            f"functions; run `kanegen generate {robot} --derivatives` (or set "
            f"[codegen] derivatives = true in its description)")


def install_attributes(module_name: str, manifest: Manifest,
                       views: Callable[[str], Any] | None = None,
                       view_names: tuple[str, ...] = ()) -> None:
    """Give the package module ``module_name`` (being imported) its ``__getattr__``: the
    RK4 compositions (or the hint), and each backend view of ``view_names`` as an
    attribute (``panda.jax`` is ``panda.PACKAGE.jax``: ``views(name)``, loaded on first
    use)."""
    module = sys.modules.get(module_name)
    if module is None:   # loaded by path, not imported (no module to extend)
        return
    with_derivatives = has_derivatives(manifest)
    composed = COMPOSITIONS + (MANIFOLD_COMPOSITIONS if manifest.floating else ())

    def __getattr__(name: str) -> Any:
        if name in view_names and views is not None:
            return views(name)
        if name in composed and with_derivatives:
            from sim import rk4

            value = functools.partial(getattr(rk4, name), module)
            functools.update_wrapper(value, getattr(rk4, name))
            setattr(module, name, value)   # found directly from now on
            return value
        if name in composed or name in DERIVATIVE_FUNCTIONS:
            raise AttributeError(missing_derivatives(module_name, manifest.robot, name))
        raise AttributeError(f"module {module_name!r} has no attribute {name!r}")

    module.__getattr__ = __getattr__


#: The frames of the tool's Jacobians ``jacobian_<frame>``: :data:`codegen.kinematics.FRAMES`
#: (which imports SymPy; the runtime does not), equal by a test.
JACOBIAN_FRAMES = ("world", "local", "local_world_aligned")


def jacobian_selector(functions: dict[str, Any]) -> Callable[..., Any] | None:
    """``jacobian(q, frame="local_world_aligned", **kwargs)`` over the package's three
    tool-frame Jacobians in ``functions`` (by name), or None when it lacks one."""
    if not all(f"jacobian_{frame}" in functions for frame in JACOBIAN_FRAMES):
        return None
    by_frame = {frame: functions[f"jacobian_{frame}"] for frame in JACOBIAN_FRAMES}

    def jacobian(q, frame="local_world_aligned", **kwargs):
        """The tool frame's Jacobian (6, n), rows [w; v], in ``frame``: "world" (spatial),
        "local" (body) or "local_world_aligned" (tool-origin velocity in base axes)."""
        if frame not in by_frame:
            raise ValueError(f"jacobian: frame must be one of {', '.join(by_frame)}, "
                             f"not {frame!r}")
        return by_frame[frame](q, **kwargs)

    return jacobian


def build_with_notice(module_name: str, build_it: Callable[..., Any]) -> Any:
    """``build_it(on_compile=...)`` (a cached build, :func:`sim.toolchain.cached_build`'s
    option), printing one line on stderr if it compiles: ``kanegen: compiling <module>
    (first import of these sources, ...)…``."""
    def notice() -> None:
        print(f"kanegen: compiling {module_name} (first import of these sources, cached "
              "afterwards; seconds to a minute)…", file=sys.stderr, flush=True)

    return build_it(on_compile=notice)
