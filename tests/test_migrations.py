"""The schema is built by the migrations alone, and they match the models."""

from alembic import command
from burrowlab.db import alembic_config, make_engine, migrate
from sqlalchemy import inspect, text


def test_migrations_match_the_models(tmp_path):
    url = f"sqlite:///{tmp_path / 'check.db'}"
    migrate(url)
    command.check(alembic_config(url))  # raises if the models have drifted from the migrations


def test_migrated_database_uses_wal_and_foreign_keys(tmp_path):
    url = f"sqlite:///{tmp_path / 'x.db'}"
    migrate(url)
    engine = make_engine(url, busy_timeout_ms=1234)
    with engine.connect() as connection:
        assert connection.execute(text("PRAGMA journal_mode")).scalar() == "wal"
        assert connection.execute(text("PRAGMA foreign_keys")).scalar() == 1
        assert connection.execute(text("PRAGMA busy_timeout")).scalar() == 1234
    assert {"calibrations", "batches", "trials", "samples", "alembic_version"} <= set(inspect(engine).get_table_names())
    engine.dispose()


def test_migrating_twice_is_harmless(tmp_path):
    url = f"sqlite:///{tmp_path / 'y.db'}"
    migrate(url)
    migrate(url)
    engine = make_engine(url)
    with engine.connect() as connection:
        assert connection.execute(text("SELECT count(*) FROM calibrations")).scalar() == 1
    engine.dispose()
