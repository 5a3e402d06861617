"""``kanegen excite`` and ``kanegen identify``: an excitation trajectory, and the
parameters identified from measured data back to a description."""

from __future__ import annotations

from pathlib import Path

import click
from rich.table import Table

from codegen.cli.common import check_build_environment, console, load_description
from codegen.cli.progress import status
from codegen.cli.values import FiniteFloat, bad_option, writable_file, writable_folder


@click.command()
@click.argument("robot")
@click.option("--harmonics", type=click.IntRange(1, 20), default=5, show_default=True,
              help="Harmonics H of the Fourier series per joint.")
@click.option("--period", type=FiniteFloat(min=1e-3, max=1e6), default=10.0,
              show_default=True, metavar="S", help="Period T of the trajectory [s], "
              "1e-3 to 1e6.")
@click.option("--out", "out", type=click.Path(dir_okay=False, path_type=Path),
              default=Path("excitation.csv"), show_default=True, callback=writable_file,
              help="CSV of t, q1.., qd1.., qdd1.. (written atomically).")
@click.option("--rate", type=FiniteFloat(min=1e-3, max=1e6), default=200.0,
              show_default=True, metavar="HZ", help="Sampling rate of the CSV, 1e-3 to 1e6.")
@click.option("--periods", type=click.IntRange(1, 10**6), default=1, show_default=True,
              help="Periods written (within the memory limit, 2 GiB).")
@click.option("--velocity-limit", type=FiniteFloat(min=0, max=1e6, min_open=True),
              default=None, help="|qd| bound of joints whose description gives none.")
@click.option("--acceleration-limit", type=FiniteFloat(min=0, max=1e8, min_open=True),
              default=None, help="|qdd| bound of joints whose description gives none.")
@click.option("--starts", type=click.IntRange(1, 1000), default=3, show_default=True,
              help="Random starts of the optimization.")
@click.option("--iterations", type=click.IntRange(1, 100000), default=60, show_default=True,
              help="L-BFGS-B iterations per start.")
@click.option("--seed", type=click.IntRange(0, 2**63 - 1), default=0, show_default=True)
def excite(robot, harmonics, period, out, rate, periods, velocity_limit, acceleration_limit,
           starts, iterations, seed) -> None:
    """Optimize an excitation trajectory of ROBOT (Fourier series per joint, Swevers et al.
    1997) for the condition number of its stacked base regressor, within the position,
    velocity and acceleration limits; print the condition number reached."""
    from sim.identification import IdentificationError, commands
    from sim.limits import OptionError

    check_build_environment()
    description = load_description(robot)
    try:
        commands.check_excitation(description.dof, harmonics, period, rate, periods)
    except OptionError as exc:
        raise bad_option(exc) from None
    try:
        with status(console, "optimizing the excitation"):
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


@click.command()
@click.argument("robot")
@click.argument("data", type=click.Path(dir_okay=False, exists=True, path_type=Path))
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              default=Path("out/identify"), show_default=True, callback=writable_folder,
              help="Folder of the report (NAME.md), figure (NAME_torques.png) and the "
              "identified description (NAME.toml).")
@click.option("--name", default=None, help="Name of the identified robot [ROBOT_identified].")
@click.option("--cutoff", type=FiniteFloat(min=0, max=1e6, min_open=True), default=10.0,
              show_default=True, metavar="HZ", help="Low-pass cut-off used to estimate qd and "
              "qdd (and to filter tau) when DATA has no qd, qdd columns.")
@click.option("--regularization", type=FiniteFloat(min=0, max=1e6), default=None,
              help="Weight of the pull toward the nominal parameters in the consistent "
              "estimate, 0 to 1e6 [1e-2].")
def identify(robot, data, out_dir, name, cutoff, regularization) -> None:
    """Identify ROBOT's parameters from DATA (CSV: t, q1.., tau1.., optional qd1.., qdd1..):
    OLS and WLS on the base parameters with σ, and a physically consistent estimate (SDP);
    write a report, a figure and an identified description that `kanegen generate` takes."""
    from sim.identification import IdentificationError, commands

    check_build_environment()
    description = load_description(robot)
    if name is not None:
        from codegen.validation import RobotSpecError, check_robot_name

        try:
            check_robot_name("--name", "name", name)
        except RobotSpecError as exc:
            raise click.BadParameter(str(exc), param_hint="'--name'") from None
    try:
        with status(console, "identifying"):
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
