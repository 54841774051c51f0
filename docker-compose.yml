# BurrowLab at scale: the API, a Dask scheduler, N Dask workers and PostgreSQL.
#   docker compose up --build --scale worker=4
# The API binds 0.0.0.0 inside its container, so it requires tokens (BURROWLAB_AUTH=on). Create the first one:
#   docker compose run --rm api burrowlab token create --scope admin --name you
services:
  db:
    image: postgres:16
    environment:
      POSTGRES_USER: burrowlab
      POSTGRES_PASSWORD: burrowlab
      POSTGRES_DB: burrowlab
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U burrowlab"]
      interval: 5s
      retries: 10

  scheduler:
    build: .
    image: burrowlab:latest
    command: ["dask", "scheduler", "--host", "0.0.0.0", "--port", "8786", "--no-dashboard"]
    environment:
      # A task whose worker dies is not run again behind the API's back (see docs/reliability.md).
      DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES: "0"

  worker:
    image: burrowlab:latest
    command: ["dask", "worker", "tcp://scheduler:8786", "--nthreads", "1", "--no-dashboard"]
    environment:
      OMP_NUM_THREADS: "1"
    depends_on:
      - scheduler
    deploy:
      replicas: 2

  api:
    image: burrowlab:latest
    command: ["burrowlab", "serve", "--host", "0.0.0.0", "--port", "8000"]
    environment:
      BURROWLAB_DATABASE_URL: postgresql+psycopg://burrowlab:burrowlab@db:5432/burrowlab
      BURROWLAB_DASK_SCHEDULER: tcp://scheduler:8786
      BURROWLAB_DATA_DIR: /data
      BURROWLAB_AUTH: "on"
    volumes:
      - data:/data
    ports:
      - "8000:8000"
    depends_on:
      db:
        condition: service_healthy
      scheduler:
        condition: service_started

volumes:
  pgdata:
  data:
