"""The ``kanegen`` command line: derive, generate, bench, paper, show, sweep, excite,
identify.

The one module that sees both sides: the generator (``codegen``) and the runtime and
tools (``sim``). It is the single documented exception to "codegen never imports sim"
(tests/test_layering.py enforces both the rule and that no other module imports this
one), kept here because ``codegen.cli:main`` is the installed ``kanegen`` entry point;
``sim`` is imported inside the commands that need it, after :func:`require_own_packages`.
"""

from __future__ import annotations

import time
from pathlib import Path

import click
from rich.console import Console
from rich.progress import BarColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn
from rich.table import Table

from codegen import paths
from codegen.cli_values import CommandGroup, FiniteFloat, float_list, writable_file, writable_folder
from codegen.kane import derive as derive_model
from codegen.loaders import RobotSpecError, codegen_options, load_robot, shipped_robots


def require_own_packages() -> None:
    """Exit with one line when a foreign ``sim`` or ``codegen`` shadows kanegen's.

    Importing ``sim`` checks ``codegen`` (:func:`sim.require`); ``sim``'s own marker is
    checked here.
    """
    try:
        import sim
    except ImportError as exc:   # sim's check of codegen, or no sim at all
        raise SystemExit(f"kanegen: {exc}") from None
    if getattr(sim, "__kanegen__", None) is not True:
        where = getattr(sim, "__file__", None) or ", ".join(getattr(sim, "__path__", []))
        raise SystemExit(f"kanegen: the module 'sim' imported from {where} is not kanegen's "
                         f"(no __kanegen__ marker): another package named 'sim' comes first "
                         f"on sys.path; install kanegen in its own virtual environment, or "
                         f"uninstall or rename the other 'sim'")


require_own_packages()
console = Console()
STAGE_COLUMNS = ("derive", "cse", "emit", "casadi", "compile")
OPS_HEADERS = {"mass_matrix": "M", "coriolis_matrix": "C", "gravity": "G",
               "nonlinear_effects": "h", "inverse_dynamics": "τ", "forward_dynamics": "q̈",
               "ntsm_torque": "NTSM", "fntsm_torque": "FNTSM", "friction_torque": "τ_f",
               "passivity_torque": "τ_r"}
OPS_HEADERS.update({"forward_kinematics": "FK", "jacobian_world": "J_w", "jacobian_local": "J_l",
                    "jacobian_local_world_aligned": "J_lwa", "jacobian_dot_qd": "J̇q̇"})


def _load(name: str):
    try:
        return load_robot(name)
    except RobotSpecError as exc:
        raise click.ClickException(str(exc)) from None


def _derivatives(name: str, flag: bool | None) -> bool:
    """--derivatives/--no-derivatives if given, else the description's [codegen] option."""
    if flag is not None:
        return flag
    try:
        return codegen_options(name)["derivatives"]
    except RobotSpecError as exc:
        raise click.ClickException(str(exc)) from None


def _load_urdf(path: Path, tip: str | None, name: str | None, locked: tuple[str, ...],
               frames: tuple[str, ...] = ()):
    from codegen.loaders.frames import cli_requests
    from codegen.loaders.urdf import load_urdf

    try:
        return load_urdf(path, tip=tip, name=name, lock=locked,
                         frames=cli_requests(str(path), frames))
    except RobotSpecError as exc:
        raise click.ClickException(str(exc)) from None


def _check_build_environment() -> None:
    """$KANEGEN_CC / $KANEGEN_CXX / $KANEGEN_CACHE, checked before any work (one line)."""
    from sim.build import BuildError, check_environment

    try:
        check_environment()
    except BuildError as exc:
        raise click.ClickException(str(exc)) from None


@click.group(cls=CommandGroup)
def main() -> None:
    """Symbolic code generation of robot dynamics (POE + Kane) and sliding-mode control."""


def _robots(names: tuple[str, ...]) -> list[str]:
    return list(names) or shipped_robots()


def _matrix_names(ctx, param, value: str | None) -> tuple[str, ...] | None:
    from codegen.equations import EquationsError, parse_names

    if value is None:
        return None
    try:
        return parse_names(value)
    except EquationsError as exc:
        raise click.BadParameter(str(exc)) from None


