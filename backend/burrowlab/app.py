"""create_app(settings): the only place that wires the parts together."""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import AsyncExitStack, asynccontextmanager
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import HTMLResponse, JSONResponse
from fastapi.staticfiles import StaticFiles
from sqlalchemy import text
from starlette.concurrency import run_in_threadpool

from burrowlab import __version__
from burrowlab.admission import WriteAdmission
from burrowlab.auth.deps import REDACT_TOKENS
from burrowlab.auth.policy import AuthPolicy
from burrowlab.auth.router import router as auth_router
from burrowlab.calibrations.router import router as calibrations_router
from burrowlab.config import Settings
from burrowlab.db import make_engine, make_sessionmaker, migrate
from burrowlab.deps import RunnerDep, SessionDep, SettingsDep
from burrowlab.errors import documented, install_error_handlers, install_fault_handlers, validation_details
from burrowlab.hardware.dynamixel import DynamixelRobot
from burrowlab.hardware.protocol import Robot
from burrowlab.hardware.router import router as robot_router
from burrowlab.hardware.simulated import SimulatedRobot
from burrowlab.jobs.context import TASK_NICE_ENV
from burrowlab.jobs.engine import JobEngine
from burrowlab.jobs.router import router as jobs_router
from burrowlab.learning.router import router as models_router
from burrowlab.learning.service import TRAIN_KIND, make_train_kind
from burrowlab.live.bus import LiveBus
from burrowlab.live.router import router as live_router
from burrowlab.live.router import socket_router as live_socket_router
from burrowlab.live.scene import PoseScene
from burrowlab.planning.loops import LoopDriver
from burrowlab.planning.router import loops_router
from burrowlab.planning.router import router as plans_router
from burrowlab.planning.service import PLAN_KIND, make_plan_kind
from burrowlab.single import InstanceLock
from burrowlab.trials.export import TrialCsvCache
from burrowlab.trials.router import router as trials_router
from burrowlab.trials.runner import TrialRunner

log = logging.getLogger(__name__)


def make_robot(settings: Settings) -> Robot:
    if settings.robot == "sim":
        return SimulatedRobot(speed=settings.sim_speed, geometry=settings.geometry)
    if not settings.dxl_port:
        raise ValueError("BURROWLAB_ROBOT=dynamixel needs BURROWLAB_DXL_PORT (and BURROWLAB_SENSOR_PORT)")
    return DynamixelRobot(
        port=settings.dxl_port, baud=settings.dxl_baud, sensor_port=settings.sensor_port, motor_ids=settings.motor_ids
    )


FRONTEND_MISSING = """<!doctype html><title>BurrowLab</title>
<h1>BurrowLab is running; its dashboard is not built</h1>
<p>The API works (see <a href="/docs">/docs</a>). To build the dashboard, install Node 20 and run
<code>make frontend</code> (that is <code>cd frontend &amp;&amp; npm ci &amp;&amp; npm run build</code>);
<code>make run</code> does it for you. It is served from <code>{path}</code>.</p>"""


def install_frontend(app: FastAPI, dist: Path) -> None:
    """Serve the built dashboard at /, or a page that says how to build it. API routes come first."""
    if (dist / "index.html").is_file():
        app.mount("/", StaticFiles(directory=dist, html=True), name="frontend")
        return

    @app.get("/", include_in_schema=False)
    def frontend_missing() -> HTMLResponse:
        return HTMLResponse(FRONTEND_MISSING.format(path=dist), status_code=503)


