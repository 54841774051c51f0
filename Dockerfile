# One image for the API, the Dask scheduler and the Dask workers: the same installed package everywhere.
FROM python:3.11-slim
WORKDIR /app
COPY pyproject.toml README.md alembic.ini ./
COPY backend ./backend
COPY alembic ./alembic
RUN pip install --no-cache-dir -e '.[postgres]'
ENV BURROWLAB_DATA_DIR=/data
EXPOSE 8000 8786
CMD ["burrowlab", "serve", "--host", "0.0.0.0"]