@main.command()
@click.argument("robots", nargs=-1)
@click.option("--print", "print_names", default=None, callback=_matrix_names,
              metavar="M,C,G", help="Print these matrices of each ROBOT symbolically instead "
              "of timing the derivation (M, C, G, h, tau, F).")
@click.option("--latex", is_flag=True, help="With --print: LaTeX (an aligned block).")
@click.option("--form", type=click.Choice(["auto", "closed", "program"]), default="auto",
              show_default=True, help="With --print: closed (each entry simplified, as a "
              "paper prints it), program (the shared intermediates named, then the entries); "
              "auto: closed up to 2 joints.")
def derive(robots: tuple[str, ...], print_names, latex: bool, form: str) -> None:
    """Derive Kane's equations of ROBOTS (shipped names or TOML paths; default: all shipped)
    and report the time of each stage; with --print, print the matrices instead."""
    if print_names is not None:
        _print_equations(robots, print_names, latex, form)
        return
    if latex or form != "auto":
        raise click.BadParameter("needs --print, e.g. --print M,C,G",
                                 param_hint="'--latex' / '--form'")
    table = Table(title="Kane derivation (SymPy)")
    for column in ("robot", "dof", "stage", "seconds"):
        table.add_column(column)
    for name in _robots(robots):
        robot = _load(name)
        model = derive_model(robot)
        for stage, seconds in model.timings.items():
            table.add_row(robot.name, str(robot.dof), stage, f"{seconds:.3f}")
        table.add_row(robot.name, str(robot.dof), "[b]total[/b]",
                      f"[b]{sum(model.timings.values()):.3f}[/b]", end_section=True)
    console.print(table)


def _print_equations(robots: tuple[str, ...], names: tuple[str, ...], latex: bool,
                     form: str) -> None:
    """``derive --print``: the symbolic matrices (:mod:`codegen.equations`)."""
    from codegen import equations
    from codegen.joint_terms import with_joint_terms
    from codegen.recursive import derive as derive_recursive

    if not robots:
        raise click.BadParameter("name the robot(s) to print, e.g. kanegen derive planar2 "
                                 "--print M,C,G", param_hint="'--print'")
    loaded = [_load(name) for name in robots]      # every name checked before any work
    out = Console(width=10_000, highlight=False, soft_wrap=True)
    for robot in loaded:
        model = with_joint_terms(derive_recursive(robot))
        printed = equations.equations(model, names, form)
        what = ", ".join(names)
        prefix = "%" if latex else "#"
        out.print(f"{prefix} {robot.name}: {what} ({printed.form} form); "
                  f"M qdd + C qd + G + tau_f = tau", markup=False)
        out.print(equations.latex(printed) if latex else equations.text(printed), markup=False)


@main.command()
@click.argument("robots", nargs=-1)
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              default=paths.default_output(), show_default=True, callback=writable_folder,
              help="Folder that receives <robot>/ [installed: the current folder].")
@click.option("--casadi/--no-casadi", default=True, show_default=True,
              help="Also write the CasADi Functions and CasADi's C.")
@click.option("--compile/--no-compile", "compile_", default=True, show_default=True,
              help="Compile the C into the extension cache right away.")
@click.option("--derivatives/--no-derivatives", default=None,
              help="Generate the derivative functions (dtau/dx, dqdd/dx) "
                   "[default: the description's [codegen] derivatives, shipped: panda].")
@click.option("--urdf", "urdf_file", type=click.Path(dir_okay=False, exists=True, path_type=Path),
              help="Also (or, without ROBOTS, only) generate the serial chain of this URDF file.")
@click.option("--tip", help="With --urdf: the chain's last link [default: the one leaf].")
@click.option("--name", "urdf_name", help="With --urdf: the robot's name, i.e. the package "
              "OUT/NAME [default: the URDF robot name].")
@click.option("--lock", "locked", multiple=True, metavar="JOINT",
              help="With --urdf: hold this joint at 0 as if fixed (repeatable).")
@click.option("--frame", "frames", multiple=True, metavar="LINK",
              help="With --urdf: also generate forward_kinematics_LINK, jacobian_*_LINK and "
                   "jacobian_dot_qd_LINK for this link's URDF frame (repeatable).")
