"""FastAPI dependencies as ``Annotated`` aliases; long-lived objects come from the app's lifespan."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, Request
from sqlalchemy.orm import Session, sessionmaker

from burrowlab.config import Settings
from burrowlab.jobs.engine import JobEngine
from burrowlab.planning.loops import LoopDriver
from burrowlab.trials.runner import TrialRunner


def get_settings(request: Request) -> Settings:
    return request.app.state.settings


def get_sessionmaker(request: Request) -> sessionmaker:
    return request.app.state.sessions


def get_session(request: Request) -> Iterator[Session]:
    """One transaction per request: committed when the endpoint returns, rolled back if it raises."""
    with request.app.state.sessions.begin() as session:
        yield session


def get_runner(request: Request) -> TrialRunner:
    return request.app.state.runner


def get_engine(request: Request) -> JobEngine:
    return request.app.state.engine


def get_loop_driver(request: Request) -> LoopDriver:
    return request.app.state.loop_driver


SettingsDep = Annotated[Settings, Depends(get_settings)]
SessionDep = Annotated[Session, Depends(get_session, scope="function")]  # commit before replying
SessionmakerDep = Annotated[sessionmaker, Depends(get_sessionmaker)]
RunnerDep = Annotated[TrialRunner, Depends(get_runner)]
EngineDep = Annotated[JobEngine, Depends(get_engine)]
LoopDriverDep = Annotated[LoopDriver, Depends(get_loop_driver)]
