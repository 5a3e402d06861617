"""``kanegen derive`` and ``kanegen generate``: Kane's equations of a description, and
its C, numpy and CasADi packages."""

from __future__ import annotations

import time
from pathlib import Path

import click
from rich.console import Console
from rich.progress import TimeElapsedColumn
from rich.table import Table

from codegen import paths
from codegen.cli.common import (
    check_build_environment,
    console,
    derivatives_wanted,
    load_description,
    load_urdf_chain,
    robots_or_shipped,
)
from codegen.cli.progress import progress
from codegen.cli.values import writable_folder
from codegen.dynamics import derive as recursive_derive
from codegen.emit import backends, function_set
from codegen.kane import derive as derive_model

STAGE_COLUMNS = ("derive", "cse", *dict.fromkeys(b.stage for b in backends.BACKENDS), "compile")
#: Function -> its column in the operations table (its spec's ``symbol``).
OPS_HEADERS = {s.name: s.header for s in function_set.SPECS}


def _matrix_names(ctx, param, value: str | None) -> tuple[str, ...] | None:
    from codegen.equations import EquationsError, parse_names

    if value is None:
        return None
    try:
        return parse_names(value)
    except EquationsError as exc:
        raise click.BadParameter(str(exc)) from None


@click.command()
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
    for name in robots_or_shipped(robots):
        robot = load_description(name)
        # Kane's derivation is the fixed base's reference; a floating base has the
        # recursive one only (codegen.floating_base)
        model = (recursive_derive if robot.floating else derive_model)(robot)
        for stage, seconds in model.timings.items():
            table.add_row(robot.name, str(robot.dof), stage, f"{seconds:.3f}")
        table.add_row(robot.name, str(robot.dof), "[b]total[/b]",
                      f"[b]{sum(model.timings.values()):.3f}[/b]", end_section=True)
    console.print(table)


def _print_equations(robots: tuple[str, ...], names: tuple[str, ...], latex: bool,
                     form: str) -> None:
    """``derive --print``: the symbolic matrices (:mod:`codegen.equations`)."""
    from codegen import equations
    from codegen.dynamics import derive as derive_recursive
    from codegen.joint_terms import with_joint_terms

    if not robots:
        raise click.BadParameter("name the robot(s) to print, e.g. kanegen derive planar2 "
                                 "--print M,C,G", param_hint="'--print'")
    loaded = [load_description(name) for name in robots]      # every name checked before any work
    out = Console(width=10_000, highlight=False, soft_wrap=True)
    for robot in loaded:
        model = with_joint_terms(derive_recursive(robot))
        printed = equations.equations(model, names, form)
        what = ", ".join(names)
        prefix = "%" if latex else "#"
        out.print(f"{prefix} {robot.name}: {what} ({printed.form} form); "
                  f"M qdd + C qd + G + tau_f = tau", markup=False)
        out.print(equations.latex(printed) if latex else equations.text(printed), markup=False)


#: Prefix of the parameter of a backend's own switch (``--casadi/--no-casadi``).
SWITCH = "switch_"


def backend_switches(command):
    """``--NAME/--no-NAME`` for each registered backend with a switch of its own."""
    for b in reversed(backends.BACKENDS):
        if b.switch:
            command = click.option(
                f"--{b.name}/--no-{b.name}", f"{SWITCH}{b.name}", default=None,
                help=f"Add or leave out the {b.name} backend ({b.summary}) "
                     f"[default: {'written' if b.default else 'not written'}].")(command)
    return command


@click.command()
@click.argument("robots", nargs=-1)
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              default=paths.default_output(), show_default=True, callback=writable_folder,
              help="Folder that receives <robot>/ [installed: the current folder].")
@click.option("--backend", "backend_names", multiple=True, metavar="NAME",
              type=click.Choice(backends.names()),
              help=f"Write this backend, one of {', '.join(backends.names())} (repeatable; "
                   "then only the named ones and the required ones) [default: "
                   f"{', '.join(b.name for b in backends.BACKENDS if b.default)}; always: "
                   f"{', '.join(b.name for b in backends.BACKENDS if b.required)}].")
@backend_switches
@click.option("--compile/--no-compile", "compile_", default=True, show_default=True,
              help="Compile the C into the extension cache right away.")
@click.option("--derivatives/--no-derivatives", default=None,
              help="Generate the derivative functions (dtau/dx, dqdd/dx) "
                   "[default: the description's [codegen] derivatives, shipped: panda].")
@click.option("--urdf", "urdf_file", type=click.Path(dir_okay=False, exists=True, path_type=Path),
              help="Also (or, without ROBOTS, only) generate the robot of this URDF "
                   "file: its whole tree, or the chain to --tip.")