def generate(robots: tuple[str, ...], out_dir: Path, casadi: bool, compile_: bool,
             derivatives: bool | None, urdf_file: Path | None, tip: str | None,
             urdf_name: str | None, locked: tuple[str, ...], frames: tuple[str, ...]) -> None:
    """Generate C, numpy and CasADi code for ROBOTS (shipped names, TOML or URDF paths;
    default: all shipped, or only --urdf FILE) into OUT/<robot>/, atomically."""
    from codegen.emit import generate as generate_robot
    from sim.build import BuildError
    from sim.loader import compile_folder

    if urdf_file is None and (tip or urdf_name or locked or frames):
        raise click.UsageError("--tip, --name, --lock and --frame need --urdf FILE "
                               "(for a TOML file, add [[frame]] tables to it)")
    if compile_:
        _check_build_environment()
    table = Table(title=f"kanegen generate → {out_dir}: seconds per stage")
    for column in ("robot", "dof", *STAGE_COLUMNS, "total"):
        table.add_column(column, justify="right")
    operations: dict[str, dict[str, int]] = {}   # robot -> function -> count
    loaders = [lambda name=name: (_load(name), _derivatives(name, derivatives))
               for name in (robots if urdf_file else _robots(robots))]
    if urdf_file is not None:
        loaders.append(lambda: (_load_urdf(urdf_file, tip, urdf_name, locked, frames),
                                bool(derivatives)))
    with Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(),
                  TimeElapsedColumn(), console=console, transient=True) as progress:
        task = progress.add_task("", total=len(loaders))
        for loader in loaders:
            robot, with_derivatives = loader()

            def on_stage(stage: str, robot=robot) -> None:
                progress.update(task, description=f"{robot.name}: {stage}")

            report = generate_robot(robot, out_dir, casadi=casadi,
                                    derivatives=with_derivatives, on_stage=on_stage)
            if compile_:
                on_stage("compile")
                start = time.perf_counter()
                try:
                    compiled = compile_folder(report.folder)
                except BuildError as exc:   # C that does not compile: the compiler's message
                    raise click.ClickException(f"{robot.name}: {exc}") from None
                report.seconds["compile"] = time.perf_counter() - start
                if not compiled:
                    console.print(f"[yellow]{robot.name}: no working C compiler; "
                                  "the numpy module will be used[/yellow]")
            progress.advance(task)
            seconds = [f"{report.seconds.get(s, 0.0):.2f}" for s in STAGE_COLUMNS]
            table.add_row(robot.name, str(robot.dof), *seconds,
                          f"{sum(report.seconds.values()):.2f}")
            operations[robot.name] = report.operations
    console.print(table)
    console.print(_operations_table(operations))


def _operations_table(operations: dict[str, dict[str, int]]) -> Table:
    """Operations per function and robot; a function some robots lack (friction_torque)
    gets its own column, blank for them."""
    ops_table = Table(title="operations per generated function")
    ops_table.add_column("robot")
    functions = list(dict.fromkeys(f for counts in operations.values() for f in counts))
    for name in functions:
        ops_table.add_column(OPS_HEADERS.get(name, name), justify="right")
    for robot, counts in operations.items():
        ops_table.add_row(robot, *(str(counts[f]) if f in counts else "" for f in functions))
    return ops_table


def _bench_robots(robots, urdf: Path | None, tip: str | None):
    """Robot names to benchmark and, for description files, their loaded robots."""
    shipped = set(shipped_robots())
    names: list[str] = []
    descriptions: dict = {}
    given = [(r, None) for r in robots] + ([(str(urdf), tip)] if urdf else [])
    for value, chain_tip in given:
        if value in shipped and chain_tip is None:
            robot_name = value
        elif Path(value).is_file():
            robot = (_load_urdf(Path(value), chain_tip, None, ()) if chain_tip is not None
                     else _load(value))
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


@main.command()
@click.option("--robot", "robots", multiple=True, help="Robot to benchmark: a shipped name "
              "or a TOML/URDF file, generated into a temporary folder (repeatable; "
              "default: every shipped robot).")
@click.option("--urdf", "urdf", type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="Also benchmark the chain of this URDF file (root to --tip).")
@click.option("--tip", help="With --urdf: the chain's last link [default: the only leaf].")
@click.option("--function", "functions", multiple=True, help="Function to time (repeatable; "
              "default: all, fntsm_torque when generated).")
