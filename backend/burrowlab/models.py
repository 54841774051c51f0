"""Every table, imported once so that ``Base.metadata`` is complete (for Alembic and for tests)."""

from burrowlab.auth.models import ApiToken
from burrowlab.calibrations.models import Calibration
from burrowlab.db import Base
from burrowlab.jobs.models import Job, JobEvent
from burrowlab.learning.models import HeightModelRecord, ModelAlias
from burrowlab.planning.models import PlanRecord
from burrowlab.trials.models import Batch, Sample, Trial

__all__ = [
    "ApiToken",
    "Base",
    "Batch",
    "Calibration",
    "HeightModelRecord",
    "Job",
    "JobEvent",
    "ModelAlias",
    "PlanRecord",
    "Sample",
    "Trial",
]
