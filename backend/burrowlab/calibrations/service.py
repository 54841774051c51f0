from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from sqlalchemy import select, update
from sqlalchemy.orm import Session

from burrowlab.calibrations.models import Calibration
from burrowlab.calibrations.schemas import CalibrationCreate
from burrowlab.errors import Conflict, Invalid
from burrowlab.robot.sensing import fit_k


class NoActiveCalibration(Conflict):
    def __init__(self) -> None:
        super().__init__("no active calibration: POST /api/calibrations to create one")


def list_calibrations(session: Session) -> Sequence[Calibration]:
    return session.scalars(select(Calibration).order_by(Calibration.id)).all()


def create_calibration(session: Session, *, request: CalibrationCreate) -> Calibration:
    if request.points is not None:
        points = np.asarray(request.points, dtype=float)
        fit = fit_k(points[:, 0], points[:, 1])
        if not (np.isfinite(fit.k) and fit.k > 0 and np.isfinite(fit.rmse_cm)):
            raise Invalid("these points give no finite, positive k", loc=("body", "points"))
        calibration = Calibration(
            name=request.name, k=fit.k, rmse_cm=fit.rmse_cm, n_points=fit.n_points, points=points.tolist()
        )
    else:
        calibration = Calibration(name=request.name, k=request.k, rmse_cm=None, n_points=0, points=None)
    if request.activate:
        session.execute(update(Calibration).values(active=False))
    calibration.active = request.activate
    session.add(calibration)
    session.flush()
    return calibration


def active_calibration(session: Session) -> Calibration:
    calibration = session.scalars(
        select(Calibration).where(Calibration.active).order_by(Calibration.id.desc()).limit(1)
    ).first()
    if calibration is None:
        raise NoActiveCalibration()
    return calibration
