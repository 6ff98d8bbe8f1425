# Heliodon on Dask: the API, PostgreSQL, a Dask scheduler and two Dask workers, all but
# PostgreSQL from the project's one image (docs/service.md, "Scale-out on Dask").
#   HELIODON_API_KEYS=change-me docker compose up --build
# The API and the workers share one volume at /data: job artifacts (/data/artifacts) and
# the geometry cache (/data/geometry-cache) must be the same paths everywhere.
x-heliodon: &heliodon
  build: .
  image: heliodon
  volumes:
    - heliodon-data:/data
  environment: &env
    HELIODON_DATA_DIR: /data
    HELIODON_CACHE_DIR: /data/geometry-cache
    # a task whose worker dies is re-run elsewhere at most this many times
    DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES: "3"
    # a worker's own housekeeping, less often (service/executors/dask.py, QUIET_WORKER):
    # at Dask's defaults it took about 15 % of a one-thread worker's CPU
    DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED: "False"
    DASK_DISTRIBUTED__ADMIN__TICK__INTERVAL: "1s"
    DASK_DISTRIBUTED__WORKER__MEMORY__MONITOR_INTERVAL: "1s"
    DASK_DISTRIBUTED__ADMIN__SYSTEM_MONITOR__INTERVAL: "2s"

services:
  db:
    image: postgres:16
    environment:
      POSTGRES_USER: heliodon
      POSTGRES_PASSWORD: heliodon
      POSTGRES_DB: heliodon
    volumes:
      - pg-data:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "heliodon"]
      interval: 5s
      retries: 10

  scheduler:
    <<: *heliodon
    command: ["dask", "scheduler", "--port", "8786", "--dashboard-address", ":8787"]
    healthcheck:
      disable: true

  worker-1: &worker
    <<: *heliodon
    command: ["dask", "worker", "tcp://scheduler:8786", "--nthreads", "1", "--nworkers", "1"]
    depends_on: [scheduler]
    healthcheck:
      disable: true

  worker-2: *worker

  api:
    <<: *heliodon
    environment:
      <<: *env
      HELIODON_API_KEYS: ${HELIODON_API_KEYS:?set HELIODON_API_KEYS}
      HELIODON_DATABASE_URL: postgresql+psycopg://heliodon:heliodon@db/heliodon
      HELIODON_EXECUTOR: dask
      HELIODON_DASK_ADDRESS: tcp://scheduler:8786
      HELIODON_JOB_WORKERS: "4"
    ports:
      - "8000:8000"
    depends_on:
      db:
        condition: service_healthy
      scheduler:
        condition: service_started

volumes:
  heliodon-data:
  pg-data:
