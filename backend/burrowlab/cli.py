"""The ``burrowlab`` command. Every option falls back to its ``BURROWLAB_<NAME>`` setting."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Annotated

import typer
from pydantic import ValidationError

from burrowlab.config import Settings

app = typer.Typer(help="BurrowLab: experiment operations for a burrowing snake robot.", no_args_is_help=True)


def _settings(**flags) -> Settings:
    """Settings from the environment, with the command's flags on top; a bad value names its flag or variable."""
    given = {name: value for name, value in flags.items() if value is not None}
    try:
        return Settings(**given)
    except ValidationError as error:
        problems = []
        for e in error.errors():
            field = str(e["loc"][0]) if e["loc"] else "?"
            where = f"--{field.replace('_', '-')}" if field in given else f"BURROWLAB_{field.upper()}"
            problems.append(f"{where}: {e['msg']}")
        raise typer.BadParameter("; ".join(problems)) from None


@app.command()
def serve(
    host: Annotated[str | None, typer.Option(help="address to bind (BURROWLAB_HOST)")] = None,
    port: Annotated[int | None, typer.Option(help="port (BURROWLAB_PORT)", min=1, max=65535)] = None,
    data_dir: Annotated[Path | None, typer.Option(help="where the database lives (BURROWLAB_DATA_DIR)")] = None,
    workers: Annotated[int, typer.Option(help="must be 1: one process owns the robot and the job engine")] = 1,
    reload: Annotated[bool, typer.Option(help="refused: a reloader would start a second engine")] = False,
) -> None:
    """Start the API, the trial runner on the configured robot, and the job engine."""
    if workers != 1:
        raise typer.BadParameter(
            "BurrowLab runs exactly one process per data directory (it owns the robot and the job engine); "
            "scale out with Dask workers (BURROWLAB_DASK_SCHEDULER) instead",
            param_hint="--workers",
        )
    if reload:
        raise typer.BadParameter("a reloader would run a second robot owner and job engine", param_hint="--reload")
    import uvicorn

    from burrowlab.app import create_app

    settings = _settings(host=host, port=port, data_dir=data_dir)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    # One process owns the robot and the database writer: never more than one worker, never --reload.
    uvicorn.run(create_app(settings), host=settings.host, port=settings.port, workers=1)


@app.command()
def campaign(
    out: Annotated[Path, typer.Option(help="folder for samples.csv, results.png and campaign.db")],
    preset: Annotated[str, typer.Option(help="which campaign to run")] = "paper",
    seed: Annotated[int, typer.Option(min=0, help="trial i gets seed + i")] = 0,
    duration_s: Annotated[float, typer.Option(min=0.001, max=600, help="seconds per trial")] = 60.0,
    rate_hz: Annotated[float, typer.Option(min=0.001, max=100, help="samples per second")] = 2.53,
) -> None:
    """Run a campaign headless on the instant simulator; write the dataset CSV and the results figure."""
    from rich.progress import Progress

    from burrowlab.db import make_engine, make_sessionmaker, migrate
    from burrowlab.hardware.simulated import SimulatedRobot
    from burrowlab.trials import export, results
    from burrowlab.trials import service as trials
    from burrowlab.trials.presets import PRESETS
    from burrowlab.trials.runner import TrialRunner
    from burrowlab.trials.schemas import PresetBatch

    if preset not in PRESETS:
        raise typer.BadParameter(f"unknown preset {preset!r}; choose from {', '.join(PRESETS)}", param_hint="--preset")
    settings = _settings()
    out.mkdir(parents=True, exist_ok=True)
    database = out / "campaign.db"
    if database.exists():
        raise typer.BadParameter(f"{database} exists; choose an empty --out folder", param_hint="--out")
    url = f"sqlite:///{database}"
    migrate(url)
    engine = make_engine(url)
    sessions = make_sessionmaker(engine)
    with sessions.begin() as session:
        request = PresetBatch(preset=preset, seed=seed, duration_s=duration_s, rate_hz=rate_hz)
        batch = trials.create_batch(session, request=request)
        n_trials = batch.count
    runner = TrialRunner(sessions=sessions, robot=SimulatedRobot(speed=0, geometry=settings.geometry))
    with Progress() as progress:
        task = progress.add_task(f"{preset} campaign", total=n_trials)
        runner.run_pending(on_trial_done=lambda _trial_id: progress.advance(task))
    csv_path = out / "samples.csv"
    with csv_path.open("w", newline="") as handle:
        for chunk in export.iter_csv(sessions, export.samples_query()):
            handle.write(chunk)
    with sessions() as session:
        bands = results.bands(results.stored_curves(session))
    results.plot_bands(bands, out / "results.png")
    engine.dispose()
    for band in bands:
        typer.echo(
            f"{band.strategy:>15}: {band.n_trials:3d} trials, final middle height "
            f"{band.mean_cm[-1]:.1f} ± {band.sd_cm[-1]:.1f} cm"
        )
    typer.echo(f"wrote {csv_path}, {out / 'results.png'} and {database}")