@click.option("--backend", "backends", multiple=True, help="Backend (repeatable; default: all "
              "of jinja-c, casadi-c, casadi-vm, numpy, numeric, lambdify, pinocchio, "
              "pinocchio-cpp, trivial-ext).")
@click.option("--repeats", type=click.IntRange(1), default=None,
              help="Timed repeats per measurement, interleaved: each is one pass over "
              "every backend of a robot [default: 7, --quick: 3].")
@click.option("--quick", is_flag=True, help="Few repeats, short loops, batch 1000 only, no "
              "generation cost, pinocchio-cpp only if its binary is cached.")
@click.option("--generation/--no-generation", default=None,
              help="Also time code generation per robot [default: on, off with --quick].")
@click.option("--rounds", type=click.IntRange(1), default=1, show_default=True,
              help="Run the whole benchmark this many times and report, per record, the "
              "median of the rounds' medians (robust to a shared machine's slow phases).")
@click.option("--json", "json_path", type=click.Path(dir_okay=False, path_type=Path),
              callback=writable_file, help="Write the records as JSON.")
@click.option("--markdown", "markdown_path", type=click.Path(dir_okay=False, path_type=Path),
              callback=writable_file, help="Write the tables as Markdown.")
def bench(robots, urdf, tip, functions, backends, repeats, quick, generation, rounds, json_path,
          markdown_path) -> None:
    """Time every backend of the generated code against the numeric path and Pinocchio;
    each backend is checked equal to the numeric path (rtol 1e-9) before it is timed."""
    from sim.bench import report
    from sim.bench.runner import BACKENDS, PLAN, Options, check_names, run

    _check_build_environment()
    if tip and not urdf:
        raise click.BadParameter("--tip needs --urdf FILE", param_hint="--tip")
    names, descriptions = _bench_robots(robots, urdf, tip)
    opts = Options(
        robots=names or shipped_robots(), functions=list(functions),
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
    steps = len(opts.robots) * (rounds * opts.repeats * sum(len(PLAN[b]) for b in opts.backends)
                                + opts.generation)
    with Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(),
                  TextColumn("{task.completed}/{task.total}"), TimeElapsedColumn(),
                  console=console, transient=True) as progress:
        task = progress.add_task("bench", total=steps)

        def on_progress(description: str, advance: int) -> None:
            progress.update(task, description=description, advance=advance)

        try:
            result = run(opts, on_progress)
        except ImportError as exc:   # no generated package, or a stale one
            raise click.ClickException(f"{exc} (kanegen bench times generated/<robot>/ "
                                       "packages; run `kanegen generate` first)") from None
    out = console if console.is_terminal else Console(width=220)   # logs: no wrapping
    for table in report.rich_tables(result):
        out.print(table)
    out.print(report.machine_note(result))
    for note in result.notes:
        out.print(f"[yellow]{note}[/yellow]")
    if json_path:
        report.write_json(result, json_path)
        console.print(f"wrote {json_path}")
    if markdown_path:
        report.write_markdown(result, markdown_path)
        console.print(f"wrote {markdown_path}")


@main.command()
@click.option("--initial-offset", type=FiniteFloat(), default=1.0, show_default=True, metavar="DEG",
              help="q(0) = q_d(0) - DEG on both joints; q̇(0) = q̇_d(0) unless --from-rest.")
@click.option("--from-rest", is_flag=True, help="Start with q̇(0) = 0 instead of q̇_d(0).")
@click.option("--disturbance-amplitude", type=FiniteFloat(), default=0.0, show_default=True,
              metavar="A", help="F(t) = A [sin 2πt, cos 2πt] N·m.")
@click.option("--surface-units", type=click.Choice(["deg", "rad"]), default="deg",
              show_default=True, help="Unit of the errors the gains are tuned for.")
@click.option("--duration", type=FiniteFloat(min=0, min_open=True), default=20.0,
              show_default=True, metavar="S", help="Run length [s].")
@click.option("--dt", type=FiniteFloat(min=0, min_open=True), default=1e-4,
              show_default=True, metavar="S", help="RK4 step = control period [s].")
