"""Parameter types shared by the routers. Ids and offsets are bounded by SQLite's 64-bit integers, so that an
absurd number is a 422 naming the parameter rather than an overflow deep in the driver."""

from typing import Annotated

from fastapi import Path, Query

MAX_DB_INT = 2**63 - 1

IdPath = Annotated[int, Path(ge=1, le=MAX_DB_INT)]
IdQuery = Annotated[int | None, Query(ge=1, le=MAX_DB_INT)]
Limit = Annotated[int, Query(ge=1, le=1000)]
Offset = Annotated[int, Query(ge=0, le=MAX_DB_INT)]