token = typer.Typer(
    help="API tokens: create, list, revoke (they act on the configured database).", no_args_is_help=True
)
app.add_typer(token, name="token")


def _token_sessions(data_dir: Path | None):  # type: ignore[no-untyped-def]
    from burrowlab.db import make_engine, make_sessionmaker, migrate

    settings = _settings(data_dir=data_dir)
    migrate(settings.sqlalchemy_url)
    return make_sessionmaker(make_engine(settings.sqlalchemy_url, busy_timeout_ms=settings.sqlite_busy_timeout_ms))


@token.command("create")
def token_create(
    name: Annotated[str, typer.Option(help="who holds it, e.g. alice")],
    scope: Annotated[str, typer.Option(help="read, operate or admin (each includes the ones before)")],
    data_dir: Annotated[Path | None, typer.Option(help="BURROWLAB_DATA_DIR")] = None,
) -> None:
    """Create a token and print it, alone on the last line. It is shown this once: only its hash is stored."""
    from burrowlab.auth import service as tokens
    from burrowlab.auth.schemas import TokenCreate

    try:
        request = TokenCreate.model_validate({"name": name, "scope": scope})
    except ValidationError as error:
        problem = error.errors()[0]
        raise typer.BadParameter(problem["msg"], param_hint=f"--{problem['loc'][0]}") from None
    with _token_sessions(data_dir).begin() as session:
        row, secret = tokens.create_token(session, name=request.name, scope=request.scope)
        typer.echo(f"token {row.id} for {row.name!r}, scope {row.scope}; send it as 'Authorization: Bearer <token>':")
    typer.echo(secret)


@token.command("list")
def token_list(
    data_dir: Annotated[Path | None, typer.Option(help="BURROWLAB_DATA_DIR")] = None,
    include_revoked: Annotated[bool, typer.Option(help="show revoked tokens too")] = False,
) -> None:
    """The tokens (never their secrets)."""
    from burrowlab.auth import service as tokens

    with _token_sessions(data_dir)() as session:
        for row in tokens.list_tokens(session, include_revoked=include_revoked):
            revoked = f", revoked {row.revoked_at:%Y-%m-%d %H:%M}" if row.revoked_at else ""
            typer.echo(f"{row.id}\t{row.name}\t{row.scope}\tcreated {row.created_at:%Y-%m-%d %H:%M}{revoked}")


@token.command("revoke")
def token_revoke(
    token_id: Annotated[int, typer.Argument(help="the token's id (see `burrowlab token list`)", min=1)],
    data_dir: Annotated[Path | None, typer.Option(help="BURROWLAB_DATA_DIR")] = None,
) -> None:
    """Revoke a token: it stops working at once, also on a running server."""
    from burrowlab.auth import service as tokens
    from burrowlab.errors import NotFound

    try:
        with _token_sessions(data_dir).begin() as session:
            row = tokens.revoke_token(session, token_id=token_id)
            typer.echo(f"revoked token {row.id} ({row.name!r})")
    except NotFound as error:
        raise typer.BadParameter(error.detail, param_hint="TOKEN_ID") from None


