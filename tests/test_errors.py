"""Faults as the API reports them: storage faults are 503s that store nothing; other errors are bare 500s."""

from __future__ import annotations

import sqlite3

import pytest
from burrowlab.app import create_app
from burrowlab.trials import service as trials_service
from fastapi.testclient import TestClient
from sqlalchemy import event


def engine_of(client: TestClient):
    return client.app.state.sessions.kw["bind"]


def counts(data_dir) -> tuple[int, int, int]:
    with sqlite3.connect(data_dir / "burrowlab.db") as db:
        assert db.execute("PRAGMA integrity_check").fetchone() == ("ok",)
        return tuple(db.execute(f"SELECT count(*) FROM {t}").fetchone()[0] for t in ("batches", "trials", "samples"))


FAULTS = {
    # SQLite's own "disk full": the database may not grow by a single page.
    "disk full": ("PRAGMA max_page_count = {pages}", "the disk holding the database is full"),
    # What SQLite says on a read-only file or mount.
    "read-only": ("PRAGMA query_only = ON", "the database is read-only"),
}


@pytest.mark.parametrize("fault", FAULTS)
def test_a_full_or_read_only_disk_is_a_503_that_stores_nothing(client, data_dir, fault):
    client.post("/api/queue/pause")
    assert client.post("/api/batches", json={"strategy": "random", "count": 3}).status_code == 201
    before = counts(data_dir)
    pragma, message = FAULTS[fault]
    engine = engine_of(client)
    with engine.connect() as connection:
        pages = connection.exec_driver_sql("PRAGMA page_count").scalar()

    def inject(dbapi_connection, _record):
        dbapi_connection.execute(pragma.format(pages=pages))

    event.listen(engine, "connect", inject)
    engine.dispose()  # every connection from now on has the fault
    try:
        refused = client.post("/api/batches", json={"strategy": "sinusoid", "count": 1000, "notes": "x" * 5000})
        assert refused.status_code == 503, refused.text
        assert message in refused.json()["detail"] and "stored nothing" in refused.json()["detail"]
        assert "INSERT" not in refused.text and "sqlite" not in refused.text.lower()
        assert refused.headers["retry-after"]
        assert client.get("/api/trials").status_code == 200  # reading still works
    finally:
        event.remove(engine, "connect", inject)
        engine.dispose()
    assert counts(data_dir) == before
    assert client.post("/api/batches", json={"strategy": "random", "count": 2}).status_code == 201


def test_an_unexpected_error_is_a_500_without_a_traceback(make_settings, monkeypatch):
    def broken(*_args, **_kwargs):
        raise RuntimeError("boom in /srv/secret/burrowlab/trials/service.py line 12")

    monkeypatch.setattr(trials_service, "list_trials", broken)
    with TestClient(create_app(make_settings()), raise_server_exceptions=False) as client:
        response = client.get("/api/trials")
    assert response.status_code == 500
    body = response.json()
    assert body["detail"].startswith("internal error (logged as ")
    assert "Traceback" not in response.text and "/srv/secret" not in response.text and "boom" not in response.text


def test_errors_of_the_framework_stay_plain_json(client):
    assert client.get("/api/nothing-here").json() == {"detail": "Not Found"}
    assert client.put("/api/batches").status_code == 405
