from datetime import UTC, datetime
from typing import Annotated

from pydantic import AfterValidator


def utcnow() -> datetime:
    """Naive UTC, as SQLite's CURRENT_TIMESTAMP writes it, so stored times compare and sort together."""
    return datetime.now(UTC).replace(tzinfo=None)


# SQLite keeps naive datetimes; every one we store is UTC, and the API says so.
UtcDateTime = Annotated[datetime, AfterValidator(lambda d: d if d.tzinfo else d.replace(tzinfo=UTC))]
