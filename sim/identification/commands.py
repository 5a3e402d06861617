"""What ``kanegen excite`` and ``kanegen identify`` do, apart from option parsing.

The generated package of the robot (its ``regressor``) is the checked-in
``generated/<name>`` when that matches the description and has a regressor, else the
description is generated once into ``<cache>/identify/<name>-<spec hash>/`` (the
build cache's root, :func:`sim.toolchain.cache.cache_root`) and compiled there; a cached
package is used only if its Y π reproduces the description's numeric inverse dynamics
(a package from another kanegen version is regenerated).
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from codegen.robot import Robot
from sim.identification import IdentificationError, excitation, pipeline, report
from sim.identification.base import base_parameters
from sim.identification.data import Samples, read_samples, write_samples
from sim.identification.description import description_text, write_description
from sim.identification.model import IdentificationModel, from_package
from sim.limits import OptionError, check_memory, check_number


def generated_package(robot: Robot):
    """The :class:`sim.loader.GeneratedPackage` of ``robot`` with a regressor."""
    from codegen.emit.pipeline import spec_hash
    from codegen.manifest import ManifestError
    from sim.loader import StaleGenerationError, load_package
    from sim.toolchain.cache import cache_root

    digest = spec_hash(robot)
    try:
        package = importlib.import_module(f"generated.{robot.name}").PACKAGE
        if package.manifest.spec_hash == digest and "regressor" in package.function_names:
            return package
    except ImportError:   # not shipped, or stale
        pass
    folder = cache_root() / "identify" / f"{robot.name}-{digest[:16]}"
    init = folder / robot.name / "__init__.py"
    module = f"kanegen_identify_{robot.name}_{digest[:8]}"
    if init.is_file():
        try:
            package = load_package(module, str(init))
        except (StaleGenerationError, ManifestError):   # another layout, or damaged
            package = None
        if package is not None and "regressor" in package.function_names \
                and _reproduces(robot, package):
            return package
    # none yet, or one from another kanegen: (re)generate
    from codegen.emit import generate

    folder.mkdir(parents=True, exist_ok=True)
    generate(robot, folder, backends=())
    return load_package(module, str(init))


def _reproduces(robot: Robot, package) -> bool:
    """Whether a cached package's Y π equals the numeric inverse dynamics of ``robot`` at
    one random state (a package of another kanegen version, or layout, does not)."""
    from sim import numeric

    model = from_package(robot, package)
    rng = np.random.default_rng(0)
    q, qd, qdd = rng.standard_normal((3, 1, robot.dof))
    tau = numeric.inverse_dynamics(model.numeric, q[0], qd[0], qdd[0])
    return bool(np.allclose(model.Y(q, qd, qdd)[0] @ model.standard(), tau, rtol=1e-9,
                            atol=1e-9 * max(1.0, float(np.abs(tau).max()))))


def model_of(robot: Robot) -> IdentificationModel:
    """The identification model of ``robot`` (its generated regressor; fixed bases only:
    the excitation and the samples are the joints')."""
    if robot.floating:
        raise IdentificationError(
            f"{robot.name}: identification takes a fixed-base robot; this one has a "
            "floating base (its package has the regressor, nv x P: use it directly)")
    return from_package(robot, generated_package(robot))


@dataclass(frozen=True)
class Excitation:
    path: Path
    condition: float
    samples: int
    base_size: int
    peak: dict[str, np.ndarray]


#: The ranges of the excitation's options (``--period`` [s], ``--rate`` [Hz]).
PERIOD_RANGE = (1e-3, 1e6)
RATE_RANGE = (1e-3, 1e6)


def excitation_bytes(samples: int, dof: int, harmonics: int) -> int:
    """Memory writing ``samples`` samples of an excitation takes, from above [bytes]: per
    sample sin and cos of the H harmonics, q, q̇, q̈, their stacked copy with t and a
    product's temporary (n); 8 bytes each."""
    return 8 * samples * (2 + 4 * harmonics + 8 * dof)


def check_excitation(dof: int, harmonics: int, period: float, rate: float, periods: int
                     ) -> int:
    """Refuse, before any work, an excitation's options out of range or writing more than
    :data:`sim.limits.MEMORY_LIMIT`; returns its sample count.

    Raises
    ------
    sim.limits.OptionError
        Naming the option (``period``, ``rate``, ``periods``).
    """
    check_number("period", period, *PERIOD_RANGE)
    check_number("rate", rate, *RATE_RANGE)
    if isinstance(periods, bool) or not isinstance(periods, int) or periods < 1:
        raise OptionError("periods", f"{periods!r} is not an integer >= 1")
    samples = math.ceil(periods * period * rate)
    check_memory("periods", excitation_bytes(samples, dof, harmonics),
                 f"{periods} periods of {period:g} s at {rate:g} Hz are {samples:.3g} samples",
                 "lower --periods, --period or --rate", "period", "rate")
    return samples


def excite(robot: Robot, out: Path, harmonics: int, period: float, rate: float,
           periods: int = 1, velocity: float | None = None,
           acceleration: float | None = None, starts: int = 3, iterations: int = 60,
           seed: int = 0, model: IdentificationModel | None = None) -> Excitation:
    """Optimize a Fourier excitation of ``robot`` and write it (t, q, q̇, q̈) to ``out``
    (options checked first, :func:`check_excitation`)."""
    check_excitation(robot.dof, harmonics, period, rate, periods)
    limits = excitation.limits_of(robot, robot.source, velocity, acceleration)
    model = model or model_of(robot)
    base = base_parameters(model)
    trajectory, cond = excitation.optimize(model, base, limits, harmonics, period,
                                           starts=starts, iterations=iterations, seed=seed)
    t = np.arange(0.0, periods * period, 1.0 / rate)
    q, qd, qdd = trajectory.evaluate(t)
    write_samples(out, Samples(t, q, qd, qdd, None, str(out)))
    peak = {"|qd|/limit": np.abs(qd).max(0) / limits.velocity,
            "|qdd|/limit": np.abs(qdd).max(0) / limits.acceleration}
    return Excitation(out, cond, len(t), base.size, peak)


@dataclass(frozen=True)
class Outputs:
    report: Path
    figure: Path
    description: Path
    result: pipeline.Identification


def identify(robot: Robot, data: Path, out_dir: Path, name: str | None = None,
             cutoff: float = pipeline.CUTOFF, regularization: float | None = None,
             model: IdentificationModel | None = None) -> Outputs:
    """Identify ``robot`` from the CSV ``data``; write report, figure and description."""
    samples = read_samples(data, robot.dof)   # bad data fail before any generation
    model = model or model_of(robot)
    options = {} if regularization is None else {"regularization": regularization}
    result = pipeline.identify(model, samples, cutoff=cutoff, **options)
    out_dir.mkdir(parents=True, exist_ok=True)
    name = name or f"{robot.name}_identified"
    paths = (out_dir / f"{name}.md", out_dir / f"{name}_torques.png",
             out_dir / f"{name}.toml")
    report.write_markdown(paths[0], report.markdown(model, result, f"Identification of "
                                                    f"{robot.name} from {data}"))
    report.torque_figure(paths[1], result)
    assert result.consistent is not None
    note = (f"{len(result.samples)} samples of {data}; physically consistent estimate "
            f"({result.consistent.solver}, {result.consistent.status}); residual RMS per "
            "joint " + ", ".join(f"{x:.3g}" for x in result.rms["consistent"]))
    try:
        write_description(paths[2], description_text(model, robot, result.consistent.values,
                                                      name, note))
    except ValueError as exc:   # RobotSpecError: the estimate is not a valid description
        raise IdentificationError(f"{data}: the identified parameters do not make a valid "
                                  f"description ({exc})") from None
    return Outputs(*paths, result)
