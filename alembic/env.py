"""Alembic environment: migrations run against the URL in the config (set by burrowlab.db.migrate)."""

from __future__ import annotations

import os

from alembic import context
from burrowlab.db import make_engine
from burrowlab.models import Base

config = context.config
url = os.environ.get("BURROWLAB_DATABASE_URL") or config.get_main_option("sqlalchemy.url")


def run_migrations() -> None:
    engine = make_engine(url)
    with engine.connect() as connection:
        context.configure(connection=connection, target_metadata=Base.metadata, render_as_batch=True)
        with context.begin_transaction():
            context.run_migrations()
    engine.dispose()


if context.is_offline_mode():
    context.configure(url=url, target_metadata=Base.metadata, render_as_batch=True, literal_binds=True)
    with context.begin_transaction():
        context.run_migrations()
else:
    run_migrations()
