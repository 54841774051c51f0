from __future__ import annotations

from fastapi import APIRouter

from burrowlab.auth.deps import ADMIN, READ
from burrowlab.calibrations import service as calibrations
from burrowlab.calibrations.schemas import CalibrationCreate, CalibrationRead
from burrowlab.deps import SessionDep
from burrowlab.errors import API_RESPONSES

router = APIRouter(prefix="/api/calibrations", tags=["calibrations"], dependencies=[READ], responses=API_RESPONSES)


@router.get("", response_model=list[CalibrationRead])
def list_calibrations(session: SessionDep) -> list[CalibrationRead]:
    return [CalibrationRead.model_validate(c) for c in calibrations.list_calibrations(session)]


@router.post("", status_code=201, response_model=CalibrationRead, dependencies=[ADMIN])
def create_calibration(request: CalibrationCreate, session: SessionDep) -> CalibrationRead:
    """Store k, or fit it from measured (||B||, H) points; with ``activate`` the next trials use it."""
    return CalibrationRead.model_validate(calibrations.create_calibration(session, request=request))
