"""``kanegen bench``: every backend of the generated code against the numeric path and
Pinocchio, on shipped robots or description files (a floating robot's against Pinocchio's
Python calls: the numeric path has fixed bases only)."""

from __future__ import annotations

from pathlib import Path

import click

from codegen.cli.common import check_build_environment, console, load_description, load_urdf_chain
from codegen.cli.progress import progress
from codegen.cli.values import writable_file
from codegen.emit import function_set
from codegen.loaders import SHIPPED, shipped_robots

#: The shipped robots on a floating base: checked against Pinocchio's Python calls, not
#: the numeric path (which they are left out of).
FLOATING = frozenset(name for name, spec in SHIPPED.items() if spec.floating)


def fixed_base_robots() -> list[str]:
    """The shipped robots the bench times by default: every one, the floating ones
    included (the name is kept for its callers)."""
    return list(shipped_robots())

#: The derivative functions, timed by :mod:`sim.bench.derivatives` (their own table: ours,
#: CasADi's AD of our graph, Pinocchio's computeRNEADerivatives / computeABADerivatives).
DERIVATIVES = function_set.names("derivatives")


def bench_robots(robots, urdf: Path | None, tip: str | None):
    """Robot names to benchmark and, for description files, their loaded robots."""
    shipped = set(fixed_base_robots())
    names: list[str] = []
    descriptions: dict = {}
    given = [(r, None) for r in robots] + ([(str(urdf), tip)] if urdf else [])
    for value, chain_tip in given:
        if value in shipped and chain_tip is None:
            robot_name = value
        elif Path(value).is_file():
            robot = (load_urdf_chain(Path(value), chain_tip, None, ()) if chain_tip is not None
                     else load_description(value))
            robot_name = robot.name
            descriptions[robot_name] = robot
        else:
            raise click.BadParameter(f"{value!r} is neither a shipped robot "
                                     f"({', '.join(sorted(shipped))}) nor a file",
                                     param_hint="--robot")
        if robot_name in names:
            raise click.BadParameter(f"{value}: a robot named {robot_name!r} is already "
                                     "benchmarked; rename one", param_hint="--robot")
        names.append(robot_name)
    return names, descriptions


def control_robots(robots, descriptions) -> list[str]:
    """The shipped robots among ``robots`` whose simulation kernel has every law, adaptive
    FNTSM's too (their closed-loop cost table, :mod:`sim.bench.control_cost`)."""
    from codegen.manifest import Manifest
    from codegen.paths import GENERATED
    from codegen.templating import adaptive_kernel

    return [r for r in robots if r not in descriptions
            and (GENERATED / r / "manifest.json").is_file()
            and adaptive_kernel(Manifest.read(GENERATED / r))]


def derivative_robots(robots, descriptions, functions, backends) -> list[str]:
    """The shipped robots whose generated package has the derivative functions, when
    they are asked for (no ``--function``, or one of :data:`DERIVATIVES`) and jinja-c is
    benchmarked."""
    import importlib

    if "jinja-c" not in backends or (functions and not set(functions) & set(DERIVATIVES)):
        return []
    out = []
    for robot in robots:
        if robot in descriptions:
            continue
        try:
            manifest = importlib.import_module(f"generated.{robot}").PACKAGE.manifest
        except ImportError:   # reported by the main run
            continue
        if set(DERIVATIVES) <= {f.name for f in manifest.functions}:
            out.append(robot)
    return out


@click.command()
@click.option("--robot", "robots", multiple=True, help="Robot to benchmark: a shipped name "
              "or a TOML/URDF file, generated into a temporary folder (repeatable; "
              "default: every shipped robot).")
@click.option("--urdf", "urdf", type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="Also benchmark the robot of this URDF file (its tree, or root to --tip).")
@click.option("--tip", help="With --urdf: cut the chain ending at this link "
              "[default: the whole tree].")
@click.option("--function", "functions", multiple=True, help="Function to time (repeatable; "
              "default: every one the robot's package has: "
              f"{', '.join(s.name for s in function_set.SPECS if s.bench)}).")
@click.option("--backend", "backends", multiple=True, help="Backend (repeatable; default: all "
              "of jinja-c, casadi-c, casadi-vm, numpy, numeric, lambdify, pinocchio, "
              "pinocchio-cpp, trivial-ext).")
@click.option("--repeats", type=click.IntRange(1, 10**6), default=None,
              help="Timed repeats per measurement, interleaved: each is one pass over "
              "every backend of a robot [default: 7, --quick: 3].")
@click.option("--quick", is_flag=True, help="Few repeats, short loops, batch 1000 only, no "
              "generation cost, pinocchio-cpp only if its binary is cached.")
@click.option("--generation/--no-generation", default=None,
              help="Also time code generation per robot [default: on, off with --quick].")
@click.option("--controllers/--no-controllers", default=None,
              help="Also time one closed loop of each control law in the C kernel, adaptive "
              "FNTSM's beside FNTSM's, on the fixed-base robots [default: on without "
              "--function].")
@click.option("--rounds", type=click.IntRange(1, 1000), default=1, show_default=True,
              help="Run the whole benchmark this many times and report, per record, the "
              "median of the rounds' medians (robust to a shared machine's slow phases).")
@click.option("--json", "json_path", type=click.Path(dir_okay=False, path_type=Path),
              callback=writable_file, help="Write the records as JSON.")
