"""Streamed CSV of samples: a header row, then one row per sample, in trial then sequence order."""

from __future__ import annotations

import csv
import io
from collections.abc import Iterator, Sequence

from sqlalchemy import Select, select
from sqlalchemy.orm import sessionmaker

from burrowlab.trials.columns import CSV_COLUMNS, SAMPLE_VALUE_COLUMNS
from burrowlab.trials.models import Batch, Sample, Trial

ROWS_PER_CHUNK = 2000

# A spreadsheet runs a cell that starts with one of these as a formula (OWASP "CSV injection"); tab and carriage
# return are in the list because some spreadsheets skip them before looking.
FORMULA_TRIGGERS = ("=", "+", "-", "@", "\t", "\r")
BATCH_CSV_COLUMNS = (
    "batch_id",
    "name",
    "notes",
    "strategy",
    "preset",
    "seed",
    "count",
    "duration_s",
    "rate_hz",
    "created_at",
)


def spreadsheet_safe(text: str | None) -> str:
    """User-written text as a CSV cell that a spreadsheet shows as text: a leading ' disarms a formula."""
    if not text:
        return ""
    return "'" + text if text.startswith(FORMULA_TRIGGERS) else text


def batches_csv(batches: Sequence[Batch]) -> str:
    """The batches with their names and notes. Only the people-written cells are escaped: numbers stay numbers."""
    buffer = io.StringIO()
    # CRLF rows (RFC 4180): the writer then quotes any cell holding a \r or \n, which notes may well contain.
    writer = csv.writer(buffer, lineterminator="\r\n")
    writer.writerow(BATCH_CSV_COLUMNS)
    for b in batches:
        writer.writerow(
            [
                b.id,
                spreadsheet_safe(b.name),
                spreadsheet_safe(b.notes),
                b.strategy or "",
                b.preset or "",
                b.seed,
                b.count,
                b.duration_s,
                b.rate_hz,
                b.created_at.isoformat(),
            ]
        )
    return buffer.getvalue()


def samples_query(
    *, trial_ids: Sequence[int] | None = None, batch_id: int | None = None, strategy: str | None = None
) -> Select:
    sample_columns = [getattr(Sample, name) for name in SAMPLE_VALUE_COLUMNS]
    query = select(Trial.id, Trial.strategy, Trial.seed, *sample_columns).join(Sample, Sample.trial_id == Trial.id)
    if trial_ids is not None:
        query = query.where(Trial.id.in_(trial_ids))
    if batch_id is not None:
        query = query.where(Trial.batch_id == batch_id)
    if strategy is not None:
        query = query.where(Trial.strategy == strategy)
    return query.order_by(Sample.trial_id, Sample.seq)


def iter_csv(sessions: sessionmaker, query: Select, rows_per_chunk: int = ROWS_PER_CHUNK) -> Iterator[str]:
    """Yield the CSV in chunks; runs in its own session so it outlives the request's."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    with sessions() as session:
        result = session.execute(query.execution_options(yield_per=rows_per_chunk))
        for partition in result.partitions():
            writer.writerows(partition)
            yield buffer.getvalue()
            buffer.seek(0)
            buffer.truncate()
    if buffer.tell():
        yield buffer.getvalue()
