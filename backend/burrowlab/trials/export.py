"""Streamed CSV of samples: a header row, then one row per sample, in trial then sequence order."""

from __future__ import annotations

import csv
import io
import threading
from collections import OrderedDict
from collections.abc import Iterator, Sequence

from sqlalchemy import Select, select
from sqlalchemy.orm import sessionmaker

from burrowlab.trials.columns import CSV_COLUMNS, SAMPLE_VALUE_COLUMNS
from burrowlab.trials.models import FINISHED, Batch, Sample, Trial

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


def _trials_filtered(
    query: Select, trial_ids: Sequence[int] | None, batch_id: int | None, strategy: str | None
) -> Select:
    """The trials that match every filter given."""
    if trial_ids is not None:
        query = query.where(Trial.id.in_(trial_ids))
    if batch_id is not None:
        query = query.where(Trial.batch_id == batch_id)
    if strategy is not None:
        query = query.where(Trial.strategy == strategy)
    return query


def samples_query(
    *, trial_ids: Sequence[int] | None = None, batch_id: int | None = None, strategy: str | None = None
) -> Select:
    sample_columns = [getattr(Sample, name) for name in SAMPLE_VALUE_COLUMNS]
    query = select(Trial.id, Trial.strategy, Trial.seed, *sample_columns).join(Sample, Sample.trial_id == Trial.id)
    return _trials_filtered(query, trial_ids, batch_id, strategy).order_by(Sample.trial_id, Sample.seq)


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


class TrialCsvCache:
    """The CSV rows of finished trials, whose samples never change again, kept up to ``max_bytes``.

    Ten people downloading the dataset at once then cost one rendering, not ten: rendering is the CPU-bound
    part of an export, and the trial runner shares this process. Renders happen one at a time (``rendering``),
    so concurrent downloads of the same trials wait for the first instead of all rendering them.
    """

    def __init__(self, max_bytes: int) -> None:
        self.max_bytes = max_bytes
        self.size = 0
        self._texts: OrderedDict[int, str] = OrderedDict()
        self._lock = threading.Lock()
        self.rendering = threading.Lock()

    def get(self, trial_id: int) -> str | None:
        with self._lock:
            text = self._texts.get(trial_id)
            if text is not None:
                self._texts.move_to_end(trial_id)
            return text

    def put(self, trial_id: int, text: str) -> None:
        if len(text) > self.max_bytes:
            return
        with self._lock:
            if trial_id in self._texts:
                return
            self._texts[trial_id] = text
            self.size += len(text)
            while self.size > self.max_bytes:
                _, dropped = self._texts.popitem(last=False)
                self.size -= len(dropped)


def matching_trials(
    *, trial_ids: Sequence[int] | None = None, batch_id: int | None = None, strategy: str | None = None
) -> Select:
    query = select(Trial.id, Trial.status)
    return _trials_filtered(query, trial_ids, batch_id, strategy).order_by(Trial.id)


def _render_trial(sessions: sessionmaker, trial_id: int) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    with sessions() as session:
        writer.writerows(session.execute(samples_query(trial_ids=[trial_id])))
    return buffer.getvalue()


def iter_trials_csv(sessions: sessionmaker, trials: Select, cache: TrialCsvCache) -> Iterator[str]:
    """The same CSV as ``iter_csv`` over the same trials, one trial per chunk, finished trials from the cache.

    A trial's status is read before its samples: only a trial already finished then is cached, so a cached text
    is always the trial's final one.
    """
    header = io.StringIO()
    csv.writer(header, lineterminator="\n").writerow(CSV_COLUMNS)
    yield header.getvalue()
    with sessions() as session:
        chosen = session.execute(trials).all()
    for trial_id, status in chosen:
        text = cache.get(trial_id)
        if text is None:
            with cache.rendering:
                text = cache.get(trial_id)
                if text is None:
                    text = _render_trial(sessions, trial_id)
                    if status in FINISHED:
                        cache.put(trial_id, text)
        if text:
            yield text
