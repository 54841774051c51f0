"""Every table, imported once so that ``Base.metadata`` is complete (for Alembic and for tests)."""

from burrowlab.calibrations.models import Calibration
from burrowlab.db import Base
from burrowlab.trials.models import Batch, Sample, Trial

__all__ = ["Base", "Batch", "Calibration", "Sample", "Trial"]