hardware = typer.Typer(help="The real robot: check it, or emulate it.", no_args_is_help=True)
app.add_typer(hardware, name="hardware")


@hardware.command("emulate")
def hardware_emulate(seed: Annotated[int, typer.Option(min=0, help="the simulated bed")] = 0) -> None:
    """Start a servo-bus emulator and a sensor-board emulator coupled to the simulator, print their device paths
    (the servo bus first, then the sensor board) and run until interrupted."""
    import time

    from burrowlab.hardware.dynamixel import default_motor_ids
    from burrowlab.hardware.emulator import EmulatedRig
    from burrowlab.robot.body import MOTOR_NAMES

    settings = _settings()
    ids = settings.motor_ids or default_motor_ids()
    rig = EmulatedRig(sorted(ids.values()), motor_order=[ids[name] for name in MOTOR_NAMES], seed=seed)
    typer.echo(rig.bus.device)
    typer.echo(rig.board.device)
    typer.echo(
        f"# BURROWLAB_ROBOT=dynamixel BURROWLAB_DXL_PORT={rig.bus.device} BURROWLAB_SENSOR_PORT={rig.board.device}",
        err=True,
    )
    try:
        while True:
            time.sleep(1)
    except KeyboardInterrupt:
        pass
    finally:
        rig.close()


@hardware.command("check")
def hardware_check(
    port: Annotated[str | None, typer.Option(help="servo bus (BURROWLAB_DXL_PORT)")] = None,
    sensor_port: Annotated[str | None, typer.Option(help="sensor board (BURROWLAB_SENSOR_PORT)")] = None,
    baud: Annotated[int | None, typer.Option(help="BURROWLAB_DXL_BAUD")] = None,
) -> None:
    """Ping and read every motor and sensor, and print a table: for a lab member checking the robot."""
    from rich.console import Console
    from rich.table import Table

    from burrowlab.hardware.control_table import MODEL_2XL430
    from burrowlab.hardware.dynamixel import DynamixelRobot
    from burrowlab.hardware.protocol import RobotFault

    settings = _settings(dxl_port=port, sensor_port=sensor_port, dxl_baud=baud)
    if not settings.dxl_port:
        raise typer.BadParameter("no servo bus given", param_hint="--port")
    robot = DynamixelRobot(
        port=settings.dxl_port, baud=settings.dxl_baud, sensor_port=settings.sensor_port, motor_ids=settings.motor_ids
    )
    console = Console()
    try:
        robot.connect()
    except RobotFault as fault:
        console.print(f"[red]FAILED[/red]: {fault}")
        raise typer.Exit(1) from None
    table = Table(title=f"servos on {settings.dxl_port}")
    for column in ("motor", "id", "model", "position (deg)", "voltage (V)", "temperature (°C)", "errors"):
        table.add_column(column)
    for row in robot.inspect_motors():
        model = "2XL430" if row["model"] == MODEL_2XL430 else str(row["model"])
        table.add_row(
            row["motor"],
            str(row["id"]),
            model,
            f"{row['position_deg']:.1f}",
            f"{row['voltage_v']:.1f}",
            str(row["temperature_c"]),
            row["errors"] or "none",
        )
    console.print(table)
    if settings.sensor_port:
        try:
            head, middle, tail = robot.sensor_heights()
        except RobotFault as fault:
            console.print(f"[red]sensors FAILED[/red]: {fault}")
            raise typer.Exit(1) from None
        console.print(
            f"sensors: head {head:.1f} cm, middle {middle:.1f} cm, tail {tail:.1f} cm (H = 8333/|B|); "
            f"link {robot.sensor_stats()}"
        )
    else:
        console.print("sensors: no sensor board given (--sensor-port)")
    robot.close()


def main() -> None:
    app()