def worker_environment(threads: int, nice: int) -> dict[str, str]:
    """Environment for the embedded workers: numeric libraries use as many threads as torch may, and tasks run
    ``nice`` steps below the API process, whose trial runner must keep its rate."""
    env = {name: str(threads) for name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
    return {**env, TASK_NICE_ENV: str(nice)}


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings()
    auth = AuthPolicy.resolve(settings.auth, settings.host)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        # Whatever started is stopped again, in reverse order, also when a later step fails to start.
        async with AsyncExitStack() as started:
            log.log(auth.log_level, "%s", auth.reason)
            logging.getLogger("uvicorn.access").addFilter(REDACT_TOKENS)
            lock = InstanceLock(settings.data_dir)
            lock.acquire()
            started.callback(lock.release)
            migrate(settings.sqlalchemy_url)
            engine = make_engine(settings.sqlalchemy_url, busy_timeout_ms=settings.sqlite_busy_timeout_ms)
            started.callback(engine.dispose)
            app.state.settings = settings
            app.state.sessions = make_sessionmaker(engine)
            app.state.engine = JobEngine(
                sessions=app.state.sessions,
                kinds={
                    TRAIN_KIND: make_train_kind(models_dir=settings.models_dir, torch_threads=settings.torch_threads),
                    PLAN_KIND: make_plan_kind(torch_threads=settings.torch_threads),
                },
                scheduler_address=settings.dask_scheduler,
                n_workers=settings.dask_workers,
                worker_env=worker_environment(settings.torch_threads, settings.worker_nice),
                cancel_grace_s=settings.job_cancel_grace_s,
                connect_timeout_s=settings.dask_connect_timeout_s,
            )
            started.push_async_callback(run_in_threadpool, app.state.engine.close)
            await run_in_threadpool(app.state.engine.start)
            app.state.bus = LiveBus()
            app.state.runner = TrialRunner(
                sessions=app.state.sessions,
                robot=make_robot(settings),
                flush_interval_s=settings.flush_interval_s,
                poll_s=settings.queue_poll_s,
                publish=app.state.bus.publish,
                max_temperature_c=settings.max_temperature_c,
                max_load_pct=settings.max_load_pct,
            )
            app.state.runner.start()
            started.callback(app.state.runner.stop)
            app.state.loop_driver = LoopDriver(
                sessions=app.state.sessions, submit_job=app.state.engine.submit, notify_runner=app.state.runner.notify
            )
            app.state.loop_driver.start()
            started.callback(app.state.loop_driver.stop)
            app.state.scene = None
            app.state.replays = None
            started.callback(lambda: app.state.replays and app.state.replays.close())
            if settings.viser:
                app.state.scene = PoseScene(
                    bus=app.state.bus, geometry=settings.geometry, host=settings.host, port=settings.viser_port
                )
                await run_in_threadpool(app.state.scene.start)
                started.callback(app.state.scene.stop)
            log.info("BurrowLab %s on robot %r, database %s", __version__, settings.robot, settings.sqlalchemy_url)
            yield

    app = FastAPI(
        title="BurrowLab",
        version=__version__,
        summary="Gait trials, datasets, height models and plans for a burrowing snake robot.",
        lifespan=lifespan,
    )
    app.state.auth = auth
    app.state.csv_cache = TrialCsvCache(max_bytes=settings.csv_cache_mb * 2**20)
    install_fault_handlers(app)
    install_error_handlers(app)
    app.add_middleware(WriteAdmission, limit=settings.max_concurrent_writes)
    if settings.cors_origins:  # closed unless origins are named: no page elsewhere may call the API
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["GET", "POST", "DELETE"],
            allow_headers=["Authorization", "Content-Type", "Last-Event-ID"],
        )

    @app.exception_handler(RequestValidationError)
    async def _validation(_request: Request, exc: RequestValidationError) -> JSONResponse:
        return JSONResponse(status_code=422, content={"detail": validation_details(exc.errors())})

    app.include_router(auth_router)
    app.include_router(trials_router)
    app.include_router(calibrations_router)
    app.include_router(jobs_router)
    app.include_router(models_router)
    app.include_router(plans_router)
    app.include_router(loops_router)
    app.include_router(live_router)
    app.include_router(live_socket_router)
    app.include_router(robot_router)

    @app.get("/api/health", tags=["health"], responses=documented(503))
    def health(session: SessionDep, runner: RunnerDep, current: SettingsDep) -> dict:
        session.execute(text("SELECT 1"))
        state, trial_id = runner.state()
        return {
            "status": "ok",
            "robot": runner.robot.kind,
            "version": __version__,
            "sim_speed": current.sim_speed if runner.robot.kind == "sim" else None,
            "queue": state,
            "current_trial_id": trial_id,
            "auth": auth.enabled,
            "jobs": {"scheduler": app.state.engine.client.scheduler.address, "embedded": not current.dask_scheduler},
        }

    install_frontend(app, settings.frontend_dir)

    return app
