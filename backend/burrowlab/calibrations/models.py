from __future__ import annotations

from datetime import datetime

from sqlalchemy import JSON, func
from sqlalchemy.orm import Mapped, mapped_column

from burrowlab.db import Base


class Calibration(Base):
    """A field -> height calibration, H = k / ||B||. The newest active one turns fields into heights."""

    __tablename__ = "calibrations"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column()
    k: Mapped[float] = mapped_column()
    rmse_cm: Mapped[float | None] = mapped_column()
    n_points: Mapped[int] = mapped_column(default=0)
    points: Mapped[list[list[float]] | None] = mapped_column(JSON)
    active: Mapped[bool] = mapped_column(default=True, index=True)
    created_at: Mapped[datetime] = mapped_column(server_default=func.current_timestamp())