@click.option("--band", type=FiniteFloat(min=0, min_open=True), default=0.1, show_default=True,
              metavar="DEG", help="Settling band [°].")
@click.option("--switching", default="sign", show_default=True,
              help="sign | sat:PHI | mass-scaled[:PHI].")
@click.option("--sweep/--no-sweep", default=True, show_default=True,
              help="Also sweep the settling time against the initial offset.")
@click.option("--sweep-offsets", default=None, callback=float_list, metavar="DEG,DEG,...",
              help="Offsets of the sweep [default: 0.15,0.2,0.3,0.5,1,2,5,10,20,30].")
@click.option("--sweep-duration", type=FiniteFloat(min=0, min_open=True), default=60.0,
              show_default=True, metavar="S", help="Run length of each sweep run [s].")
@click.option("--friction", is_flag=True, help="Also run both laws on planar2_friction "
              "(the plant with joint friction) with the controller modelling none, or all, "
              "of it, against no friction; one more table and 'friction' in the JSON.")
@click.option("--friction-scale", type=FiniteFloat(min=0), default=1.0, show_default=True,
              metavar="S", help="With --friction: the plant's friction is S x "
              "planar2_friction's coefficients.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, callback=writable_file,
              help="Results file [default: OUT/paper.json].")
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              default=Path("out/paper"), show_default=True, callback=writable_folder,
              help="Folder of the figures.")
def paper(initial_offset, from_rest, disturbance_amplitude, surface_units, duration, dt, band,
          switching, sweep, sweep_offsets, sweep_duration, friction, friction_scale, json_path,
          out_dir) -> None:
    """The paper's section 4 experiment on planar2: NTSM vs FNTSM, Table 1 next to the
    printed values, Figs. 3-5 as PNG, results as JSON; with --friction, the same with
    unmodelled joint friction."""
    from sim import figures
    from sim import paper as experiment
    from sim.build import BuildError
    from sim.simulate import SimulationDiverged, Simulator

    _check_build_environment()
    offsets = experiment.SWEEP_OFFSETS if sweep_offsets is None else sweep_offsets
    scenario = experiment.PaperScenario(
        initial_offset=initial_offset, from_rest=from_rest,
        disturbance_amplitude=disturbance_amplitude, surface_units=surface_units,
        duration=duration, dt=dt, band=band, switching=switching)
    try:
        experiment.check_options(scenario, sweep_duration if sweep else None, offsets)
    except experiment.OptionError as exc:
        hints = [f"--{option.replace('_', '-')}" for option in exc.options]
        raise click.BadParameter(exc.message, param_hint=hints) from None
    if json_path is None:
        try:
            writable_file(None, None, out_dir / "paper.json")
        except click.BadParameter as exc:
            exc.param_hint = "'--out'"
            raise
    try:
        simulator = Simulator(experiment.ROBOT)
        with console.status("simulating NTSM and FNTSM"):
            result = experiment.run_paper(scenario, simulator)
        if sweep:
            with console.status(f"sweeping {len(offsets)} initial offsets"):
                result.sweep = experiment.settling_sweep(scenario, offsets, sweep_duration,
                                                         simulator)
        if friction:
            from sim import paper_friction

            with console.status("simulating with joint friction"):
                result.friction = paper_friction.friction_study(scenario, friction_scale)
    except (BuildError, SimulationDiverged, ImportError, FileNotFoundError) as exc:
        raise click.ClickException(str(exc)) from None
    paths = figures.paper_figures(result.trajectories, list(experiment.JOINTS), band, out_dir,
                                  result.sweep)
    json_path = json_path or out_dir / "paper.json"
    result.figures = [str(p) for p in paths]
    experiment.write_json(result, json_path)

    out = console if console.is_terminal else Console(width=160)   # logs: no wrapping
    table = Table(title=f"Table 1: simulated (sim) vs printed (paper); offset "
                        f"{initial_offset:g}°, {duration:g} s, dt {dt:g} s, band {band:g}°")
    for column in ("joint", "controller", "L2 sim (°)", "L2 paper", "e_M sim (°)",
                   "e_M paper", "t_s sim (s)", "t_s paper"):
        table.add_column(column, justify="right")
    for i, row in enumerate(experiment.table_rows(result)):
        table.add_row(*row, end_section=i % 2 == 1)
    out.print(table)
    steps = round(duration / dt)
    for law, seconds in result.seconds.items():
        out.print(f"{law}: {steps} RK4 steps in {seconds * 1e3:.1f} ms "
                  f"({seconds / steps * 1e9:.0f} ns/step)")
    if result.sweep:
        sweep_table = Table(title=f"Settling time (s) into {band:g}° against the initial "
                                  f"offset (runs of {sweep_duration:g} s; - = not settled)")
        sweep_table.add_column("offset (°)", justify="right")
        for law in result.sweep["settling"]:
            for joint in experiment.JOINTS:
                sweep_table.add_column(f"{law.upper()} {joint}", justify="right")
        for k, offset in enumerate(result.sweep["offsets"]):
            cells = [f"{offset:g}"]
            for by_joint in result.sweep["settling"].values():
                cells += [experiment.format_value(by_joint[j][k], "settling").replace("never", "-")
                          for j in experiment.JOINTS]
            sweep_table.add_row(*cells)
        out.print(sweep_table)
    if result.friction:
        _print_friction(out, result.friction)
    for p in [*paths, json_path]:
        out.print(f"wrote {p}")


