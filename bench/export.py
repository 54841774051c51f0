"""CSV export speed: rows/s for a 45,000-sample dataset, against a naive ORM export of the same rows.

Both write identical CSV (checked). The baseline is what a first implementation would do: load Sample
objects through the ORM and format each attribute. The measured path is BurrowLab's streamed export
(`GET /api/datasets/samples.csv` uses it), timed directly and through the HTTP endpoint.
"""

from __future__ import annotations

import csv
import io
import tempfile
import time
from pathlib import Path

import numpy as np
from burrowlab.app import create_app
from burrowlab.config import Settings
from burrowlab.db import make_engine, make_sessionmaker, migrate
from burrowlab.trials import export
from burrowlab.trials import service as trials
from burrowlab.trials.columns import CSV_COLUMNS, SAMPLE_VALUE_COLUMNS
from burrowlab.trials.models import Sample, Trial, TrialStatus
from burrowlab.trials.schemas import RandomBatch
from fastapi.testclient import TestClient
from sqlalchemy import select

N_TRIALS, SAMPLES_PER_TRIAL = 300, 150  # 45,000 samples, the paper's dataset size


def fill(sessions) -> None:
    rng = np.random.default_rng(0)
    with sessions.begin() as session:
        batch = trials.create_batch(session, request=RandomBatch(strategy="random", count=N_TRIALS))
        ids = trials.trial_ids_of(session, batch_id=batch.id)
    value_columns = SAMPLE_VALUE_COLUMNS[2:]
    for trial_id in ids:
        values = rng.normal(30, 10, size=(SAMPLES_PER_TRIAL, len(value_columns)))
        rows = [
            {"trial_id": trial_id, "seq": k, "t_s": k / 2.53, **dict(zip(value_columns, row.tolist(), strict=True))}
            for k, row in enumerate(values)
        ]
        with sessions.begin() as session:
            trials.append_samples(session, trial_id=trial_id, rows=rows)
            trials.finish_trial(session, trial_id=trial_id, status=TrialStatus.succeeded, reason="bench")


def naive_export(sessions) -> str:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    with sessions() as session:
        trial_info = {t.id: t for t in session.scalars(select(Trial))}
        for sample in session.scalars(select(Sample).order_by(Sample.trial_id, Sample.seq)):
            trial = trial_info[sample.trial_id]
            writer.writerow([trial.id, trial.strategy, trial.seed, *(getattr(sample, c) for c in SAMPLE_VALUE_COLUMNS)])
    return out.getvalue()


def streamed_export(sessions) -> str:
    return "".join(export.iter_csv(sessions, export.samples_query()))


def best_of(fn, repeats: int = 3) -> tuple[float, str]:
    best, result = float("inf"), ""
    for _ in range(repeats):
        start = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - start)
    return best, result


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        url = f"sqlite:///{Path(tmp) / 'burrowlab.db'}"
        migrate(url)
        engine = make_engine(url)
        sessions = make_sessionmaker(engine)
        fill(sessions)
        rows = N_TRIALS * SAMPLES_PER_TRIAL

        naive_s, naive_csv = best_of(lambda: naive_export(sessions))
        ours_s, ours_csv = best_of(lambda: streamed_export(sessions))
        assert ours_csv == naive_csv, "the two exports must write the same CSV"

        settings = Settings(data_dir=Path(tmp), sim_speed=0)
        with TestClient(create_app(settings)) as client:
            http_s, body = best_of(lambda: client.get("/api/datasets/samples.csv").text)
        assert body == ours_csv
        engine.dispose()

    mb = len(ours_csv) / 1e6
    print(f"CSV export of {rows:,} samples ({mb:.1f} MB), best of 3")
    print(f"  baseline, naive ORM objects : {rows / naive_s:10,.0f} rows/s  ({naive_s:.2f} s)")
    print(f"  streamed export (iter_csv)  : {rows / ours_s:10,.0f} rows/s  ({ours_s:.2f} s)")
    print(f"  GET /api/datasets/samples.csv: {rows / http_s:10,.0f} rows/s  ({http_s:.2f} s)")
    print(f"ratio streamed/baseline = {naive_s / ours_s:.2f}x; HTTP endpoint/baseline = {naive_s / http_s:.2f}x")


if __name__ == "__main__":
    main()
