"""``kanegen paper``: the paper's section 4 experiment on planar2 (Table 1, Figs. 3-5,
the settling sweep, and the study with unmodelled joint friction)."""

from __future__ import annotations

from pathlib import Path

import click
from rich.console import Console
from rich.table import Table

from codegen.cli.common import check_build_environment, console
from codegen.cli.progress import status
from codegen.cli.values import FiniteFloat, bad_option, float_list, writable_file, writable_folder


@click.command()
@click.option("--initial-offset", type=FiniteFloat(min=-180, max=180), default=1.0,
              show_default=True, metavar="DEG",
              help="q(0) = q_d(0) - DEG on both joints; q̇(0) = q̇_d(0) unless --from-rest.")
@click.option("--from-rest", is_flag=True, help="Start with q̇(0) = 0 instead of q̇_d(0).")
@click.option("--disturbance-amplitude", type=FiniteFloat(min=-1e6, max=1e6), default=0.0,
              show_default=True, metavar="A", help="F(t) = A [sin 2πt, cos 2πt] N·m.")
@click.option("--surface-units", type=click.Choice(["deg", "rad"]), default="deg",
              show_default=True, help="Unit of the errors the gains are tuned for.")
@click.option("--duration", type=FiniteFloat(min=0, max=1e6, min_open=True), default=20.0,
              show_default=True, metavar="S", help="Run length [s].")
@click.option("--dt", type=FiniteFloat(min=0, max=1.0, min_open=True), default=1e-4,
              show_default=True, metavar="S", help="RK4 step = control period [s].")
@click.option("--band", type=FiniteFloat(min=0, max=180, min_open=True), default=0.1,
              show_default=True, metavar="DEG", help="Settling band [°].")
@click.option("--switching", default="sign", show_default=True,
              help="sign | sat:PHI | mass-scaled[:PHI].")
@click.option("--sweep/--no-sweep", default=True, show_default=True,
              help="Also sweep the settling time against the initial offset.")
@click.option("--sweep-offsets", default=None, callback=float_list, metavar="DEG,DEG,...",
              help="Offsets of the sweep [default: 0.15,0.2,0.3,0.5,1,2,5,10,20,30].")
@click.option("--sweep-duration", type=FiniteFloat(min=0, max=1e6, min_open=True),
              default=60.0, show_default=True, metavar="S",
              help="Run length of each sweep run [s].")
@click.option("--friction", is_flag=True, help="Also run both laws on planar2_friction "
              "(the plant with joint friction) with the controller modelling none, or all, "
              "of it, against no friction; one more table and 'friction' in the JSON.")
@click.option("--friction-scale", type=FiniteFloat(min=0, max=1e3), default=1.0, show_default=True,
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
    from sim.simulate import SimulationDiverged, Simulator
    from sim.toolchain import BuildError

    check_build_environment()
    offsets = experiment.SWEEP_OFFSETS if sweep_offsets is None else sweep_offsets
    scenario = experiment.PaperScenario(
        initial_offset=initial_offset, from_rest=from_rest,
        disturbance_amplitude=disturbance_amplitude, surface_units=surface_units,
        duration=duration, dt=dt, band=band, switching=switching)
    try:
        experiment.check_options(scenario, sweep_duration if sweep else None, offsets)
    except experiment.OptionError as exc:
        raise bad_option(exc) from None
    if json_path is None:
        try:
            writable_file(None, None, out_dir / "paper.json")
        except click.BadParameter as exc:
            exc.param_hint = "'--out'"
            raise
    try:
        simulator = Simulator(experiment.ROBOT)
        with status(console, "paper: simulating NTSM and FNTSM"):
            result = experiment.run_paper(scenario, simulator)
        if sweep:
            with status(console, f"paper: sweeping {len(offsets)} initial offsets"):
                result.sweep = experiment.settling_sweep(scenario, offsets, sweep_duration,
                                                         simulator)
        if friction:
            from sim import paper_friction

            with status(console, "paper: simulating with joint friction"):
                result.friction = paper_friction.friction_study(scenario, friction_scale)
    except (BuildError, SimulationDiverged, ImportError, FileNotFoundError) as exc:
        raise click.ClickException(str(exc)) from None
    paths = figures.paper_figures(result.trajectories, list(experiment.JOINTS), band, out_dir,
                                  result.sweep)
    json_path = json_path or out_dir / "paper.json"
    result.figures = [str(p) for p in paths]
    experiment.write_json(result, json_path)

    out = console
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