def _print_friction(out: Console, study: dict) -> None:
    from sim import paper_friction

    values = ", ".join(f"{k} {v:.3g}" for k, v in study["friction"].items())
    table = Table(title=f"Joint friction on {study['robot']} (plant: {values}; N m s/rad, "
                        f"N m); controller: none, not modelled, modelled")
    for column in paper_friction.COLUMNS:
        table.add_column(column, justify="right")
    for i, row in enumerate(paper_friction.friction_rows(study)):
        table.add_row(*row, end_section=i % 3 == 2)
    out.print(table)


@main.command()
@click.argument("robot")
@click.option("--harmonics", type=click.IntRange(1, 20), default=5, show_default=True,
              help="Harmonics H of the Fourier series per joint.")
@click.option("--period", type=FiniteFloat(min=0, min_open=True), default=10.0,
              show_default=True, metavar="S", help="Period T of the trajectory [s].")
@click.option("--out", "out", type=click.Path(dir_okay=False, path_type=Path),
              default=Path("excitation.csv"), show_default=True, callback=writable_file,
              help="CSV of t, q1.., qd1.., qdd1.. (written atomically).")
@click.option("--rate", type=FiniteFloat(min=0, min_open=True), default=200.0,
              show_default=True, metavar="HZ", help="Sampling rate of the CSV.")
@click.option("--periods", type=click.IntRange(1), default=1, show_default=True,
              help="Periods written.")
@click.option("--velocity-limit", type=FiniteFloat(min=0, min_open=True), default=None,
              help="|qd| bound of joints whose description gives none.")
@click.option("--acceleration-limit", type=FiniteFloat(min=0, min_open=True), default=None,
              help="|qdd| bound of joints whose description gives none.")
@click.option("--starts", type=click.IntRange(1), default=3, show_default=True,
              help="Random starts of the optimization.")
@click.option("--iterations", type=click.IntRange(1), default=60, show_default=True,
              help="L-BFGS-B iterations per start.")
@click.option("--seed", type=int, default=0, show_default=True)
def excite(robot, harmonics, period, out, rate, periods, velocity_limit, acceleration_limit,
           starts, iterations, seed) -> None:
    """Optimize an excitation trajectory of ROBOT (Fourier series per joint, Swevers et al.
    1997) for the condition number of its stacked base regressor, within the position,
    velocity and acceleration limits; print the condition number reached."""
    from sim.identification import IdentificationError, commands

    _check_build_environment()
    description = _load(robot)
    try:
        with console.status("optimizing the excitation"):
            result = commands.excite(description, out, harmonics, period, rate, periods,
                                     velocity_limit, acceleration_limit, starts, iterations,
                                     seed)
    except IdentificationError as exc:
        raise click.ClickException(str(exc)) from None
    console.print(f"condition number of the stacked base regressor ({result.base_size} base "
                  f"parameters): {result.condition:.4g}")
    for key, ratio in result.peak.items():
        console.print(f"peak {key}: " + ", ".join(f"{x:.2f}" for x in ratio))
    console.print(f"wrote {result.path} ({result.samples} samples)")


@main.command()
@click.argument("robot")
@click.option("--q", "q", default=None, callback=float_list, metavar="Q1,Q2,...",
              help="Configuration of the second panel, rad (m for prismatic joints) "
                   "[default: home].")
@click.option("--out", "out_path", type=click.Path(dir_okay=False, path_type=Path),
              default=Path("robot.png"), show_default=True, callback=writable_file,
              help="PNG file to write.")
@click.option("--tip", help="For a URDF file: the chain's last link, the tool frame "
              "[default: a shipped robot's, else the one leaf].")
@click.option("--lock", "locked", multiple=True, metavar="JOINT",
              help="For a URDF file: hold this joint at 0 as if fixed (repeatable).")
@click.option("--frame", "frames", multiple=True, metavar="LINK",
              help="For a URDF file: also draw this link's frame (repeatable).")
def show(robot: str, q, out_path: Path, tip: str | None, locked: tuple[str, ...],
         frames: tuple[str, ...]) -> None:
    """Draw ROBOT's kinematic skeleton (joint axes, link COM frames, tool frame, frames on
    request) at home and at --q, to check a description by looking."""
    from sim import show as drawing

    try:
        description = load_robot(robot, tip=tip, lock=locked, frames=frames)
    except RobotSpecError as exc:
        raise click.ClickException(str(exc)) from None
    try:
        path, _ = drawing.show(description, q, out_path)
    except drawing.ConfigurationError as exc:
        raise click.BadParameter(str(exc).removeprefix("--q "), param_hint="'--q'") from None
    console.print(f"wrote {path}")


@main.command()
@click.argument("study_file", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.option("--engine", type=click.Choice(["local", "ray"]), default="local",
              show_default=True, help="local: all cores of this machine; ray: chunks as "
              "Ray tasks (see --address).")
@click.option("--address", default=None, help="With --engine ray: the cluster (ray.init's "
              "address, e.g. auto or ray://head:10001) [default: a local Ray instance].")
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              default=None, callback=writable_folder,
              help="Results folder [default: out/sweep/<study name>]; rerun to resume.")
@click.option("--workers", type=click.IntRange(1), default=None,
              help="Local processes (or a local Ray instance's CPUs) [default: all CPUs].")
@click.option("--bench", is_flag=True, help="Report runs/s of the single loop and of both "
              "engines on STUDY_FILE [default: the shipped bench study]; writes no results.")
def sweep(study_file, engine, address, out_dir, workers, bench) -> None:
    """Robustness and gain study: STUDY_FILE's closed-loop runs on all cores or on Ray,
    one Parquet row per run, with a summary and figures (see README)."""
    from rich.progress import MofNCompleteColumn, ProgressColumn, TimeRemainingColumn
    from rich.text import Text

    from sim.build import BuildError
    from sim.sweep import figures as sweep_figures
    from sim.sweep.engines import EngineError, make_engine
    from sim.sweep.runner import prepare, run_sweep
    from sim.sweep.store import StoreError
    from sim.sweep.study import StudyError, load_study
    from sim.sweep.summary import summarize, write_summary

    _check_build_environment()
    if study_file is None and not bench:
        raise click.UsageError("give a STUDY_FILE (or --bench)")
    if address and engine != "ray":
        raise click.BadParameter("only with --engine ray", param_hint="'--address'")
    try:
        study = load_study(study_file) if study_file else None
        if bench:
            _sweep_bench(study, address)
            return
        out_dir = out_dir or Path("out") / "sweep" / study.name
        prepared = prepare(study, out_dir)
    except (StudyError, StoreError, BuildError) as exc:
        raise click.ClickException(str(exc)) from None

    class Rate(ProgressColumn):
        def render(self, task) -> Text:
            return Text(f"{task.speed:.1f} runs/s" if task.speed else "- runs/s")

    runner = make_engine(engine, address, workers)
    with Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(),
                  MofNCompleteColumn(), TextColumn("runs"), Rate(), TimeRemainingColumn(),
                  console=console) as progress:
        task = progress.add_task(f"{study.name} ({engine})", total=study.runs)
        first = True

        def on_progress(done: int, total: int) -> None:
            nonlocal first
            if first:   # resumed runs: done before, not part of the rate
                progress.reset(task, total=total, completed=done)
                first = False
            else:
                progress.update(task, completed=done)

        try:
            path = run_sweep(study, out_dir, runner, on_progress, prepared)
        except (StoreError, BuildError, EngineError) as exc:
            raise click.ClickException(str(exc)) from None
        finally:
            if hasattr(runner, "close"):
                runner.close()
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    summary = summarize(table)
    write_summary(summary, out_dir / "summary.json")
    paths = sweep_figures.sweep_figures(table, summary, f"{study.name}: {study.runs} runs of "
                                        f"{study.duration:g} s", out_dir)
    out = console if console.is_terminal else Console(width=160)
    result = Table(title=f"{study.name}: {study.runs} runs, {study.duration:g} s each, "
                         f"band {study.band:g}°")
    for column in ("controller", "runs", "success", "diverged", "t_s p50 (s)", "t_s p90",
                   "t_s p99", "|τ| p50 (N m)", "Pareto points"):
        result.add_column(column, justify="right")
    for law, s in summary.items():
        fmt = [f"{x:.3f}" if x is not None else "-" for x in s["settling"].values()]
        tau = s["tau_peak"]["p50"]
        result.add_row(law.upper(), str(s["runs"]), f"{s['success_rate']:.1%}",
                       f"{s['diverged_rate']:.1%}", *fmt, "-" if tau is None else f"{tau:.1f}",
                       str(len(s["pareto"])))
    out.print(result)
    for p in [path, out_dir / "summary.json", *paths]:
        out.print(f"wrote {p}")


def _sweep_bench(study, address) -> None:
    from sim.sweep.bench import bench, report

    with console.status("sweep bench") as status:
        result = bench(study, address=address,
                       on_stage=lambda text: status.update(f"sweep bench: {text}"))
    out = console if console.is_terminal else Console(width=160)
    for line in report(result):
        out.print(line)


@main.command()
@click.argument("robot")
@click.argument("data", type=click.Path(dir_okay=False, exists=True, path_type=Path))
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              default=Path("out/identify"), show_default=True, callback=writable_folder,
              help="Folder of the report (NAME.md), figure (NAME_torques.png) and the "
              "identified description (NAME.toml).")
@click.option("--name", default=None, help="Name of the identified robot [ROBOT_identified].")
@click.option("--cutoff", type=FiniteFloat(min=0, min_open=True), default=10.0,
              show_default=True, metavar="HZ", help="Low-pass cut-off used to estimate qd and "
              "qdd (and to filter tau) when DATA has no qd, qdd columns.")
@click.option("--regularization", type=FiniteFloat(min=0), default=None,
              help="Weight of the pull toward the nominal parameters in the consistent "
              "estimate [1e-2].")
def identify(robot, data, out_dir, name, cutoff, regularization) -> None:
    """Identify ROBOT's parameters from DATA (CSV: t, q1.., tau1.., optional qd1.., qdd1..):
    OLS and WLS on the base parameters with σ, and a physically consistent estimate (SDP);
    write a report, a figure and an identified description that `kanegen generate` takes."""
    from sim.identification import IdentificationError, commands

    _check_build_environment()
    description = _load(robot)
    if name is not None:
        from codegen.validation import RobotSpecError, check_robot_name

        try:
            check_robot_name("--name", "name", name)
        except RobotSpecError as exc:
            raise click.BadParameter(str(exc), param_hint="'--name'") from None
    try:
        with console.status("identifying"):
            outputs = commands.identify(description, data, out_dir, name, cutoff,
                                        regularization)
    except IdentificationError as exc:
        raise click.ClickException(str(exc)) from None
    result = outputs.result
    table = Table(title=f"{robot}: residual RMS per joint ({len(result.samples)} samples, "
                        f"{result.base.size} base parameters, cond {result.condition:.4g})")
    table.add_column("method")
    for j in range(description.dof):
        table.add_column(f"τ{j + 1}", justify="right")
    for method, rms in result.rms.items():
        table.add_row(method, *(f"{x:.4g}" for x in rms))
    console.print(table)
    for path in (outputs.report, outputs.figure, outputs.description):
        console.print(f"wrote {path}")


if __name__ == "__main__":
    main()