@click.option("--tip", help="With --urdf: cut the chain ending at this link "
              "[default: the whole tree].")
@click.option("--name", "urdf_name", help="With --urdf: the robot's name, i.e. the package "
              "OUT/NAME [default: the URDF robot name].")
@click.option("--lock", "locked", multiple=True, metavar="JOINT",
              help="With --urdf: hold this joint at 0 as if fixed (repeatable).")
@click.option("--frame", "frames", multiple=True, metavar="[NAME=]LINK",
              help="With --urdf: also generate forward_kinematics_NAME, jacobian_*_NAME and "
                   "jacobian_dot_qd_NAME for this link's URDF frame (NAME: the link's name "
                   "unless given; repeatable).")
@click.option("--contact", "contacts", multiple=True, metavar="FRAME[=point|6d]",
              help="With --urdf --floating: a rigid contact on this frame (point: 3D, the "
                   "default; 6d), generating contact_jacobian, contact_drift and "
                   "contact_dynamics; adds --frame FRAME unless a --frame names it "
                   "(repeatable).")
@click.option("--floating", is_flag=True, default=None,
              help="With --urdf: the root link and the links fixed to it are a floating base "
                   "(Pinocchio's free-flyer) [default: only for a URDF whose massless root "
                   "has a floating joint].")
def generate(robots: tuple[str, ...], out_dir: Path, backend_names: tuple[str, ...],
             compile_: bool,
             derivatives: bool | None, urdf_file: Path | None, tip: str | None,
             urdf_name: str | None, locked: tuple[str, ...], frames: tuple[str, ...],
             floating: bool | None, contacts: tuple[str, ...],
             **switches: bool | None) -> None:
    """Generate C, numpy and CasADi code (the backends) for ROBOTS (shipped names, TOML or
    URDF paths; default: all shipped, or only --urdf FILE) into OUT/<robot>/, atomically."""
    from codegen.emit import generate as generate_robot
    from sim.loader import compile_folder
    from sim.toolchain import BuildError

    if urdf_file is None and (tip or urdf_name or locked or frames):
        raise click.UsageError("--tip, --name, --lock and --frame need --urdf FILE "
                               "(for a TOML file, add [[frame]] tables to it)")
    if urdf_file is None and contacts:
        raise click.UsageError("--contact needs --urdf FILE (for a TOML file, add "
                               "[[contact]] tables to it)")
    if urdf_file is None and floating:
        raise click.UsageError("--floating needs --urdf FILE (for a TOML file, add [base] "
                               "with type = \"floating\" and a [base.link] table to it)")
    chosen = [b.name for b in backends.selection(
        backend_names or None, {name.removeprefix(SWITCH): on for name, on in switches.items()})]
    if compile_:
        check_build_environment()
    table = Table(title=f"kanegen generate → {out_dir}: seconds per stage")
    for column in ("robot", "dof", *STAGE_COLUMNS, "total"):
        table.add_column(column, justify="right")
    operations: dict[str, dict[str, int]] = {}   # robot -> function -> count
    loaders = [lambda name=name: (load_description(name), derivatives_wanted(name, derivatives))
               for name in (robots if urdf_file else robots_or_shipped(robots))]
    if urdf_file is not None:
        loaders.append(lambda: (load_urdf_chain(urdf_file, tip, urdf_name, locked, frames,
                                                floating or None, contacts),
                                bool(derivatives)))
    with progress(console, "generate", len(loaders), (TimeElapsedColumn(),)) as update:
        for loader in loaders:
            robot, with_derivatives = loader()

            def on_stage(stage: str, robot=robot) -> None:
                update(f"{robot.name}: {stage}")

            # compile_folder on the staging folder overlaps the numpy and CasADi stages;
            # on the written folder it then finds that build in the cache (or reports why
            # there is none: the compiler's message)
            report = generate_robot(robot, out_dir, backends=chosen,
                                    derivatives=with_derivatives, on_stage=on_stage,
                                    build=compile_folder if compile_ else None,
                                    parallel=True)
            if compile_:
                on_stage("compile")
                start = time.perf_counter()
                try:
                    compiled = compile_folder(report.folder)
                except BuildError as exc:   # C that does not compile: the compiler's message
                    raise click.ClickException(f"{robot.name}: {exc}") from None
                report.seconds["compile"] = (report.seconds.get("compile", 0.0)
                                             + time.perf_counter() - start)
                if not compiled:
                    console.print(f"[yellow]{robot.name}: no working C compiler; "
                                  "the numpy module will be used[/yellow]")
            update(advance=1)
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