@click.option("--markdown", "markdown_path", type=click.Path(dir_okay=False, path_type=Path),
              callback=writable_file, help="Write the tables as Markdown.")
def bench(robots, urdf, tip, functions, backends, repeats, quick, generation, controllers,
          rounds, json_path, markdown_path) -> None:
    """Time every backend of the generated code against the numeric path and Pinocchio;
    each backend is checked equal to the numeric path (rtol 1e-9) before it is timed (on a
    floating base: to Pinocchio's Python call, numeric left out)."""
    from sim.bench import report
    from sim.bench.runner import BACKENDS, PLAN, Options, check_names, run

    check_build_environment()
    if tip and not urdf:
        raise click.BadParameter("--tip needs --urdf FILE", param_hint="--tip")
    names, descriptions = bench_robots(robots, urdf, tip)
    dynamics = [f for f in functions if f not in DERIVATIVES]
    opts = Options(
        robots=names or fixed_base_robots(), functions=dynamics,
        descriptions=descriptions,
        backends=list(dict.fromkeys(backends)) or list(BACKENDS),
        repeats=repeats or (3 if quick else 7), quick=quick,
        batches=(1000,) if quick else (1000, 100000),
        target_ns=2e6 if quick else 20e6,
        generation=(not quick) if generation is None else generation,
        compile_pinocchio=not quick, rounds=rounds)
    try:
        check_names(opts)
    except ValueError as exc:
        hint = "'--backend'" if str(exc).startswith("unknown backend") else "'--function'"
        raise click.BadParameter(str(exc), param_hint=hint) from None
    with_derivatives = derivative_robots(opts.robots, descriptions, functions, opts.backends)
    if set(functions) & set(DERIVATIVES):
        lacking = [r for r in opts.robots if r not in with_derivatives]
        if lacking or "jinja-c" not in opts.backends:
            raise click.BadParameter(
                f"{', '.join(lacking) or 'these backends'}: the derivative functions are "
                "timed for generated packages that have them (`kanegen generate "
                "--derivatives`), with the jinja-c backend", param_hint="'--function'")
    if functions and not dynamics:   # only derivative functions asked for
        opts.robots = []
    from sim.bench import host

    console.print(host.header())
    def timed(robot: str) -> int:   # steps of one pass (a floating robot has no numeric)
        return sum(len(PLAN[b]) for b in opts.backends
                   if not (b == "numeric" and (robot in FLOATING or getattr(
                       descriptions.get(robot), "floating", False))))

    steps = sum(rounds * opts.repeats * timed(r) + opts.generation for r in opts.robots)

    def on_robot(partial) -> None:   # the results so far, written as each robot finishes
        if json_path:
            report.write_json(partial, json_path)
        if markdown_path:
            report.write_markdown(partial, markdown_path)
        written = [str(p) for p in (json_path, markdown_path) if p]
        if written:
            done = len(report.robots_of(partial))
            console.print(f"bench: {done} of {len(opts.robots)} robots done, partial "
                          f"results in {', '.join(written)}", markup=False, highlight=False)

    with progress(console, "bench", steps) as update:
        try:
            result = run(opts, lambda text, advance: update(text, advance),
                         on_robot) if opts.robots else None
        except ImportError as exc:   # a shipped robot's missing or stale generated package
            raise click.ClickException(f"{exc} (kanegen bench times the generated/<robot>/ "
                                       "packages of shipped robots; run `kanegen generate "
                                       "ROBOT`)") from None
    derivative_tables = []
    if with_derivatives:
        from sim.bench import derivatives
    for robot in with_derivatives:
        console.print(f"{robot}: derivative functions (ours, CasADi's AD, Pinocchio)")
        rows = derivatives.run(robot, opts.repeats, opts.target_ns,
                               pinocchio="pinocchio-cpp" in opts.backends and not quick,
                               composed=not quick)
        derivative_tables.append(f"### {robot}: derivatives\n\n{derivatives.table(robot, rows)}")
    control_tables = []
    timed_loops = not functions if controllers is None else controllers
    for robot in control_robots(opts.robots, descriptions) if timed_loops else ():
        from sim.bench import control_cost

        console.print(f"{robot}: closed-loop cost of each control law (C kernel)")
        rows = control_cost.measure(robot, steps=2000 if quick else 5000,
                                    rounds=opts.repeats)
        control_tables.append(f"### {robot}: closed-loop controllers\n\n"
                              f"{control_cost.table(robot, rows)}")
    derivative_tables += control_tables
    if opts.robots:
        for table in report.rich_tables(result):
            console.print(table)
        console.print(report.machine_note(result))
    for text in derivative_tables:
        console.print(text, markup=False, highlight=False)
    for note in result.notes if result else ():
        console.print(f"[yellow]{note}[/yellow]")
    if json_path and result:
        report.write_json(result, json_path)
        console.print(f"wrote {json_path}")
    elif json_path:   # the JSON holds the dynamics records; derivatives go to --markdown
        console.print(f"[yellow]{json_path} not written: no dynamics function was timed "
                      "(the derivative table is printed and appended to --markdown)[/yellow]")
    if markdown_path:
        report.write_markdown(result, markdown_path, extra=derivative_tables)
        console.print(f"wrote {markdown_path}")
